"""particles.runner: one "finished?" rule, outcomes in task order, failures collected or raised.

Independent references: SHA-256 of the configuration text and version stored in the file,
the results of particles.simulate called directly (counter-based random numbers: the same
numbers in any process), and the file modification times (a kept file is not rewritten).
Every simulation is 40 particles for 30 steps.
"""
import hashlib
import json

import numpy as np
import pytest

from ffs import particles
from ffs.batch import tasks as runner

CONFIG = particles.SimulationConfig(lx=15.0, ly=12.0, lz=15.0, y_boundary="walls", n=40, diameter=1.0, tau_v=2.0,
                                    shear_rate=0.1, D={"xx": 0.2, "yy": 0.1, "zz": 0.1}, dt=0.2, warmup=2.0,
                                    sample=4.0, seed=3, bins=6)


def test_outcomes_in_task_order_and_the_finished_rule(tmp_path):
    tasks = [runner.Task(CONFIG.replace(seed=s), tmp_path / f"m{s}.nc") for s in (5, 3, 4)]
    first = runner.run_tasks(tasks, progress=False)
    assert [o.status for o in first] == ["ran"] * 3
    assert [o.result().config.seed for o in first] == [5, 3, 4]
    # the stored hash is SHA-256 of the stored configuration text, the package version and the
    # flow's tables (the uniform flow: knots [0, ly], one interval)
    text = f"{CONFIG.replace(seed=5).to_toml()}\n# ffs {runner.package_version()}\n"
    coef = np.zeros((1, 7, 4))
    coef[0, 0, :2] = -0.1 * CONFIG.ly / 2, 0.1
    coef[0, 1:4, 0] = 0.2, 0.1, 0.1
    h = hashlib.sha256(text.encode())
    for t in (np.array([0.0, CONFIG.ly]), coef):
        h.update(repr(t.shape).encode() + t.tobytes())
    assert runner.stored_identity(tasks[0].path) == (h.hexdigest(), runner.package_version())
    mtimes = [(tmp_path / f"m{s}.nc").stat().st_mtime_ns for s in (5, 3, 4)]
    again = runner.run_tasks(tasks, progress=False)
    assert [o.status for o in again] == ["kept"] * 3
    assert [(tmp_path / f"m{s}.nc").stat().st_mtime_ns for s in (5, 3, 4)] == mtimes
    # a kept result is read back from its file: the same numbers as the run that wrote it
    assert again[1].result().summary()["core_moments"] == first[1].result().summary()["core_moments"]
    assert json.loads((tmp_path / "m3.summary.json").read_text()) == first[1].result().summary()
    assert [o.status for o in runner.run_tasks(tasks, progress=False, force=True)] == ["ran"] * 3


def test_unreadable_or_foreign_files_are_not_finished(tmp_path):
    (tmp_path / "bad.nc").write_bytes(b"not netcdf")
    assert runner.stored_identity(tmp_path / "bad.nc") == (None, None)
    assert runner.stored_identity(tmp_path / "missing.nc") == (None, None)
    task = runner.Task(CONFIG, tmp_path / "bad.nc")
    assert not runner.is_finished(task) and not runner.is_finished(runner.Task(CONFIG))
    # a file written for another configuration is not finished for this one
    runner.run_tasks([runner.Task(CONFIG.replace(seed=9), tmp_path / "other.nc")], progress=False)
    assert not runner.is_finished(runner.Task(CONFIG, tmp_path / "other.nc"))


def test_failures_raised_at_once_or_collected(tmp_path, monkeypatch):
    real = runner.run_task
    calls = []

    def flaky(task, **options):
        calls.append(task.config.seed)
        if task.config.seed == 4:
            raise RuntimeError("boom")
        return real(task, **options)

    monkeypatch.setattr(runner, "run_task", flaky)
    tasks = [runner.Task(CONFIG.replace(seed=s), tmp_path / f"m{s}.nc") for s in (3, 4, 5)]
    with pytest.raises(RuntimeError, match="boom") as err:
        runner.run_tasks(tasks, progress=False)
    assert not isinstance(err.value, runner.RunError)          # the task's own error
    assert calls == [3, 4] and not runner.is_finished(tasks[2])  # equal costs run in order; none after
    calls.clear()
    with pytest.raises(runner.RunError) as err:
        runner.run_tasks(tasks, progress=False, keep_going=True)
    assert calls == [4, 5]                                      # the finished one kept, the others ran
    assert list(err.value.failures) == [str(tmp_path / "m4.nc")] and "boom" in err.value.failures[tasks[1].path]
    assert runner.is_finished(tasks[0]) and runner.is_finished(tasks[2]) and not runner.is_finished(tasks[1])


def test_run_members_matches_simulate_and_reports_indices():
    configs = [CONFIG.replace(seed=s) for s in (7, 6)]
    seen = {}
    out = particles.run_members(configs, on_result=lambda i, r: seen.setdefault(i, r.config.seed))
    assert seen == {0: 7, 1: 6}
    ref = particles.simulate(configs[0], progress=False)
    assert out[0].summary()["core_moments"] == ref.summary()["core_moments"]
    with pytest.raises(TypeError, match="SimulationConfig"):
        runner.Task("not a config")
    with pytest.raises(ValueError, match="workers"):
        runner.run_tasks([runner.Task(CONFIG)], workers=-1)
