"""False-alarm rate of the equilibration test (particles.simulate, summary()["equilibrated"]).

Stationary runs: collisionless Ornstein-Uhlenbeck particles in a periodic box without shear,
started from the exact stationary Gaussian N(0, tau_v D) (the engine's initial state), so every
sampled observable is stationary from step 0; and channel runs of Table 1 with a short sampling
period after a long warm-up. Non-stationary: run 13 with warm-up = sampling = 300 (tau_v = 1018.5).

    PYTHONPATH=src python benchmarks/equilibration_false_alarms.py [OU runs] [channel runs]
"""
import sys
import warnings

import numpy as np

from ffs import particles
from ffs.cases import case_config

K_VALUES = (3.0, 4.0)


def ou_runs(n_runs):
    zs = []
    for seed in range(n_runs):
        cfg = particles.SimulationConfig(lx=20.0, ly=20.0, lz=20.0, y_boundary="periodic", n=200, diameter=1.0,
                                         collisions=False, tau_v=1.0, D={"xx": 1.0, "yy": 0.5, "zz": 0.5},
                                         dt=0.05, warmup=0.0, sample=20.0, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            zs.append(particles.simulate(cfg, progress=False).summary()["equilibration"]["max_abs_z"])
    return np.array(zs)


def channel_runs(n_runs, case="table1:1"):
    """Channel runs after a long warm-up (10 tau_v), 3 tau_v of sampling, N = 400."""
    zs = []
    for k in range(n_runs):
        cfg = case_config(case, n=400, warmup_tau=10.0, sample_tau=3.0, seed=1000 + k)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            zs.append(particles.simulate(cfg, progress=False).summary()["equilibration"]["max_abs_z"])
    return np.array(zs)


def short_warmup():
    cfg = case_config("table1:13", warmup=300.0, sample=300.0)
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        s = particles.simulate(cfg, progress=False).summary()
    return s, [str(x.message) for x in w]


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 200
    z = ou_runs(n)
    for k in K_VALUES:
        hits = int(np.sum(z > k))
        p = hits / n
        print(f"OU stationary, {n} runs: max|z| > {k:g} in {hits} ({p:.1%} +- {np.sqrt(p * (1 - p) / n):.1%})")
    m = int(sys.argv[2]) if len(sys.argv) > 2 else 0
    if m:
        zc = channel_runs(m)
        for k in K_VALUES:
            print(f"table1:1 (N = 400), warm-up 10 tau_v, {m} runs: max|z| > {k:g} in {int(np.sum(zc > k))}")
    s, w = short_warmup()
    print("table1:13, warm-up 300, sampling 300: T_xx =", s["core_moments"]["xx"], "equilibrated =",
          s["equilibrated"], "max|z| =", s["equilibration"]["max_abs_z"], "worst:", s["equilibration"]["worst"])
    print("warning:", w)
