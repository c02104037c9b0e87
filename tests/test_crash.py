"""kill -9 of ``ffs run --ensembles 3`` at random moments, then a rerun: the same files as a run
never interrupted, and no temporary file left. The members run in the process that is killed
(``--workers 0``); killed Dask workers and a killed Dask client are in test_distributed.py.

The reference is an uninterrupted run in its own folder. The interrupted folder gets a run
killed (SIGKILL) at a random moment, several times over, each kill landing on a run that
resumes the one before; then a run to the end. The final folder must hold the same file
names, payloads equal to the reference's (profiles, histograms, final state, summaries;
timing fields and dates left out) and no ``.tmp`` file. Each member is about a second of
engine work and loading; the whole test about 25 s.
"""
import json
import os
import random
import signal
import subprocess
import time

import xarray as xr

from killed_runs import assert_same_result, ffs, small_run, without_timing

CONFIG = small_run(10.0)
KILLS = 2


def ffs_run(cfg, out):
    return ffs("run", cfg, "--ensembles", "3", "--workers", "0", "--out", out)


def assert_same_payload(a, b):
    if a.endswith("_ensemble.nc"):
        for group in (None, "sem"):
            with xr.open_dataset(a, engine="h5netcdf", group=group) as x, \
                    xr.open_dataset(b, engine="h5netcdf", group=group) as y:
                assert x.load().drop_attrs().equals(y.load().drop_attrs()), (a, group)
    elif a.endswith(".nc"):
        assert_same_result(a, b)
    else:
        assert without_timing(json.load(open(a))) == without_timing(json.load(open(b))), a


def test_kill_9_at_random_moments_then_rerun(tmp_path):
    cfg = tmp_path / "crash.toml"
    cfg.write_text(CONFIG)
    ref, out = tmp_path / "ref", tmp_path / "out"
    t0 = time.perf_counter()
    proc = ffs_run(cfg, ref)
    assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()
    duration = time.perf_counter() - t0
    rng = random.Random(19)
    moments, killed = [], []
    for _ in range(KILLS):
        proc = ffs_run(cfg, out)
        moments.append(rng.uniform(0.3, 0.7) * duration)   # while members run (the reference may have been slower)
        try:
            proc.wait(timeout=moments[-1])
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
            assert proc.wait() == -signal.SIGKILL
            killed.append(sorted(os.listdir(out)) if out.exists() else [])
    assert killed, f"no run was still going at the moments {moments} (reference: {duration:.1f} s)"
    proc = ffs_run(cfg, out)
    assert proc.wait(timeout=120) == 0, proc.stderr.read().decode()
    names = sorted(n for n in os.listdir(out) if n != ".ffs.lock")
    assert names == sorted(n for n in os.listdir(ref) if n != ".ffs.lock"), (names, moments)
    assert len(names) == 8 and not any(n.endswith(".tmp") for n in os.listdir(out))
    for n in names:
        assert_same_payload(str(ref / n), str(out / n))
