"""Checkpoints: a run stopped after checkpoint k and continued from it gives the arrays of the
run never stopped (the reference), bit for bit; a checkpoint of another run is refused; the
option is validated; the runner continues, discards or refuses checkpoints as documented."""
import importlib
import os

import numpy as np
import pytest

from ffs import particles
from ffs.particles.run import checkpoint
from ffs.batch import tasks as runner
from ffs.particles.run.config import ConfigError, SimulationConfig
from killed_runs import assert_same_run

sim = importlib.import_module("ffs.particles.run.simulate")


def _walls(**kw):
    """Walls and collisions: 80 spheres, 12 warm-up chunks of 3 steps and one of 2, 20 of sampling;
    a checkpoint after every chunk."""
    base = dict(lx=15.0, ly=12.0, lz=15.0, n=80, diameter=1.0, tau_v=2.0, shear_rate=0.2,
                D={"xx": 0.3, "yy": 0.1, "zz": 0.1, "xy": -0.05}, dt=0.2, seed=9, warmup=7.6, sample=12.0,
                sample_every=3, checkpoint_every=2)
    return SimulationConfig(**{**base, **kw})


class Stop(Exception):
    """The interruption of a run."""


def _stopped_after(monkeypatch, k):
    """Make the k-th checkpoint written the last: an exception right after it."""
    real = checkpoint.CheckpointWriter.write
    written = []

    def write(self, *args, **kwargs):
        real(self, *args, **kwargs)
        written.append(args[1])   # the phase
        if len(written) == k:
            raise Stop
    monkeypatch.setattr(checkpoint.CheckpointWriter, "write", write)
    return written


@pytest.mark.parametrize("k", [1, 13, 20])   # in the warm-up, at its end, in sampling
def test_a_run_stopped_after_checkpoint_k_and_continued_is_the_run_never_stopped(tmp_path, monkeypatch, k):
    cfg = _walls()
    ref = particles.simulate(cfg, progress=False)
    assert ref.summary()["collisions"]["particle_particle"] > 0 and ref.summary()["collisions"]["particle_wall"] > 0
    path = tmp_path / "run.checkpoint.npz"
    written = _stopped_after(monkeypatch, k)
    with pytest.raises(Stop):
        particles.simulate(cfg, progress=False, checkpoint=path)
    monkeypatch.undo()
    assert written[-1] == ("warmup" if k <= 13 else "sampling") and path.is_file()   # 13 ends the warm-up
    saved = checkpoint.load(path, cfg)
    assert saved.state.step == (3 * k if k < 13 else 38 + 3 * (k - 13))
    res = particles.simulate(cfg, progress=False, checkpoint=path)
    assert_same_run(ref, res)
    assert res.metadata["checkpoint_resumes"] == 1 and ref.metadata["checkpoint_resumes"] == 0
    assert res.summary()["step_seconds"] >= saved.info["step_seconds"]


def test_a_run_continued_twice_and_lees_edwards(tmp_path, monkeypatch):
    cfg = _walls(y_boundary="lees-edwards", checkpoint_every=7)
    ref = particles.simulate(cfg, progress=False)
    path = tmp_path / "le.checkpoint.npz"
    for k in (2, 3):   # stopped, continued and stopped again, then continued to the end
        _stopped_after(monkeypatch, k)
        with pytest.raises(Stop):
            particles.simulate(cfg, progress=False, checkpoint=path)
        monkeypatch.undo()
    res = particles.simulate(cfg, progress=False, checkpoint=path)
    assert res.final_state.le_offset > 0
    assert_same_run(ref, res)
    assert res.metadata["checkpoint_resumes"] == 2


def test_a_checkpoint_of_another_run_is_refused(tmp_path, monkeypatch):
    cfg = _walls()
    path = tmp_path / "run.checkpoint.npz"
    _stopped_after(monkeypatch, 2)
    with pytest.raises(Stop):
        particles.simulate(cfg, progress=False, checkpoint=path)
    monkeypatch.undo()
    with pytest.raises(checkpoint.CheckpointError, match="another configuration"):
        particles.simulate(cfg.replace(seed=10), progress=False, checkpoint=path)
    state = checkpoint.load(path, cfg).state
    with pytest.raises(checkpoint.CheckpointError, match="another initial state"):
        particles.simulate(cfg, progress=False, checkpoint=path, initial_state=state)
    monkeypatch.setattr(checkpoint, "package_version", lambda dist: "0.0.other")
    with pytest.raises(checkpoint.CheckpointError, match="another ffs version"):
        checkpoint.load(path, cfg)
    monkeypatch.undo()
    # the interval is no part of the identity: the same run with checkpoints every 11 steps goes on
    assert checkpoint.identity_problem(path, cfg.replace(checkpoint_every=11)) is None
    (tmp_path / "junk.npz").write_bytes(b"not a checkpoint")
    with pytest.raises(checkpoint.CheckpointError, match="cannot be read"):
        checkpoint.load(tmp_path / "junk.npz", cfg)


@pytest.mark.parametrize("value, interval", [(5000, (5000, None)), ("600s", (None, 600.0)),
                                             ("10min", (None, 600.0)), ("1.5 h", (None, 5400.0)), (None, (None, None))])
def test_checkpoint_every_in_steps_or_wall_time(value, interval):
    cfg = _walls(checkpoint_every=value)
    assert cfg.checkpoint_interval == interval
    assert SimulationConfig.from_toml(cfg.to_toml()) == cfg
    assert runner.config_hash(cfg) == runner.config_hash(_walls(checkpoint_every=None))


@pytest.mark.parametrize("value", [0, -3, 1.5, True, "10", "5 days", "0s", "-1min", "1e999s", [10]])
def test_bad_checkpoint_every_names_the_field(value):
    with pytest.raises(ConfigError, match=r"^\[run\] checkpoint_every: "):
        _walls(checkpoint_every=value)


def test_wall_time_checkpoints_fall_due_after_their_seconds(tmp_path):
    now = [100.0]
    cfg = _walls(checkpoint_every="2min")
    state = particles.State(np.full((80, 3), 6.0), np.zeros((80, 3)), step=40)
    writer = checkpoint.CheckpointWriter(tmp_path / "c.npz", cfg, "placed", state, clock=lambda: now[0])
    now[0] += 119.0
    assert not writer.due(state)
    now[0] += 1.0
    assert writer.due(state)
    writer.write(state, "warmup", 3, {}, 1.0, 2.0, 0)
    assert not writer.due(state)
    assert checkpoint.load(tmp_path / "c.npz", cfg).state.step == 40


def test_the_runner_continues_discards_or_refuses_checkpoints(tmp_path, monkeypatch):
    cfg = _walls()
    task = runner.Task(cfg, tmp_path / "m.nc")
    assert task.checkpoint_path == str(tmp_path / "m.checkpoint.npz")
    ref = particles.simulate(cfg, progress=False)
    _stopped_after(monkeypatch, 5)
    with pytest.raises(Stop):
        runner.run_tasks([task], progress=False)
    monkeypatch.undo()
    assert os.path.isfile(task.checkpoint_path) and not os.path.exists(task.path)
    stale = tmp_path / ".m.checkpoint.npz.abcd1234.tmp"   # left by a write that was killed
    stale.write_bytes(b"")
    other = runner.Task(cfg.replace(seed=10), task.path)
    with pytest.raises(checkpoint.CheckpointError, match="another configuration"):
        runner.run_tasks([other], progress=False, resume=True)
    assert not stale.exists() and os.path.isfile(task.checkpoint_path)
    with pytest.raises(ValueError, match="not both"):
        runner.run_tasks([task], force=True, resume=True)
    outcome, = runner.run_tasks([task], progress=False, resume=True)
    assert_same_run(ref, outcome.result())
    assert outcome.result().metadata["checkpoint_resumes"] == 1
    assert not os.path.exists(task.checkpoint_path)   # removed once the result is written
    assert_same_run(ref, particles.SimulationResult.from_netcdf(task.path))


def test_the_runner_discards_a_checkpoint_of_another_configuration_by_default(tmp_path, monkeypatch):
    cfg = _walls(sample=3.0)
    task = runner.Task(cfg, tmp_path / "m.nc")
    _stopped_after(monkeypatch, 2)
    with pytest.raises(Stop):
        runner.run_tasks([runner.Task(cfg.replace(seed=10), task.path)], progress=False)
    monkeypatch.undo()
    outcome, = runner.run_tasks([task], progress=False)
    assert outcome.result().metadata["checkpoint_resumes"] == 0   # started afresh
    assert_same_run(particles.simulate(cfg, progress=False), outcome.result())
    assert not os.path.exists(task.checkpoint_path)


def test_one_progress_bar_in_particle_steps_for_a_single_run(tmp_path, capsys):
    cfg = _walls(sample=3.0, checkpoint_every=None)
    runner.run_tasks([runner.Task(cfg, tmp_path / "m.nc")], progress=True)
    err = capsys.readouterr().err
    assert "particle-steps/s" in err and "runs)" not in err


def test_a_checkpoint_missing_an_accumulator_is_refused(tmp_path, monkeypatch):
    cfg = _walls()
    path = tmp_path / "run.checkpoint.npz"
    _stopped_after(monkeypatch, 15)   # in sampling
    with pytest.raises(Stop):
        particles.simulate(cfg, progress=False, checkpoint=path)
    monkeypatch.undo()
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != "hist.outside"}
    np.savez(path, **arrays)
    with pytest.raises(checkpoint.CheckpointError, match="not whole: hist.outside is missing"):
        particles.simulate(cfg, progress=False, checkpoint=path)
