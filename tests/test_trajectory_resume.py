"""A trajectory across a kill: ``ffs run`` (checkpoints and a GSD trajectory) killed with
SIGKILL in sampling, after frames past its last checkpoint were written, then ``ffs run
--resume``: the trajectory holds every frame once, each chunk byte for byte that of an
uninterrupted run (the reference, through :func:`ffs.runs.run_config`), and nothing else is
left. In process: a run stopped between its finished trajectory and its result file goes on
from the finished file; a checkpoint whose trajectory is gone is refused with ``--resume`` and
discarded without."""
import json
import os
import signal
import time

import gsd.fl
import gsd.hoomd
import numpy as np
import pytest

from ffs.cli import main
from ffs.particles import SimulationConfig, SimulationResult
from ffs.particles.run import trajectory
from ffs.runs import run_config
from killed_runs import assert_same_result, ffs, small_run

#: 100 warm-up and 800 sampling steps; a checkpoint every 100 steps, a frame every 30.
CONFIG = small_run(40.0, "checkpoint_every = 100") + "trajectory_every = 30\n"


def assert_same_trajectory(a, b):
    """Two GSD files with the same frames, every chunk equal byte for byte."""
    with gsd.fl.open(str(a), "r") as x, gsd.fl.open(str(b), "r") as y:
        assert x.nframes == y.nframes
        names = sorted(x.find_matching_chunk_names(""))
        assert names == sorted(y.find_matching_chunk_names(""))
        for i in range(x.nframes):
            for name in names:
                assert x.chunk_exists(i, name) == y.chunk_exists(i, name), (i, name)
                if x.chunk_exists(i, name):
                    u, v = x.read_chunk(i, name), y.read_chunk(i, name)
                    assert u.dtype == v.dtype and np.array_equal(u, v), (i, name)


def _frames(path):
    try:
        with gsd.hoomd.open(str(path), "r") as f:
            return len(f)
    except Exception:  # noqa: BLE001 - a file being written may not read yet
        return 0


def _kept(cfg, ckpt):
    try:
        with np.load(ckpt, allow_pickle=False) as z:
            meta = json.loads(str(z["meta_json"][()]))
    except Exception:  # noqa: BLE001 - not there yet
        return None
    return trajectory.TrajectoryWriter.kept_frames(cfg, meta["phase"], meta["chunks"]) if meta["phase"] == "sampling" \
        else None


def test_kill_9_in_sampling_then_resume_keeps_every_frame_once(tmp_path):
    path = tmp_path / "resume.toml"
    path.write_text(CONFIG)
    cfg = SimulationConfig.from_toml_file(path)
    ref, out = tmp_path / "ref", tmp_path / "out"
    run_config(str(path), str(ref), progress=False, echo=lambda line: None)
    ckpt, part = out / "resume_member0.checkpoint.npz", out / "resume_member0.gsd.part"
    proc = ffs("run", path, "--out", out, "--no-progress")
    deadline, seen = time.monotonic() + 300, 0
    while proc.poll() is None and time.monotonic() < deadline:   # frames past a sampling checkpoint
        kept = _kept(cfg, ckpt)
        if kept is not None:
            seen = _frames(part)
            if seen > kept:
                break
        time.sleep(0.003)
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL, "the run ended before it was killed"
    kept = _kept(cfg, ckpt)
    assert kept is not None and _frames(part) >= seen > kept      # frames to drop on resume
    assert not (out / "resume_member0.gsd").exists() and not (out / "resume_member0.nc").exists()
    proc = ffs("run", path, "--out", out, "--no-progress", "--resume")
    assert proc.wait(timeout=300) == 0, proc.stderr.read().decode()
    final = out / "resume_member0.gsd"
    with gsd.hoomd.open(str(final)) as f:
        steps = [int(fr.configuration.step) for fr in f]
    assert steps == list(cfg.warmup_steps + trajectory.frame_offsets(cfg))   # none twice, none missing
    assert_same_trajectory(ref / "resume_member0.gsd", final)
    assert_same_result(str(ref / "resume_member0.nc"), str(out / "resume_member0.nc"))
    assert SimulationResult.from_netcdf(str(out / "resume_member0.nc")).metadata["checkpoint_resumes"] == 1
    names = sorted(os.listdir(out))
    assert names == [".ffs.lock", "resume_member0.gsd", "resume_member0.nc", "resume_member0.summary.json"], names


@pytest.fixture
def stopped_before_the_result(tmp_path, monkeypatch):
    """A run whose trajectory got its final name and whose result file was not written."""
    path = tmp_path / "small.toml"
    path.write_text(small_run(4.0, "checkpoint_every = 20") + "trajectory_every = 9\n")
    monkeypatch.setattr(SimulationResult, "to_netcdf", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 130   # a Ctrl-C's code
    monkeypatch.undo()
    out = tmp_path / "out"
    assert (out / "small_member0.gsd").is_file() and (out / "small_member0.checkpoint.npz").is_file()
    assert not (out / "small_member0.nc").exists()
    return path, out


def test_a_finished_trajectory_without_its_result_goes_on(stopped_before_the_result, tmp_path):
    path, out = stopped_before_the_result
    run_config(str(path), str(tmp_path / "ref"), progress=False, echo=lambda line: None)
    assert main(["run", str(path), "--out", str(out), "--no-progress", "--resume"]) == 0
    assert SimulationResult.from_netcdf(str(out / "small_member0.nc")).metadata["checkpoint_resumes"] == 1
    assert_same_trajectory(tmp_path / "ref" / "small_member0.gsd", out / "small_member0.gsd")
    assert sorted(os.listdir(out)) == [".ffs.lock", "small_member0.gsd", "small_member0.nc",
                                       "small_member0.summary.json"]


def test_a_checkpoint_whose_trajectory_is_gone(stopped_before_the_result, capsys):
    path, out = stopped_before_the_result
    os.remove(out / "small_member0.gsd")
    ckpt = out / "small_member0.checkpoint.npz"
    assert main(["run", str(path), "--out", str(out), "--no-progress", "--resume"]) == 3
    assert "frames written before the checkpoint are lost" in capsys.readouterr().err and ckpt.is_file()
    assert main(["run", str(path), "--out", str(out), "--no-progress"]) == 0      # discarded: from the start
    assert SimulationResult.from_netcdf(str(out / "small_member0.nc")).metadata["checkpoint_resumes"] == 0
    assert not ckpt.exists() and (out / "small_member0.gsd").is_file()
