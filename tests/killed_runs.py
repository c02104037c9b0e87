"""What the checkpoint and kill -9 tests share: ``ffs`` started as a subprocess, and results
compared on their payload (every array and the summary, timing fields aside). On pytest's
``pythonpath`` (pyproject.toml), so that tests in every folder can import it."""
import os
import subprocess
import sys

import numpy as np

from ffs.particles import SimulationResult

#: Summary entries that measure time, not the physics (they differ between any two runs).
TIMING = ("wall_seconds", "step_seconds", "particle_steps_per_second")


def ffs(*args):
    """``ffs ARGS...`` as a subprocess that can be killed, its stderr kept."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    return subprocess.Popen([sys.executable, "-c", "import sys; from ffs.cli import main; sys.exit(main())",
                             *map(str, args)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def without_timing(d):
    if isinstance(d, dict):
        return {k: without_timing(v) for k, v in d.items() if not any(t in k for t in TIMING)}
    return d


def assert_same_result(a, b):
    """Two result files with the same configuration, summary, profiles, histograms and final state."""
    assert_same_run(SimulationResult.from_netcdf(a), SimulationResult.from_netcdf(b))


def assert_same_run(x, y):
    """Two SimulationResults with the same configuration, summary, profiles, histograms and final state."""
    assert x.config == y.config and without_timing(x.summary()) == without_timing(y.summary())
    for ds_x, ds_y in ((x.profiles, y.profiles), (x.histograms, y.histograms)):
        assert sorted(ds_x.variables) == sorted(ds_y.variables)
        for name in ds_x.variables:
            u, v = ds_x[name].values, ds_y[name].values
            assert np.array_equal(u, v, equal_nan=u.dtype.kind == "f"), name
    for name in ("pos", "vel", "step", "le_offset"):
        assert np.array_equal(getattr(x.final_state, name), getattr(y.final_state, name)), name


def small_run(sample, extra="", seed=11):
    """The TOML text of a run of 300 spheres in uniform shear between walls, about a second of
    steps per 10 time units of ``sample``; ``extra``: more lines of its [run] table."""
    return f"""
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
D = {{ xx = 0.2, yy = 0.1, zz = 0.1 }}
[run]
dt = 0.05
warmup = 5.0
sample = {sample}
seed = {seed}
{extra}
[output]
bins = 6
"""
