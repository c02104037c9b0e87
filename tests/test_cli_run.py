"""`ffs run`: writes netCDF + summary JSON; a bad configuration writes nothing."""
import json
import os

from ffs.cli import main
from ffs.batch import tasks as runner
from ffs.particles.run import seeds


CONFIG = """
[box]
lx = 15.0
ly = 12.0
lz = 15.0
y_boundary = "walls"
[particles]
n = 40
diameter = 1.0
[fluid]
tau_v = 2.0
shear_rate = 0.1
D = { xx = 0.2, yy = 0.1, zz = 0.1 }
[run]
dt = 0.2
warmup = 2.0
sample = 4.0
seed = 3
[output]
bins = 6
"""


def test_run_writes_result_and_summary(tmp_path):
    from ffs import particles

    (tmp_path / "case.toml").write_text(CONFIG)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(out), "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [".ffs.lock", "case_member0.nc", "case_member0.summary.json"]
    res = particles.SimulationResult.from_netcdf(out / "case_member0.nc")
    assert json.loads((out / "case_member0.summary.json").read_text()) == {**res.summary(), "case": "case", "member": 0}
    # member 0 of case "case": the seed drawn from (seed 3, the case name, member 0)
    seed = seeds.member_seed(3, "case", 0)
    assert res.config == particles.SimulationConfig.from_toml(CONFIG).replace(seed=seed) and seed != 3
    assert (res.metadata["case"], res.metadata["member"], res.metadata["base_seed"]) == ("case", 0, 3)


def test_progress_in_a_log_is_whole_lines(tmp_path, capsys):
    """--progress with stderr not a terminal (capsys: a batch log) writes the bar as lines of
    their own, at the start and the end (the run is shorter than LOG_INTERVAL), and none of
    tqdm's carriage returns; without it nothing."""
    (tmp_path / "case.toml").write_text(CONFIG)
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(tmp_path / "a"), "--progress"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if "particle-steps" in ln]
    assert "\r" not in err and len(lines) == 2, err
    assert lines[0].startswith("ffs steps:   0%") and lines[1].startswith("ffs steps: 100%")
    assert "particle-steps/s" in lines[1]
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(tmp_path / "b")]) == 0
    assert "particle-steps" not in capsys.readouterr().err


def test_run_ensembles(tmp_path):
    (tmp_path / "case.toml").write_text(CONFIG)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(out), "--ensembles", "2", "--workers", "0",
                 "--no-progress"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [".ffs.lock", "case_ensemble.nc", "case_ensemble.summary.json", "case_member0.nc", "case_member0.summary.json",
                     "case_member1.nc", "case_member1.summary.json"]
    s = json.loads((out / "case_ensemble.summary.json").read_text())
    assert s["n_ensembles"] == 2 and s["seeds"] == [seeds.member_seed(3, "case", k) for k in (0, 1)]
    # ffs report reads the members of ffs run (the ensemble aggregate is no run of its own)
    assert main(["report", str(out), "--out", str(tmp_path / "rep")]) == 0
    row = next(ln for ln in (tmp_path / "rep" / "report.md").read_text().splitlines() if ln.startswith("| case | 40 |"))
    assert "| 2 |" in row                                    # two members, averaged


def test_bad_config_names_the_key_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text(CONFIG.replace("tau_v = 2.0", "tau_v = -2.0"))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "bad.toml"), "--out", str(out)]) == 3   # bad input
    assert "[fluid] tau_v: must be > 0" in capsys.readouterr().err
    assert not out.exists()


def test_rerun_keeps_finished_members(tmp_path, capsys):
    (tmp_path / "case.toml").write_text(CONFIG)
    out = tmp_path / "out"
    args = ["run", str(tmp_path / "case.toml"), "--out", str(out), "--ensembles", "2", "--workers", "0",
            "--no-progress"]
    assert main(args) == 0
    (out / "case_member1.nc").unlink()  # as if interrupted before the second member finished
    before = (out / "case_member0.nc").stat().st_mtime_ns
    capsys.readouterr()
    assert main(args) == 0
    log = capsys.readouterr().out
    assert "kept" in log and "case_member0.nc" in log.split("kept")[1].splitlines()[0]
    assert (out / "case_member0.nc").stat().st_mtime_ns == before and (out / "case_member1.nc").exists()
    # a changed configuration is not taken for a finished one
    (tmp_path / "case.toml").write_text(CONFIG.replace("tau_v = 2.0", "tau_v = 2.5"))
    capsys.readouterr()
    assert main(args) == 0
    assert "kept" not in capsys.readouterr().out


def test_run_and_sweep_share_one_finished_rule(tmp_path, capsys, monkeypatch):
    from ffs import particles, sweep
    from ffs.batch import tasks as runner

    (tmp_path / "case.toml").write_text(CONFIG)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(out), "--no-progress"]) == 0   # member 0 alone
    single = (out / "case_member0.nc").stat().st_mtime_ns
    paths = sweep.run_sweep([str(tmp_path / "case.toml")], out, ensembles=2, progress=False)
    assert (out / "case_member0.nc").stat().st_mtime_ns == single                  # kept by the sweep
    mtimes = [(out / p).stat().st_mtime_ns for p in paths]
    args = ["run", str(tmp_path / "case.toml"), "--out", str(out), "--ensembles", "2", "--workers", "0",
            "--no-progress"]
    capsys.readouterr()
    assert main(args) == 0                                  # the sweep's files are finished for run
    assert capsys.readouterr().out.count("kept") == 2
    assert [(out / p).stat().st_mtime_ns for p in paths] == mtimes
    other = runner.package_version() + ".other"             # a file of another version is redone by both
    monkeypatch.setattr(runner, "package_version", lambda: other)
    assert not any(runner.is_finished(t) for t in sweep.plan_sweep([str(tmp_path / "case.toml")], out, 2))
    assert main(args) == 0
    assert "kept" not in capsys.readouterr().out
    for p in paths:                                          # stamped with the hash of this version
        cfg = particles.SimulationResult.from_netcdf(p).config
        assert runner.stored_hash(p) == runner.config_hash(cfg)


def test_exit_codes_and_one_line_errors(tmp_path, capsys):
    """0 ok, 2 usage (argparse), 3 bad input (configuration, result file), 1 output not written;
    one line on stderr each, the traceback only with --debug."""
    import pytest

    (tmp_path / "README.md").write_text("# not a result file\n")
    assert main(["report", str(tmp_path / "README.md"), "--out", str(tmp_path / "rep")]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "README.md" in err
    assert "not a readable ffs result file" in err or "not a netCDF-4 file" in err
    assert main(["run", str(tmp_path / "missing.toml")]) == 3
    assert capsys.readouterr().err.count("\n") == 1
    assert main(["theory", "--out", "/proc/nope"]) == 1
    assert capsys.readouterr().err.count("\n") == 1
    assert main(["--debug", "report", str(tmp_path / "README.md"), "--out", str(tmp_path / "rep")]) == 3
    assert "Traceback" in capsys.readouterr().err
    with pytest.raises(SystemExit) as stop:
        main(["run"])
    assert stop.value.code == 2


def test_run_output_is_reportable_with_json_and_set(tmp_path, capsys):
    """ffs run table1:13 --set ... writes a file with its case; ffs report finds run 13 and flags
    n = 30 as not comparable; --json prints the summary on stdout; a truncated file is refused in
    one line; the folder of ``--ensembles 2`` (members and their mean file) is reported."""
    out = tmp_path / "r13"
    sets = ["--set", "n=30", "--set", "warmup=20", "--set", "sample=30", "--no-progress"]
    assert main(["run", "default", "--out", str(out), "--json", "--workers", "2"] + sets) == 0
    io = capsys.readouterr()
    assert "no effect on a single run" in io.err
    data = json.loads(io.out)
    (path,) = [p for p in data["files"] if p.endswith(".nc")]
    assert data["summaries"][path]["case"] == "table1:13" and data["summaries"][path]["particle_steps"] == 30 * 50
    assert main(["report", str(out), "--out", str(tmp_path / "rep")]) == 0
    text = (tmp_path / "rep" / "report.md").read_text()
    assert "No turbulent Table-1 run" not in text
    assert "table1:13: n = 30, warmup = 20, sample = 30: not comparable with Table 1" in text
    assert "| 13 | 419 / " in text and "(not comparable)" in text
    with open(path, "rb") as fh:
        (tmp_path / "cut.nc").write_bytes(fh.read(400))
    assert main(["report", str(tmp_path / "cut.nc"), "--out", str(tmp_path / "rep2")]) == 3
    assert "truncated" in capsys.readouterr().err
    ens = tmp_path / "e2"
    assert main(["run", "table1:13", "--out", str(ens), "--ensembles", "2", "--workers", "0"] + sets) == 0
    assert any(p.endswith("_ensemble.nc") for p in os.listdir(ens))
    assert main(["report", str(ens), "--out", str(tmp_path / "rep3")]) == 0
    assert "| table1:13 | 30 | 2.682 | 1018.5 | 20 | 30 | 1.0 | 2 |" in (tmp_path / "rep3" / "report.md").read_text()
    assert not [p for p in os.listdir(tmp_path / "rep3") if p.endswith(".tmp")]
