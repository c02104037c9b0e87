"""
Collisionless particles across the channel: simulator against kinetic solution
==============================================================================

For each case an ensemble of independent collisionless simulations (``collisions = false``) gives
the profiles n(y), U_p(y), <v'_i v'_j>(y) with a standard error per bin (``EnsembleResult``); the
steady collisionless kinetic equation, solved by ``kinetic.solve_channel`` on the same flow, tau_v,
bins and excluded layer d/2, gives them without noise. ``results[case]["z"]`` holds, per variable,
the largest abs(simulated - kinetic) / standard error over the bins, wall bins included.

Cases: ``bump``, a strongly inhomogeneous user profile (D_yy(y) varying fortyfold, U(y)
of the Couette shape) in a narrow channel, whose steady state the particles reach in a few tau_v;
``table1:1`` and ``table1:13``, the embedded Couette flow at the tau_v of runs 1 and 13 (Table 1)
with their diameters, the ``:nocoll`` variant. The short form (the default) runs ``bump`` alone,
12 members of 250 particles, 12 bins; ``FFS_EXAMPLES_LONG=1`` runs the three cases, 8 members of
4000 particles, 20 bins.

Sizes (environment): FFS_CH_CASES (comma-separated), FFS_CH_N particles per member, FFS_CH_K
members, FFS_CH_WARMUP and FFS_CH_SAMPLE (in tau_v), FFS_CH_BINS, FFS_CH_DT (the time step of the
Couette runs; their case's otherwise), FFS_CH_START ("kinetic", the default for the Couette runs,
or "own": the simulator's initial state), FFS_CH_YCELLS and FFS_CH_VCELLS (the kinetic grid;
100 x 256 cells in the short form, the solver's defaults in the long form).
``FFS_EXAMPLES_LONG=1 python docs/examples/channel_kinetic_vs_particles.py`` writes
docs/figures/channel_kinetic_vs_particles.png.
"""
import os
import pathlib

import numpy as np

from ffs import cases, kinetic, particles

LONG = os.environ.get("FFS_EXAMPLES_LONG", "") == "1"
#: docs/figures (sphinx-gallery runs the examples in this folder, without __file__)
FIGURES = (pathlib.Path(__file__).resolve().parent if "__file__" in globals() else pathlib.Path.cwd()).parent / "figures"
CASES = os.environ.get("FFS_CH_CASES", "bump,table1:1,table1:13" if LONG else "bump").split(",")
N = int(os.environ.get("FFS_CH_N", "4000" if LONG else "250"))
K = int(os.environ.get("FFS_CH_K", "8" if LONG else "12"))
TIMES = {"bump": (10.0, 20.0) if LONG else (8.0, 16.0), "table1": (4.0, 6.0)}   # warm-up and sampling in tau_v


def times(case):
    warm, sample = TIMES[case.split(":")[0]]
    return float(os.environ.get("FFS_CH_WARMUP", warm)), float(os.environ.get("FFS_CH_SAMPLE", sample))
BINS = int(os.environ.get("FFS_CH_BINS", "20" if LONG else "12"))
GRID = {} if LONG else {"y_cells": 100, "v_cells": 256}          # kinetic grid: the solver's defaults in the long form
GRID.update({k: int(os.environ[e]) for k, e in (("y_cells", "FFS_CH_YCELLS"), ("v_cells", "FFS_CH_VCELLS"))
             if e in os.environ})
VARIABLES = ("density", "mean_vx", "moment_xx", "moment_yy", "moment_zz", "moment_xy")


BUMP_TAU = 2.0


def bump_flow(ly=10.0):
    """A user profile: D_yy forty times smaller at the walls than at the centre, U(y) of the Couette shape."""
    y = np.linspace(0.0, ly, 81)
    s = np.sin(np.pi * y / ly)
    U = 2.0 * np.tanh(4.0 * (y / ly - 0.5))
    D_yy = 0.25 * (0.1 + 3.9 * s ** 4)
    return particles.Flow.from_arrays(y, U, 0.5 * (0.5 + s ** 2), D_yy, 0.3 * (0.3 + s ** 2), -0.3 * D_yy, ly=ly,
                                      source="bump profile")


def config(case, seed):
    warmup, sample = times(case)
    if case == "bump":
        flow = bump_flow()
        path = os.path.join(os.environ.get("TMPDIR", "/tmp"), "ffs_bump_profile.csv")
        y = np.linspace(0.0, flow.ly, 81)
        D = flow.diffusion(y)
        np.savetxt(path, np.column_stack([y, flow.mean_velocity(y), D[:, 0, 0], D[:, 1, 1], D[:, 2, 2], D[:, 0, 1]]),
                   delimiter=",", header="y,U,D_xx,D_yy,D_zz,D_xy", comments="")
        tau = BUMP_TAU
        return particles.SimulationConfig(lx=10.0, ly=flow.ly, lz=10.0, y_boundary="walls", n=N, diameter=0.1,
                                          collisions=False, tau_v=tau, profile=path, dt=0.1, seed=seed,
                                          warmup=warmup * tau, sample=sample * tau, bins=BINS)
    tau = cases.table1_run(int(case.split(":")[1]))["tau_v"]
    extra = {"dt": float(os.environ["FFS_CH_DT"])} if "FFS_CH_DT" in os.environ else {}
    return cases.case_config(f"{case}:nocoll", n=N, seed=seed, warmup=warmup * tau, sample=sample * tau, bins=BINS, **extra)


def kinetic_start(sol, cfg, seed):
    """A particles.State drawn from the kinetic solution (``ChannelSolution.sample``)."""
    pos, vel = sol.sample(cfg.n_particles, cfg.lx, cfg.lz, np.random.default_rng([seed, 2024]))
    return particles.State(pos=pos, vel=vel)


def compare(case):
    cfg = config(case, 1)
    sol = kinetic.channel_solution(cfg.flow, cfg.tau_v, marginal="xyz", gap=cfg.diameter, ly=cfg.ly, **GRID)
    kin = sol.profiles(BINS, cfg.n_particles)
    start = case.startswith("table1") and os.environ.get("FFS_CH_START", "kinetic") == "kinetic"   # slow wall layer
    members = [particles.simulate(config(case, seed), initial_state=kinetic_start(sol, cfg, seed) if start else None)
               for seed in range(1, K + 1)]
    ens = particles.EnsembleResult(members)
    sim, sem = ens.profiles_mean, ens.profiles_sem
    zb = {v: (sim[v].values - kin[v].values) / sem[v].values for v in VARIABLES}
    z = {v: float(np.nanmax(np.abs(zb[v]))) for v in VARIABLES}
    return {"sim": sim, "sem": sem, "kin": kin, "z": z, "z_bins": zb, "members": K, "particles": N}


results = {case: compare(case) for case in CASES}


def draw():
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(results), len(VARIABLES), figsize=(3.0 * len(VARIABLES), 2.6 * len(results)),
                             squeeze=False, constrained_layout=True)
    for row, (case, r) in zip(axes, results.items()):
        for ax, var in zip(row, VARIABLES):
            ax.errorbar(r["sim"].y, r["sim"][var], yerr=3 * r["sem"][var], fmt=".", ms=3, label="simulated (3 s.e.)")
            ax.plot(r["kin"].y, r["kin"][var], "-", lw=1.2, label="kinetic")
            ax.set_title(f"{case}: {var}", fontsize=8)
            ax.set_xlabel("y")
        row[0].legend(fontsize=6)
    return fig


# %%
# The largest standard-error distances per case, and the profiles: simulated (3 standard errors)
# against kinetic.

if __name__ == "__main__":
    for case, r in results.items():
        over = sum(int(np.sum(np.abs(zb) > 3.0)) for zb in r["z_bins"].values())
        print(case, "max |z| per variable", {k: round(v, 2) for k, v in r["z"].items()},
              f"bins beyond 3 s.e.: {over} of {BINS * len(VARIABLES)}")
    fig = draw()
    if LONG:
        fig.savefig(FIGURES / "channel_kinetic_vs_particles.png", dpi=110)
