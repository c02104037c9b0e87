"""Colliding particles across the channel: the simulator against the kinetic solution with ES-BGK collisions.

For each Table 1 run an ensemble of independent simulations with hard-sphere collisions (the
``table1:N`` case, elastic) gives n(y), U_p(y), <v'_i v'_j>(y) per bin with the standard error of
the ensemble mean; ``kinetic.solve_channel(..., collisions=kinetic.HardSpheres(n, d))`` gives them
on the same flow, tau_v, bins and excluded layer d/2. Each member starts from a state drawn from
the kinetic solution (the collisionless wall layer fills in ~20 tau_v from the simulator's own
start, docs/kinetic.md), warms up, then samples.

Sizes (environment): FFS_CC_CASES (comma-separated run numbers, default 1,7,10,13), FFS_CC_K
members, FFS_CC_WARMUP and FFS_CC_SAMPLE (in tau_v), FFS_CC_BINS, FFS_CC_YCELLS, FFS_CC_VCELLS (the
kinetic grid), FFS_CC_OUT (a JSON file for the per-bin table). Run on one thread:
``NUMBA_NUM_THREADS=1 python benchmarks/kinetic_collisions_vs_particles.py``;
``python benchmarks/kinetic_collisions_vs_particles.py --figure RESULTS.json FIG.png`` draws the
profiles of such a JSON file (docs/figures/kinetic_collisions_vs_particles.png).
"""
import json
import os
import time

import numpy as np

from ffs import cases, kinetic, particles

RUNS = [int(r) for r in os.environ.get("FFS_CC_CASES", "1,7,10,13").split(",")]
K = int(os.environ.get("FFS_CC_K", "6"))
WARMUP = float(os.environ.get("FFS_CC_WARMUP", "2"))
SAMPLE = float(os.environ.get("FFS_CC_SAMPLE", "16"))
BINS = int(os.environ.get("FFS_CC_BINS", "20"))
GRID = dict(y_cells=int(os.environ.get("FFS_CC_YCELLS", "150")), v_cells=int(os.environ.get("FFS_CC_VCELLS", "384")))
VARIABLES = ("density", "mean_vx", "moment_xx", "moment_yy", "moment_zz", "moment_xy")


def config(run, seed):
    tau = cases.table1_run(run)["tau_v"]
    return cases.case_config(f"table1:{run}", seed=seed, warmup=WARMUP * tau, sample=SAMPLE * tau, bins=BINS)


def spheres(cfg):
    """The collision model's particles: N / (lx ly lz) per unit volume, diameter d."""
    return kinetic.HardSpheres(cfg.n_particles / (cfg.lx * cfg.ly * cfg.lz), cfg.diameter)


def kinetic_start(sol, cfg, seed):
    """A particles.State drawn from the kinetic solution (``ChannelSolution.sample``), x and z
    redrawn for one sphere of every overlapping pair until none overlap."""
    from scipy.spatial import cKDTree
    rng = np.random.default_rng([seed, 2025])
    pos, vel = sol.sample(cfg.n_particles, cfg.lx, cfg.lz, rng)
    for _ in range(100):
        pairs = cKDTree(pos, boxsize=[cfg.lx, 4 * cfg.ly, cfg.lz]).query_pairs(cfg.diameter * (1 + 1e-6), output_type="ndarray")
        if pairs.size == 0:
            break
        redo = np.unique(pairs[:, 1])
        pos[redo, 0], pos[redo, 2] = rng.random(redo.size) * cfg.lx, rng.random(redo.size) * cfg.lz
    return particles.State(pos=pos, vel=vel)


def compare(run):
    cfg = config(run, 1)
    t = time.perf_counter()
    sol = kinetic.channel_solution(cfg.flow, cfg.tau_v, gap=cfg.diameter, ly=cfg.ly, collisions=spheres(cfg), **GRID)
    kin_seconds = time.perf_counter() - t
    kin = sol.profiles(BINS, cfg.n_particles)
    t = time.perf_counter()
    members = [particles.simulate(config(run, s), initial_state=kinetic_start(sol, cfg, s)) for s in range(1, K + 1)]
    sim_seconds = time.perf_counter() - t
    ens = particles.EnsembleResult(members)
    sim, sem = ens.profiles_mean, ens.profiles_sem
    out = {"run": run, "tau_v": cfg.tau_v, "members": K, "particles": cfg.n_particles, "warmup_tau": WARMUP,
           "sample_tau": SAMPLE, "bins": BINS, "kinetic_seconds": kin_seconds, "simulation_seconds": sim_seconds,
           "iterations": sol.info["iterations"], "y": kin.y.values.tolist(),
           "collision_time_kinetic_centre": float(1.0 / np.interp(cfg.ly / 2, sol.y, sol.info["nu"])),
           "collision_time_simulated": float(np.mean([m.summary()["collision_times"]["particle_particle"] for m in members]))}
    for v in VARIABLES:
        out[v] = {"kinetic": kin[v].values.tolist(), "simulated": sim[v].values.tolist(), "sem": sem[v].values.tolist()}
    return out


def summary(r, core=slice(2, -2)):
    """Per variable: largest |sim - kin| / max|kin| over the core bins (away from the two bins at each
    wall), that over all bins, the largest |z| = |sim - kin| / s.e. in the core, and the median s.e.
    relative to max|kin| in the core."""
    rows = {}
    for v in VARIABLES:
        k, s, e = (np.asarray(r[v][key]) for key in ("kinetic", "simulated", "sem"))
        scale = np.max(np.abs(k))
        rows[v] = {"core_dev": float(np.max(np.abs(s - k)[core]) / scale), "all_dev": float(np.max(np.abs(s - k)) / scale),
                   "core_z": float(np.max(np.abs((s - k) / e)[core])), "core_se": float(np.median(e[core]) / scale)}
    return rows


def draw(results, path):
    """Per profile, each run's simulated bins (with 3 standard errors) and kinetic solution, scaled by
    the kinetic profile's largest value."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(12, 6.4), constrained_layout=True)
    for ax, v in zip(axes.ravel(), VARIABLES):
        for r in results:
            y = np.asarray(r["y"])
            y = y / (y[0] + y[-1])      # the bin centres are symmetric about ly / 2
            k, s, e = (np.asarray(r[v][key]) for key in ("kinetic", "simulated", "sem"))
            scale = np.max(np.abs(k))
            line, = ax.plot(y, k / scale, "-", lw=1.2, label=f"run {r['run']} kinetic (ES-BGK)")
            ax.errorbar(y, s / scale, yerr=3 * e / scale, fmt=".", ms=4, color=line.get_color(),
                        label=f"run {r['run']} simulated (3 s.e.)")
        ax.set_xlabel("y / ly")
        ax.set_ylabel(f"{v} / max |kinetic|")
    axes[0, 0].legend(fontsize=6)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    import sys

    if "--figure" in sys.argv:
        source, target = sys.argv[sys.argv.index("--figure") + 1:][:2]
        with open(source) as fh:
            print(draw(json.load(fh), target))
        sys.exit()
    results = []
    for run in RUNS:
        r = compare(run)
        results.append(r)
        print(f"run {run}: kinetic {r['kinetic_seconds']:.0f} s ({r['iterations']} sweeps), simulation "
              f"{r['simulation_seconds']:.0f} s; collision time centre kinetic {r['collision_time_kinetic_centre']:.0f}, "
              f"simulated (whole channel) {r['collision_time_simulated']:.0f}", flush=True)
        for v, row in summary(r).items():
            print(f"  {v:10s} core dev {row['core_dev']:.3f}  all-bins dev {row['all_dev']:.3f}  core max|z| "
                  f"{row['core_z']:.1f}  core s.e. {row['core_se']:.3f}", flush=True)
        if "FFS_CC_OUT" in os.environ:
            with open(os.environ["FFS_CC_OUT"], "w") as fh:
                json.dump(results, fh)
