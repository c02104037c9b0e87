"""
Section 5.1 against the simulator
=================================

The radial distribution of section 5.1 and the simulator, in the regime the analysis is derived for.

A homogeneous periodic box, no mean shear, fluctuating force along x (D_xx), elastic hard
spheres, tau_v short compared with the collision time (eps << 1). Without collisions the
particles would form the "streamwise gas" of eq. (5.1): v_x Gaussian with T_xx = tau_v D_xx,
v_y = v_z = 0. Collisions turn streamwise into radial velocity, drag takes it away; the theory
(eqs. 5.2-5.18 as corrected in docs/theory.md) gives the radial density f(v_r) of eq. (5.16)
(theory.radial_pdf) and <v_r^2> = 2 T_xx eps / (3 (2 + eps)) (theory.radial_mean_square), with
eps = 2 tau_v n d^2 sqrt(pi T_xx) of eq. (5.15) (theory.collision_parameter).

What the simulation shows (numbers from ``FFS_EXAMPLES_LONG=1 python
docs/examples/section5_vs_simulation.py``, N = 4000, 40 tau_v of sampling; they are the module-level ``results`` and ``strict``):

1. With D_yy = D_zz = 0 exactly (``strict``) the molecular-chaos collision rate eps / tau_v that
   eqs. (5.13)-(5.15) assume is never reached, and the deficit grows with time and as eps -> 0
   (measured rate 0.38 eps / tau_v and <v_r^2> 0.46 of eq. 5.16 at eps = 0.05, d = 0.05 tau_v
   sqrt(T_xx)). A particle whose radial speed has decayed keeps its (y, z): it can only meet the
   particles of its own "lane" (a cylinder of diameter 2d along x), and it explores that lane by
   a random walk in x (the x velocity decorrelates in tau_v), not ballistically. The free path is
   about tau_v sqrt(T_xx) / eps, so for eps << 1 the lane is explored diffusively and its
   partners are used up: the pair distribution at contact is depleted, which is a failure of the
   molecular-chaos assumption, not an O(eps) correction. The limit eps -> 0 with strictly
   streamwise forcing is singular.
2. A weak transverse force restores molecular chaos without changing the physics of (5.16): with
   D_yy = D_zz = D_perp = 1e-3 D_xx a particle wanders sideways over several d between collisions,
   the collision rate comes to 0.9-1.0 eps / tau_v and is stationary, and <v_r^2> agrees with
   eq. (5.16) plus the transverse part 2 tau_v D_perp (the superposition the paper uses in
   fig. 23): ratio 1.05 at eps = 0.05 and 1.12 at eps = 0.2. The printed eq. (5.18), twice the
   corrected value, is excluded by many standard errors.
3. The remaining excess, growing about linearly with eps (~0.6-1 eps), is the expected O(eps)
   error of the analysis: it takes the collision partner from (5.1) (no radial velocity, and T_xx
   undrained), uses the loss rate of a slow particle, eps / tau_v, for every v_r (a particle with
   radial speed v_r meets partners faster), and neglects the radial velocity the partner brings
   in. The measured T_xx (drained by O(eps) below tau_v D_xx) is used in eps and in the
   prediction, which removes that one effect to leading order.

The engine is driven directly (particles.engine: EngineParams, Flow.uniform, initial_state,
advance) rather than through particles.simulate, because the comparison needs the radial speed
distribution out to several sqrt(T_xx) in fixed bins of v_r / sqrt(T_xx), while simulate's core
histograms span a few standard deviations of the sample. Initial velocities are the engine's
(v_x ~ N(0, tau_v D_xx), v_y, v_z ~ N(0, tau_v D_perp)).

Units: tau_v = 1, D_xx = 1 (T_xx = 1 without collisions), d = 0.05 (so that a particle's flight
after a collision, ~ tau_v sqrt(T_xx), spans many diameters); n follows from eps.

Sizes come from the environment so that tests can run it small:
FFS_S5_N (particles), FFS_S5_SAMPLE (sampling time in tau_v), FFS_S5_EPS (comma-separated eps);
by default 1000, 12 and "0.05,0.2", with ``FFS_EXAMPLES_LONG=1`` 4000, 40 and "0.05,0.1,0.2", and
then the script also writes docs/figures/section5_vs_simulation.png.
"""
import math
import os
import pathlib

import numpy as np
from scipy.integrate import quad

from ffs import theory
from ffs.particles.engine import EngineParams, Flow, advance, initial_state

LONG = os.environ.get("FFS_EXAMPLES_LONG", "") == "1"
#: docs/figures (sphinx-gallery runs the examples in this folder, without __file__)
FIGURES = (pathlib.Path(__file__).resolve().parent if "__file__" in globals() else pathlib.Path.cwd()).parent / "figures"
N = int(os.environ.get("FFS_S5_N", "4000" if LONG else "1000"))
SAMPLE = float(os.environ.get("FFS_S5_SAMPLE", "40" if LONG else "12"))
EPS = tuple(float(e) for e in os.environ.get("FFS_S5_EPS", "0.05,0.1,0.2" if LONG else "0.05,0.2").split(","))
TAU_V, D_XX, DIAMETER = 1.0, 1.0, 0.05
D_PERP = 1e-3             # weak transverse forcing that restores molecular chaos (notes, point 2)
DT = 0.05                 # exact OU kicks for uniform D: dt only sets the sampling interval
WARMUP = 4.0              # tau_v: the radial energy relaxes at 2 / tau_v
EVERY = 10                # steps between snapshots (0.5 tau_v)
BLOCKS = 8                # batch means for the standard errors
#: v_r / sqrt(T_xx) bin edges for the radial distribution
EDGES = np.array([0.0, 0.1, 0.3, 0.6, 1.0, 1.5, 2.0, 3.0, 5.0])


def box_for(eps, n_particles=N, T_xx=TAU_V * D_XX):
    """Cubic box side giving collision parameter eps (eq. 5.15) for n_particles at T_xx."""
    n = eps / (2.0 * TAU_V * DIAMETER ** 2 * math.sqrt(math.pi * T_xx))
    return (n_particles / n) ** (1.0 / 3.0)


def bin_probabilities(T_xx, eps, edges=EDGES):
    """2 pi int v f dv over each bin of v_r / sqrt(T_xx) for f of eq. (5.16) (quadrature)."""
    s = math.sqrt(T_xx)
    g = lambda v: 2.0 * math.pi * v * float(theory.radial_pdf(v, T_xx, eps))  # noqa: E731
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        lo = max(a * s, 1e-9)
        out.append(quad(g, lo, b * s, limit=200)[0])
    return np.array(out)


def compare(eps, seed=1, n_particles=N, sample=SAMPLE, d_perp=D_PERP):
    """Measured against predicted <v_r^2> (eq. 5.16 plus 2 tau_v d_perp) and bin probabilities."""
    L = box_for(eps, n_particles)
    p = EngineParams(lx=L, ly=L, lz=L, diameter=DIAMETER, tau_v=TAU_V, dt=DT, y_boundary="periodic",
                     collisions=True, seed=seed)
    flow = Flow.uniform(L, 0.0, np.diag([D_XX, d_perp, d_perp]))
    s = initial_state(p, flow, n_particles)
    s, _ = advance(s, p, flow, int(round(WARMUP / DT)))
    n_snap = max(BLOCKS, int(round(sample / DT)) // EVERY)
    per = n_snap // BLOCKS
    t_blk, r_blk, speeds, ncoll = np.zeros(BLOCKS), np.zeros(BLOCKS), [], 0
    for i in range(per * BLOCKS):
        s, c = advance(s, p, flow, EVERY)
        ncoll += int(c[0])
        w = np.asarray(s.vel) - np.asarray(s.vel).mean(axis=0)
        r2 = w[:, 1] ** 2 + w[:, 2] ** 2
        t_blk[i // per] += np.mean(w[:, 0] ** 2) / per
        r_blk[i // per] += np.mean(r2) / per
        speeds.append(np.sqrt(r2))
    T = float(t_blk.mean())
    n = n_particles / L ** 3
    eps_meas = float(theory.collision_parameter(TAU_V, n, DIAMETER, T))
    speeds = np.array(speeds).reshape(BLOCKS, per * n_particles) / math.sqrt(T)
    h_blk = np.array([np.histogram(b, bins=EDGES)[0] for b in speeds]) / (per * n_particles)
    sem = lambda x: float(np.std(x, ddof=1, axis=0).max() if np.ndim(x) > 1 else np.std(x, ddof=1)) / math.sqrt(BLOCKS)  # noqa: E731
    sampled = per * BLOCKS * EVERY * DT
    return {
        "eps_nominal": eps, "eps": eps_meas, "box": L, "T_xx": T, "T_xx_sem": sem(t_blk),
        "vr2": float(r_blk.mean()), "vr2_sem": sem(r_blk),
        "vr2_theory": float(theory.radial_mean_square(T, eps_meas)) + 2.0 * TAU_V * d_perp,
        "vr2_collisional": float(theory.radial_mean_square(T, eps_meas)), "d_perp": d_perp,
        "vr2_small_eps": float(theory.radial_mean_square_small_eps(T, eps_meas)),
        "bins": h_blk.mean(axis=0), "bins_sem": np.std(h_blk, ddof=1, axis=0) / math.sqrt(BLOCKS),
        "bins_theory": bin_probabilities(T, eps_meas),
        # measured collision rate per particle against eps / tau_v (eq. 5.15)
        "collision_rate": 2.0 * ncoll / (n_particles * sampled), "collision_rate_theory": eps_meas / TAU_V,
    }


results = {eps: compare(eps) for eps in EPS}
strict = compare(min(EPS), d_perp=0.0)          # D_yy = D_zz = 0 exactly (notes, point 1)
for r in list(results.values()) + [strict]:
    r["vr2_ratio"] = r["vr2"] / r["vr2_theory"]
    r["rate_ratio"] = r["collision_rate"] / r["collision_rate_theory"]


# %%
# The measured <v_r^2> and collision rate against section 5, and the radial speed
# distribution against eq. (5.16).

if __name__ == "__main__":
    import matplotlib.pyplot as plt

    print("eps    T_xx    <v_r^2> sim         theory (5.16)  ratio-1   rate sim/theory")
    for r in list(results.values()) + [strict]:
        print(f"{r['eps']:.3f}  {r['T_xx']:.4f}  {r['vr2']:.5f} ± {r['vr2_sem']:.5f}  {r['vr2_theory']:.5f}"
              f"      {r['vr2_ratio'] - 1:+.3f}    {r['rate_ratio']:.3f}   D_perp = {r['d_perp']:g}")
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
    e = np.array([r["eps"] for r in results.values()])
    ax[0].errorbar(e, [r["vr2"] / r["T_xx"] for r in results.values()],
                   yerr=[r["vr2_sem"] / r["T_xx"] for r in results.values()], fmt="o", label="simulation")
    ee = np.linspace(0.0, e.max() * 1.1, 50)
    ax[0].plot(ee, 2 * ee / (3 * (2 + ee)) + 2 * TAU_V * D_PERP, "k-", label="2 eps / (3 (2 + eps)) + 2 tau_v D_perp")
    ax[0].errorbar([strict["eps"]], [strict["vr2"] / strict["T_xx"]], yerr=[strict["vr2_sem"] / strict["T_xx"]],
                   fmt="x", color="r", label="simulation, D_perp = 0 (no molecular chaos)")
    ax[0].plot(ee, ee / 3, "k:", label="eps / 3 (small eps)")
    ax[0].set_xlabel("eps")
    ax[0].set_ylabel("<v_r^2> / T_xx")
    ax[0].legend(fontsize=7)
    mid = 0.5 * (EDGES[1:] + EDGES[:-1])
    for r in results.values():
        line, = ax[1].semilogy(mid, r["bins"] / np.diff(EDGES), "o", ms=4, label=f"sim eps = {r['eps']:.2f}")
        ax[1].semilogy(mid, r["bins_theory"] / np.diff(EDGES), "-", color=line.get_color(), lw=0.8)
    ax[1].set_xlabel("v_r / sqrt(T_xx)")
    ax[1].set_ylabel("probability per unit v_r / sqrt(T_xx)")
    ax[1].legend(fontsize=7, title="lines: eq. (5.16)", title_fontsize=7)
    fig.tight_layout()
    if LONG:
        out = FIGURES / "section5_vs_simulation.png"
        fig.savefig(out, dpi=110)
        print(f"wrote {out}")
