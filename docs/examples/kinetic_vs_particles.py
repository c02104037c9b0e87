"""
Transient Fokker-Planck solution against simulator histograms
=============================================================

The transient solution of kinetic/ and the simulator's histograms, from the same Gaussian start.

Homogeneous shear: uniform mean velocity U = shear_rate (y - ly/2), constant anisotropic D with
D_xy != 0, no collisions (the left-hand side of eq. 2.1 with the shear term; the particles obey
dv' = -v'/tau_v dt - shear_rate v'_y e_x dt + F dt). Both start from v' Gaussian with the
covariance S0 below (narrower than the steady state, so the distribution spreads and tilts).

- kinetic: ``kinetic.solve_transient(tau_v, D, S0, TIMES, shear_rate)`` in the (v_x, v_y) plane,
  its marginals along x and y (``KineticSolution.marginal``) and covariance;
- particles: the engine driven directly (particles.engine), because the configuration-level
  ``particles.simulate`` starts from its own state (v = U(y) e_x + N(0, tau_v D(y)), see
  ``particles.engine.initial_state``) while this comparison needs the start S0: positions come
  from ``initial_state``, velocities are replaced by U(y) e_x + N(0, S0) drawn from
  ``numpy.random.default_rng(SEED)``; Lees-Edwards images in y, exact OU kicks;
- theory: ``theory.ou_covariance`` (the exact Gaussian solution) for both.

Results at module level: ``sim`` (covariances and histograms at TIMES), ``theory_cov``,
``kin`` (None while kinetic has no solve_transient), ``chi2`` (per time and axis: the
simulator's histogram against the kinetic marginal or, without it, the exact Gaussian).
Sizes from the environment: FFS_KP_N (particles; 4000, or 20000 with ``FFS_EXAMPLES_LONG=1``).
``FFS_EXAMPLES_LONG=1 python docs/examples/kinetic_vs_particles.py`` writes
docs/figures/kinetic_vs_particles.png.
Wall units are not needed: tau_v = 1 sets the time unit.
"""
import math
import os
import pathlib

import numpy as np
from scipy.special import erf

from ffs import kinetic
from ffs import theory
from ffs.particles.engine import EngineParams, Flow, State, advance, initial_state

LONG = os.environ.get("FFS_EXAMPLES_LONG", "") == "1"
#: docs/figures (sphinx-gallery runs the examples in this folder, without __file__)
FIGURES = (pathlib.Path(__file__).resolve().parent if "__file__" in globals() else pathlib.Path.cwd()).parent / "figures"
N = int(os.environ.get("FFS_KP_N", "20000" if LONG else "4000"))
SEED = 7
TAU_V = 1.0
SHEAR_RATE = 0.8
D2 = np.array([[1.0, -0.3], [-0.3, 0.4]])        # (v_x, v_y) block; D_zz separate
D_ZZ = 0.5
S0 = np.diag([0.15, 0.1])                        # initial covariance of (v'_x, v'_y)
TIMES = (0.25, 0.5, 1.0, 2.0)                    # in tau_v
DT = 0.02
L = 40.0
NBINS = 16                                       # histogram bins over +-4 standard deviations


def _sim():
    p = EngineParams(lx=L, ly=L, lz=L, diameter=0.01, tau_v=TAU_V, dt=DT, y_boundary="lees-edwards",
                     shear_rate=SHEAR_RATE, collisions=False, seed=SEED)
    D3 = np.zeros((3, 3))
    D3[:2, :2] = D2
    D3[2, 2] = D_ZZ
    flow = Flow.uniform(L, SHEAR_RATE, D3)
    s = initial_state(p, flow, N)
    rng = np.random.default_rng(SEED)
    pos = np.asarray(s.pos)
    U = SHEAR_RATE * (pos[:, 1] - 0.5 * L)
    vel = np.zeros((N, 3))
    vel[:, :2] = rng.multivariate_normal(np.zeros(2), S0, size=N)
    vel[:, 0] += U
    vel[:, 2] = rng.normal(0.0, math.sqrt(TAU_V * D_ZZ), size=N)
    s = State(pos, vel, 0, 0.0)
    out, done = [], 0
    for t in TIMES:
        k = int(round(t / DT)) - done
        s, _ = advance(s, p, flow, k)
        done += k
        pos, v = np.asarray(s.pos), np.asarray(s.vel)
        w = v[:, :2].copy()
        w[:, 0] -= SHEAR_RATE * (pos[:, 1] - 0.5 * L)
        out.append({"t": done * DT, "w": w, "cov": np.cov(w.T, ddof=1), "mean": w.mean(axis=0)})
    return out


def _edges(var):
    s = math.sqrt(var)
    return np.linspace(-4 * s, 4 * s, NBINS + 1)


def _gauss_bins(edges, var):
    c = 0.5 * (1 + erf(edges / math.sqrt(2 * var)))
    return np.diff(c)


def _kinetic_bins(sol, axis, edges, per_bin=6):
    """Probability of each bin from the kinetic marginal (trapezoid on per_bin points per bin)."""
    out = []
    for a, b in zip(edges[:-1], edges[1:]):
        pts = np.linspace(a, b, per_bin + 1)
        _, f = sol.marginal(axis, pts)
        out.append(np.trapezoid(f, pts))
    return np.array(out)


sim = _sim()
theory_cov = [theory.ou_covariance(r["t"], TAU_V, D2, S0, SHEAR_RATE) for r in sim]
kin = None
if hasattr(kinetic, "solve_transient"):
    kin = kinetic.solve_transient(TAU_V, D2, S0, [r["t"] for r in sim], shear_rate=SHEAR_RATE)

chi2 = []   # one dict per time: axis -> (chi2, dof, reference name)
for i, r in enumerate(sim):
    row = {}
    for axis in (0, 1):
        var = float(theory_cov[i][axis, axis])
        edges = _edges(var)
        obs = np.histogram(r["w"][:, axis], bins=edges)[0]
        if kin is not None:
            exp, ref = _kinetic_bins(kin[i], axis, edges), "kinetic"
        else:
            exp, ref = _gauss_bins(edges, var), "exact Gaussian"
        exp = exp * N
        keep = exp > 5          # the usual validity condition of the chi-square statistic
        row[axis] = (float(np.sum((obs[keep] - exp[keep]) ** 2 / exp[keep])), int(keep.sum() - 1), ref)
    chi2.append(row)


# %%
# Covariances at each time, and the histograms of v'_x and v'_y against the kinetic marginals
# and the exact Gaussian.

if __name__ == "__main__":
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, len(sim), figsize=(3.2 * len(sim), 5.5), squeeze=False)
    for i, r in enumerate(sim):
        print(f"t = {r['t']:.2f} tau_v  cov sim {np.round(r['cov'], 4).tolist()}  exact "
              f"{np.round(theory_cov[i], 4).tolist()}"
              + (f"  kinetic {np.round(kin[i].covariance(), 4).tolist()}" if kin is not None else ""))
        for axis, name in ((0, "v'_x"), (1, "v'_y")):
            var = float(theory_cov[i][axis, axis])
            edges = _edges(var)
            h = np.histogram(r["w"][:, axis], bins=edges, density=True)[0]
            mid = 0.5 * (edges[1:] + edges[:-1])
            ax[axis, i].semilogy(mid, h, "o", ms=3, label="particles")
            x = np.linspace(edges[0], edges[-1], 200)
            ax[axis, i].semilogy(x, np.exp(-x ** 2 / (2 * var)) / math.sqrt(2 * math.pi * var), "k:", lw=0.8,
                                 label="exact Gaussian")
            if kin is not None:
                ax[axis, i].semilogy(*kin[i].marginal(axis, x), "-", lw=0.8, label="kinetic")
            c2, dof, ref = chi2[i][axis]
            ax[axis, i].set_title(f"t = {r['t']:g}, chi2/dof = {c2 / max(dof, 1):.2f} ({ref})", fontsize=7)
            ax[axis, i].set_xlabel(name)
    ax[0, 0].legend(fontsize=6)
    fig.tight_layout()
    if LONG:
        out = FIGURES / "kinetic_vs_particles.png"
        fig.savefig(out, dpi=110)
        print(f"wrote {out}")
