"""`ffs run`: writes netCDF + summary JSON; a bad configuration writes nothing."""
import json

from ffs.cli import main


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
    assert sorted(p.name for p in out.iterdir()) == [".ffs.lock", "case.nc", "case.summary.json"]
    res = particles.SimulationResult.from_netcdf(out / "case.nc")
    assert json.loads((out / "case.summary.json").read_text()) == res.summary()
    assert res.config == particles.SimulationConfig.from_toml(CONFIG)


def test_run_ensembles(tmp_path):
    (tmp_path / "case.toml").write_text(CONFIG)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "case.toml"), "--out", str(out), "--ensembles", "2", "--no-progress"]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [".ffs.lock", "case_ensemble.nc", "case_ensemble.summary.json", "case_seed3.nc", "case_seed3.summary.json",
                     "case_seed4.nc", "case_seed4.summary.json"]
    s = json.loads((out / "case_ensemble.summary.json").read_text())
    assert s["n_ensembles"] == 2 and s["seeds"] == [3, 4]


def test_bad_config_names_the_key_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text(CONFIG.replace("tau_v = 2.0", "tau_v = -2.0"))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "bad.toml"), "--out", str(out)]) == 2
    assert "[fluid] tau_v: must be > 0" in capsys.readouterr().err
    assert not out.exists()


def test_rerun_keeps_finished_members(tmp_path, capsys):
    (tmp_path / "case.toml").write_text(CONFIG)
    out = tmp_path / "out"
    args = ["run", str(tmp_path / "case.toml"), "--out", str(out), "--ensembles", "2", "--no-progress"]
    assert main(args) == 0
    (out / "case_seed4.nc").unlink()  # as if interrupted before the second member finished
    before = (out / "case_seed3.nc").stat().st_mtime_ns
    capsys.readouterr()
    assert main(args) == 0
    log = capsys.readouterr().out
    assert "kept" in log and "case_seed3.nc" in log.split("kept")[1].splitlines()[0]
    assert (out / "case_seed3.nc").stat().st_mtime_ns == before and (out / "case_seed4.nc").exists()
    # a changed configuration is not taken for a finished one
    (tmp_path / "case.toml").write_text(CONFIG.replace("tau_v = 2.0", "tau_v = 2.5"))
    capsys.readouterr()
    assert main(args) == 0
    assert "kept" not in capsys.readouterr().out


def test_run_and_sweep_share_one_finished_rule(tmp_path, capsys, monkeypatch):
    from ffs import particles, sweep
    from ffs.particles import runner

    (tmp_path / "case.toml").write_text(CONFIG)
    out = tmp_path / "out"
    paths = sweep.run_sweep([str(tmp_path / "case.toml")], out, ensembles=2, progress=False)
    mtimes = [(out / p).stat().st_mtime_ns for p in paths]
    args = ["run", str(tmp_path / "case.toml"), "--out", str(out), "--ensembles", "2", "--no-progress"]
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
