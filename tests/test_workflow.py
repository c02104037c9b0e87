"""The workflow: Table-1 cases, the resumable parallel sweep, the report, the quick reproduction.

Independent references: Table 1 itself (theory.load_table, with its printed rounding), Stokes'
law (theory.relaxation_time), the embedded flow (particles.couette.couette_profile), the
paper's box (theory.paper_box), SHA-256 of the stored configuration text, the member seeds of
numpy's SeedSequence (particles.runner.member_seed), conservation of the
particle count by the concentration profile, and theory.f_factor on the stored profiles.
Real runs never happen here: every simulation is a few dozen particles for a few dozen steps.
"""
import hashlib
import json
import os
import re

import h5netcdf
import numpy as np
import pytest

from ffs import particles
from ffs import theory
from ffs import cases as fcases
from ffs import report as freport
from ffs import reproduce as frepro
from ffs import sweep as fsweep
from ffs.cli import build_parser, parse_overrides
from ffs.batch import tasks as runner
from ffs.particles.run import seeds
from ffs.flow.couette import couette_profile

TINY = dict(n=40, warmup=20.0, sample=30.0)   # a few dozen particles, 50 steps of dt = 1


# ---------------------------------------------------------------------------- cases
def test_cases_reproduce_table1():
    t1, rnd = theory.load_table("table1"), theory.table_rounding("table1")
    lx, ly, lz = theory.paper_box()
    for i, run in enumerate(t1["run"].astype(int)):
        cfg = fcases.case_config(f"table1:{run}")
        assert (cfg.lx, cfg.ly, cfg.lz) == pytest.approx((lx, ly, lz), rel=1e-12)
        assert cfg.y_boundary == "walls" and cfg.collisions and cfg.profile == "couette" and cfg.turbulence
        assert cfg.n_particles == t1["n_particles"][i]
        assert cfg.tau_v == t1["tau_v"][i]
        # phi = N (pi/6) d^3 / V agrees with the printed phi to its last printed digit
        assert abs(cfg.phi - t1["phi"][i]) <= rnd["phi"][i] * (1 + 1e-9)
        # Stokes' law with d = 105.4 / (2 delta / d) gives the printed tau_v to 0.3 % (docs/theory.md)
        assert theory.relaxation_time(t1["rho_p"][i], cfg.diameter) == pytest.approx(cfg.tau_v, rel=3e-3)
        assert cfg.warmup == pytest.approx(4.0 * cfg.tau_v) and cfg.sample == pytest.approx(3.0 * cfg.tau_v)


def test_variants_change_only_the_force():
    base = fcases.case_config("table1:3")
    yc = np.array([0.5 * base.ly, 10.0])
    ref = couette_profile(base.tau_v, y=yc)
    D = base.flow.diffusion(yc)
    # the flow interpolates the model with cubic splines (error ~1e-6 relative, docs/flow.md)
    assert D[:, 0, 0] == pytest.approx(ref["D_xx"], rel=1e-4)
    lam = fcases.case_config("table1:3:laminar")
    assert not lam.turbulence and np.all(lam.flow.diffusion(yc) == 0.0)
    assert lam.flow.mean_velocity(yc) == pytest.approx(ref["U"], rel=1e-4, abs=1e-9)
    dxx0 = fcases.case_config("table1:3:dxx0").flow.diffusion(yc)
    # D_xx = 0 scales u'_x by 0: D_xx and D_xy vanish, D_yy and D_zz are unchanged (fig. 21)
    assert np.all(dxx0[:, 0, :] == 0.0) and np.all(dxx0[:, :, 0] == 0.0)
    assert dxx0[:, 1, 1] == pytest.approx(D[:, 1, 1], rel=1e-12)
    assert dxx0[:, 2, 2] == pytest.approx(D[:, 2, 2], rel=1e-12)
    c = fcases.case_config("table1:13", warmup_tau=1.0, sample_tau=0.5, n=100)
    assert (c.warmup, c.sample, c.n_particles) == (1018.5, 509.25, 100)


def test_case_names_and_groups():
    assert fcases.expand_cases("table1:all") == [f"table1:{r}" for r in range(1, 17)]
    assert fcases.expand_cases(["table1:a:dxx0"]) == [f"table1:{r}:dxx0" for r in range(1, 6)]
    assert fcases.expand_cases(["table1:c", "table1:12-13", "table1:13:turbulent"]) == \
        [f"table1:{r}" for r in range(10, 17)]          # ':turbulent' is the default, not a new case
    assert fcases.case_stem("table1:13:turbulent") == fcases.case_stem("table1:13") == "table1_13"
    for bad, word in (("table1:17", "1 to 16"), ("table1:3:cold", "variant"), ("table1:0-3", "range"),
                      ("nosuchfile.toml", "neither")):
        with pytest.raises(ValueError, match=word):
            fcases.expand_cases([bad]) if "-" in bad else fcases.case_config(bad)


def test_case_from_toml_file(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text(fcases.case_config("table1:7", **TINY).to_toml())
    cfg = fcases.case_config(str(path), seed=3)
    assert cfg == fcases.case_config("table1:7", **TINY).replace(seed=3)
    assert fcases.case_stem(str(path)) == "mine"


# ---------------------------------------------------------------------------- sweep
def _summary(path):
    return particles.SimulationResult.from_netcdf(path).summary()


def test_sweep_skips_finished_and_redoes_stale(tmp_path, monkeypatch):
    out = tmp_path / "runs"
    paths = fsweep.run_sweep(["table1:7"], out, ensembles=2, progress=False, **TINY)
    assert [os.path.basename(p) for p in paths] == ["table1_7_member0.nc", "table1_7_member1.nc"]
    assert sorted(os.listdir(out)) == sorted([".ffs.lock", "table1_7_member0.nc", "table1_7_member1.nc",
                                              "table1_7_member0.summary.json", "table1_7_member1.summary.json"])
    # the stored hash is the SHA-256 of the configuration text stored in the same file, of
    # the package version and of the flow tables stored in the same file
    with h5netcdf.File(paths[0], "r") as f:
        toml_text, meta = f.attrs["config_toml"], json.loads(f.attrs["metadata_json"])
        tables = [f["flow"][name][...] for name in ("table_knots", "table_coef")]
    h = hashlib.sha256(f"{toml_text}\n# ffs {runner.package_version()}\n".encode())
    for t in tables:
        h.update(repr(t.shape).encode() + t.astype("<f8").tobytes())
    assert meta["config_sha256"] == h.hexdigest()
    assert meta["case"] == "table1:7" and meta["member"] == 0
    assert meta["base_seed"] == 7 and meta["seed"] == seeds.member_seed(7, "table1:7", 0)
    assert particles.SimulationConfig.from_toml(toml_text) == fcases.case_config("table1:7", **TINY).replace(
        seed=meta["seed"])

    mtimes = [os.stat(p).st_mtime_ns for p in paths]
    fsweep.run_sweep(["table1:7"], out, ensembles=2, progress=False, **TINY)
    assert [os.stat(p).st_mtime_ns for p in paths] == mtimes          # nothing redone

    with open(paths[1], "wb") as fh:                                   # a damaged file is redone
        fh.write(b"not netcdf")
    fsweep.run_sweep(["table1:7"], out, ensembles=2, progress=False, **TINY)
    assert os.stat(paths[0]).st_mtime_ns == mtimes[0]
    assert _summary(paths[1])["particle_steps"] == TINY["n"] * 50

    changed = dict(TINY, sample=40.0)                                  # a changed configuration reruns
    fsweep.run_sweep(["table1:7"], out, ensembles=2, progress=False, **changed)
    assert all(_summary(p)["particle_steps"] == TINY["n"] * 60 for p in paths)
    assert not [f for f in os.listdir(out) if f.endswith(".tmp")]

    mtimes = [os.stat(p).st_mtime_ns for p in paths]                   # another version reruns
    other = runner.package_version() + ".other"
    monkeypatch.setattr(runner, "package_version", lambda: other)
    fsweep.run_sweep(["table1:7"], out, ensembles=2, progress=False, **changed)
    assert all(os.stat(p).st_mtime_ns != m for p, m in zip(paths, mtimes))


def test_sweep_rejects_bad_input_before_work(tmp_path):
    for kwargs, word in ((dict(ensembles=0), "ensembles"),
                         (dict(workers=-1), "workers"),
                         (dict(n=-1), "n")):
        with pytest.raises(ValueError, match=word):
            fsweep.run_sweep(["table1:7", "table1:8"], tmp_path / "x", progress=False, **{**TINY, **kwargs})
    with pytest.raises(ValueError, match="variant"):
        fsweep.run_sweep(["table1:7", "table1:8:hot"], tmp_path / "x", progress=False, **TINY)
    assert not (tmp_path / "x").exists() or not os.listdir(tmp_path / "x")


def test_sweep_failures_are_collected(tmp_path, monkeypatch):
    calls = []

    def fake(task, **options):
        calls.append(task.case)
        if task.case == "table1:8":
            raise RuntimeError("boom")
        return task.path, 0.0

    monkeypatch.setattr(runner, "run_task", fake)
    with pytest.raises(runner.RunError, match="boom") as err:
        fsweep.run_sweep(["table1:7", "table1:8", "table1:9"], tmp_path, progress=False, **TINY)
    assert sorted(calls) == ["table1:7", "table1:8", "table1:9"]     # the others still ran
    assert list(err.value.failures) == [str(tmp_path / "table1_8_member0.nc")]


def test_overrides_parse_as_toml_values():
    assert parse_overrides(["n=200", "warmup_tau=2.5", "collisions=false", "profile=couette"]) == \
        {"n": 200, "warmup_tau": 2.5, "collisions": False, "profile": "couette"}
    with pytest.raises(ValueError, match="key=value"):
        parse_overrides(["n200"])


# ---------------------------------------------------------------------------- report
@pytest.fixture(scope="module")
def tiny_results(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    cases = ["table1:1", "table1:1:laminar", "table1:1:dxx0", "table1:7", "table1:13", "table1:13:laminar"]
    paths = fsweep.run_sweep(cases, out / "runs", ensembles=1, progress=False, **dict(TINY, n=60))
    return out, paths


def test_report_tables_hold_the_results(tiny_results):
    out, paths = tiny_results
    md_path = freport.write_report(out / "runs", out / "doc" / "report.md", figures=out / "doc" / "fig")
    text = open(md_path).read()
    pngs = sorted(os.listdir(out / "doc" / "fig"))
    assert {"profiles_a.png", "core_moments.png", "f_factor.png", "fig21_dxx0.png", "fig22_law.png",
            "fig23_radial_mean_square.png", "fig24_radial_pdf.png", "distributions_c.png"} <= set(pngs)
    assert all(os.path.getsize(out / "doc" / "fig" / p) > 5000 for p in pngs)
    for p in pngs:                                                   # linked relative to the report
        assert f"](fig/{p})" in text
    t1 = theory.load_table("table1")
    res13 = particles.SimulationResult.from_netcdf(out / "runs" / "table1_13_member0.nc")
    seen = 0
    for run in (1, 7, 13):
        pw = _summary(out / "runs" / f"table1_{run}_member0.nc")["collision_times"]["particle_wall"]
        row = next(ln for ln in text.splitlines() if ln.startswith(f"| {run} | {t1['tau_c_pp'][run - 1]:.4g} /"))
        if pw is None:
            assert f"{t1['tau_c_pw'][run - 1]:.4g} / — (not comparable)" in row   # n = 60: not Table 1's run
        else:
            seen += 1
            assert f"{t1['tau_c_pw'][run - 1]:.4g} / {pw:.4g} (not comparable)" in row
    assert seen >= 1
    # Table 4: printed values beside ours
    t4 = theory.load_table("table4")
    row4 = next(ln for ln in text.splitlines() if ln.startswith("| 13 | 1018.5 |"))
    xy = res13.summary()["core_moments"]["xy"]
    assert f"{t4['T_xy'][3]:.3g} / {xy:.3g}" in row4
    # F of eq. (4.1) recomputed from the two stored profiles
    lam = particles.SimulationResult.from_netcdf(out / "runs" / "table1_13_laminar_member0.nc").profiles
    mt = np.array([res13.profiles[f"moment_{k}"].values for k in ("xx", "yy", "zz")])
    m0 = np.array([lam[f"moment_{k}"].values for k in ("xx", "yy", "zz")])
    ok = np.all(np.isfinite(mt), axis=0) & np.all(np.isfinite(m0), axis=0)
    F = theory.f_factor(res13.profiles["y"].values[ok], np.maximum(mt[:, ok], 0), np.maximum(m0[:, ok], 0))
    rowF = next(ln for ln in text.splitlines() if re.match(r"\| 13 \| 18\.9 \|", ln))
    assert rowF.split("|")[3:6] == [f" {x:.3f} " for x in F]


def test_report_checks_conserve_particles(tiny_results):
    _, paths = tiny_results
    cases = freport.load_cases(paths)
    assert set(cases) == {"table1:1", "table1:1:laminar", "table1:1:dxx0", "table1:7", "table1:13",
                          "table1:13:laminar"}
    for c in cases.values():
        p = c.profiles
        # the concentration profile integrates to the particle count (every sample is in one bin)
        total = float(np.sum(p["concentration"].values * np.diff(p["y_edge"].values)))
        assert total == pytest.approx(c.config.n_particles, rel=1e-12)
    c = cases["table1:1"]
    assert c.centre_tau_D()[0, 0] * c.config.tau_v == pytest.approx(190.0, rel=1e-6)   # tau_v^2 D_xx (Table 2)
    assert cases["table1:1:dxx0"].centre_tau_D()[1, 1] == pytest.approx(c.centre_tau_D()[1, 1], rel=1e-12)


def test_report_needs_results(tmp_path):
    with pytest.raises(ValueError, match="no result files"):
        freport.write_report(tmp_path, tmp_path / "r.md")


# ---------------------------------------------------------------------------- CLI and reproduce
def test_registered_commands_run(tmp_path, capsys):
    parser = build_parser()
    runs = tmp_path / "runs"
    args = parser.parse_args(["sweep", "table1:9", "--out", str(runs), "--set", "n=30", "--set", "warmup=10",
                              "--set", "sample=20", "--ensembles", "2", "--workers", "0", "--no-progress"])
    args.func(args)
    assert _summary(runs / "table1_9_member1.nc")["particle_steps"] == 30 * 30
    args = parser.parse_args(["report", str(runs), "--out", str(tmp_path / "rep")])
    args.func(args)
    assert "wrote" in capsys.readouterr().out
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "| table1:9 | 30 |" in text and "| 2 |" in text       # two members, averaged
    args = parser.parse_args(["reproduce", "--quick", "--out", str(tmp_path / "q")])
    assert args.quick and args.workers is None and args.func.__name__ == "_reproduce"   # one worker per core


def test_quick_reproduction_set(tmp_path):
    cases, base = frepro.QUICK
    names = fcases.expand_cases(cases)
    assert len(names) == 13 and base == {"warmup_tau": 3.0, "sample_tau": 2.0}
    full = fcases.expand_cases(frepro.FULL[0])
    assert len(full) == 16 + 5 + 7 + 5 and frepro.FULL[1] == {"warmup_tau": 5.0, "sample_tau": 3.0}
    path = frepro.reproduce(tmp_path, quick=True, workers=0, progress=False, n=20, warmup=5.0, sample=10.0)
    text = open(path).read()
    assert text.startswith("# Reproduction (quick set)") and "13 run files" in text
    assert len([f for f in os.listdir(tmp_path / "runs") if f.endswith(".nc")]) == 13


def test_analysis_laws_and_section5_come_from_theory(tiny_results):
    from ffs import analysis

    St = np.array([0.0, 10.0, np.nan])
    law = analysis.fig21_law(St)
    # fig. 22 with D_xx = 0, in units of tau_v D_yy: 14 + 0.12 St^2; no shear rate, no value
    assert law[0] == 14.0 and law[1] == pytest.approx(26.0, rel=1e-15) and np.isnan(law[2])
    turb = analysis.by_variant(freport.load_cases(tiny_results[1]), "turbulent")
    rows = analysis.section5_rows(turb)
    assert rows, "runs 1 and 7 have a core T_xx"
    for r, row in rows.items():
        c, tD = turb[r], turb[r].centre_tau_D()
        n = c.config.n_particles / (c.config.lx * c.config.ly * c.config.lz)
        eps = theory.collision_parameter(c.config.tau_v, n, c.config.diameter, c.core("xx"))
        assert row["eps"] == pytest.approx(float(eps), rel=1e-14)
        assert row["predicted"] == pytest.approx(row["collisional"] + tD[1, 1] + tD[2, 2], rel=1e-14)
        assert row["collisional"] == pytest.approx(2 * row["T_xx"] * eps / (3 * (2 + eps)), rel=1e-12)  # (5.18)
