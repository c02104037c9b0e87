"""channel_report.collisionless_section on real (small) collisionless runs: markdown and figure."""
import numpy as np

from ffs import channel_report, particles


def test_collisionless_section_tabulates_and_draws(tmp_path):
    cfg = particles.SimulationConfig(lx=10.0, ly=8.0, lz=10.0, y_boundary="walls", n=300, diameter=0.1,
                                     collisions=False, tau_v=2.0, shear_rate=0.2,
                                     D={"xx": 0.3, "yy": 0.2, "zz": 0.25, "xy": -0.05},
                                     dt=0.1, warmup=10.0, sample=20.0, bins=8, seed=1)
    ens = particles.EnsembleResult([particles.simulate(cfg.replace(seed=s)) for s in (1, 2, 3)])
    with_coll = particles.simulate(cfg.replace(collisions=True, n=50, warmup=1.0, sample=1.0))
    md, path = channel_report.collisionless_section({"uniform:nocoll": ens, "uniform": with_coll}, str(tmp_path),
                                                    y_cells=40, v_cells=32)
    assert path is not None and (tmp_path / "collisionless_kinetic_vs_particles.png").stat().st_size > 1000
    rows = [ln for ln in md.splitlines() if ln.startswith("| uniform")]
    assert len(rows) == 1 and rows[0].startswith("| uniform:nocoll |")      # the collisional run is left out
    z = np.array([float(c) for c in rows[0].strip("| ").split(" | ")[1:]])
    assert z.size == len(channel_report.PANELS) and np.all(np.isfinite(z)) and np.all(z >= 0)   # in standard errors
    assert channel_report.collisionless_section({"uniform": with_coll}, str(tmp_path)) == ("", None)


def test_nocoll_variant_changes_only_the_collisions():
    from ffs import cases

    base, free = cases.case_config("table1:13"), cases.case_config("table1:13:nocoll")
    assert base.collisions and not free.collisions
    assert free.replace(collisions=True) == base
    assert cases.expand_cases(["table1:1-2:nocoll"]) == ["table1:1:nocoll", "table1:2:nocoll"]


def test_collisional_section_agrees_where_the_model_is_exact(tmp_path):
    """With isotropic forcing and no shear the local Gaussian is steady with or without collisions,
    so the ES-BGK solution and the simulation with collisions agree within their standard errors."""
    cfg = particles.SimulationConfig(lx=10.0, ly=8.0, lz=10.0, y_boundary="walls", n=200, diameter=0.5,
                                     collisions=True, tau_v=2.0, D={"xx": 0.2, "yy": 0.2, "zz": 0.2},
                                     dt=0.1, warmup=10.0, sample=20.0, bins=6, seed=1)
    ens = particles.EnsembleResult([particles.simulate(cfg.replace(seed=s)) for s in range(1, 9)])
    assert sum(r.summary()["collisions"]["particle_particle"] for r in ens.results) > 100   # collisions happen
    md, path = channel_report.collisional_section({"iso": ens, "other": ens.results[0]}, str(tmp_path),
                                                  y_cells=40, v_cells=48)
    assert path.endswith("collisional_kinetic_vs_particles.png") and (tmp_path / path.split("/")[-1]).stat().st_size > 1000
    rows = {ln.split(" | ")[0][2:]: ln for ln in md.splitlines() if ln.startswith("| iso") or ln.startswith("| other")}
    z = np.array([float(c) for c in rows["iso"].strip("| ").split(" | ")[1:]])
    # largest deviation over 6 bins x 6 profiles, in standard errors of 8 members (t with 7 degrees of
    # freedom: |t| > 7 has probability 2e-4 per bin); the seeds are fixed, so the outcome is too
    assert np.all(np.isfinite(z)) and z.max() < 7.0, rows["iso"]
    assert "(rel.)" in rows["other"]                                    # one member: relative deviations
    assert "ES-BGK" in md
