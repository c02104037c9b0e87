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
import sys
import time

import numpy as np
import xarray as xr

from ffs.particles import SimulationResult

CONFIG = """
[box]
lx = 20.0
ly = 12.0
lz = 20.0
[particles]
n = 300
diameter = 1.0
[fluid]
tau_v = 2.0
shear_rate = 0.1
D = { xx = 0.2, yy = 0.1, zz = 0.1 }
[run]
dt = 0.05
warmup = 5.0
sample = 10.0
seed = 11
[output]
bins = 6
"""
#: Summary entries that measure time, not the physics (they differ between any two runs).
TIMING = ("wall_seconds", "step_seconds", "particle_steps_per_second")
KILLS = 2


def ffs_run(cfg, out):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    return subprocess.Popen([sys.executable, "-c", "import sys; from ffs.cli import main; sys.exit(main())",
                             "run", str(cfg), "--ensembles", "3", "--workers", "0", "--out", str(out)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def without_timing(d):
    if isinstance(d, dict):
        return {k: without_timing(v) for k, v in d.items() if not any(t in k for t in TIMING)}
    return d


def assert_same_payload(a, b):
    if a.endswith("_ensemble.nc"):
        for group in (None, "sem"):
            with xr.open_dataset(a, engine="h5netcdf", group=group) as x, \
                    xr.open_dataset(b, engine="h5netcdf", group=group) as y:
                assert x.load().drop_attrs().equals(y.load().drop_attrs()), (a, group)
    elif a.endswith(".nc"):
        x, y = SimulationResult.from_netcdf(a), SimulationResult.from_netcdf(b)
        assert x.config == y.config and without_timing(x.summary()) == without_timing(y.summary())
        assert x.profiles.equals(y.profiles) and x.histograms.equals(y.histograms)
        np.testing.assert_array_equal(x.final_state.pos, y.final_state.pos)
        np.testing.assert_array_equal(x.final_state.vel, y.final_state.vel)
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
        moments.append(rng.uniform(0.45, 0.95) * duration)   # after the imports, while members run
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
