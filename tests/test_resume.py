"""kill -9 of ``ffs run`` between checkpoints, then ``ffs run --resume``: the result file of a run
never interrupted, bit for bit (payload; timing fields aside), and no temporary file left.

The reference is an uninterrupted run of the same configuration into its own folder (through
:func:`ffs.runs.run_config`, the code of ``ffs run``). The interrupted run is a subprocess,
killed (SIGKILL) as soon as its first checkpoint file exists and before its result does; the
rerun with ``--resume`` must continue from that checkpoint (its metadata counts one resume).
About a second of steps; the subprocesses spend most of their time importing. In process:
``--resume`` refuses a checkpoint of another configuration (exit code 3), a plain rerun discards
it, and ``--force --resume`` is a usage error.
"""
import os
import signal
import time

import pytest

from ffs.cli import main
from ffs.particles import SimulationResult
from ffs.particles.run import checkpoint
from ffs.runs import run_config
from killed_runs import assert_same_result, ffs, small_run

CONFIG = small_run(40.0, "checkpoint_every = 20")


def ffs_run(cfg, out, *extra):
    return ffs("run", cfg, "--out", out, "--no-progress", *extra)


def test_kill_9_between_checkpoints_then_resume(tmp_path):
    cfg = tmp_path / "resume.toml"
    cfg.write_text(CONFIG)
    ref, out = tmp_path / "ref", tmp_path / "out"
    run_config(str(cfg), str(ref), progress=False, echo=lambda line: None)
    result, ckpt = out / "resume_member0.nc", out / "resume_member0.checkpoint.npz"
    proc = ffs_run(cfg, out)
    deadline = time.monotonic() + 300
    while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.002)
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL, "the run ended before it was killed"
    assert ckpt.is_file() and not result.exists()
    proc = ffs_run(cfg, out, "--resume")
    assert proc.wait(timeout=300) == 0, proc.stderr.read().decode()
    assert SimulationResult.from_netcdf(str(result)).metadata["checkpoint_resumes"] == 1
    assert_same_result(str(ref / "resume_member0.nc"), str(result))
    names = sorted(os.listdir(out))
    assert names == [".ffs.lock", "resume_member0.nc", "resume_member0.summary.json"], names   # no .tmp, no checkpoint


def test_resume_refuses_a_checkpoint_of_another_configuration_and_a_rerun_discards_it(tmp_path, monkeypatch, capsys):
    for seed in (1, 2):
        (tmp_path / f"s{seed}").mkdir()
        (tmp_path / f"s{seed}" / "small.toml").write_text(small_run(4.0, "checkpoint_every = 10", seed=seed))
    first, second = str(tmp_path / "s1" / "small.toml"), str(tmp_path / "s2" / "small.toml")

    real = checkpoint.CheckpointWriter.write

    def write_then_stop(*args, **kwargs):   # the run stops after its first checkpoint (^C: exit code 130)
        real(*args, **kwargs)
        raise KeyboardInterrupt
    monkeypatch.setattr(checkpoint.CheckpointWriter, "write", write_then_stop)
    assert main(["run", first, "--out", str(tmp_path / "out"), "--no-progress"]) == 130
    monkeypatch.undo()
    ckpt = tmp_path / "out" / "small_member0.checkpoint.npz"
    assert ckpt.is_file()
    assert main(["run", second, "--out", str(tmp_path / "out"), "--no-progress", "--resume"]) == 3
    assert "is of another configuration" in capsys.readouterr().err and ckpt.is_file()
    with pytest.raises(SystemExit) as usage:
        main(["run", second, "--out", str(tmp_path / "out"), "--force", "--resume"])
    assert usage.value.code == 2
    assert main(["run", second, "--out", str(tmp_path / "out"), "--no-progress"]) == 0   # discarded, run afresh
    result = SimulationResult.from_netcdf(str(tmp_path / "out" / "small_member0.nc"))
    assert result.metadata["checkpoint_resumes"] == 0 and not ckpt.exists()
