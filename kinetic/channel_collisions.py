"""The steady channel problem with ES-BGK collisions: a fixed point over f, accelerated by Anderson.

Each order of the moment hierarchy (:mod:`ffs.kinetic.channel_moments`) gains the collision term
nu(y) (G_ab - g_ab) of :mod:`ffs.kinetic.collisions`, linear in g_ab given the profiles n, u, T that
G and nu depend on. With a reference frequency nu_ref(y) in the operator, one sweep solves, lower
orders first,

    (A + nu_ref + k / tau_v) g_ab = (hierarchy sources from the new lower orders)
                                    + nu G_ab[g_old] - (nu - nu_ref) g_ab_old,        k = a + b,

so the problem stays a chain of (y, v_y) solves with fixed sparse LU factors (one per k); its fixed
point is the collisional solution for any nu_ref. g_00 uses the pinned LU of the collisionless
solver (row p replaced by e_p^T, here with the loss nu_ref) and its homogeneous solution h (rows
!= p zero, h_p = 1): the solution of the full system is x0 + t h, x0 the pinned solve, t from the
dropped row written as the sum of all rows (1^T A = 0, no cancellation as nu_ref -> 0), then
scaled to unit mass (the collision term conserves mass cell by cell, so a fixed point has mass 1;
the scaling only acts on the way). nu_ref = 0 with nu = 0 is the collisionless solve. Anderson acceleration (type II,
memory m) on the six g_ab; the factors are rebuilt with nu_ref = nu (and the history cleared) when
nu of the state about to be swept differs from nu_ref by more than ``refactor`` of nu_ref + 1/tau_v
somewhere (so the lagged part stays a contraction). Wall units.
"""
from __future__ import annotations

import warnings

import numpy as np
import scipy.sparse as sp

from . import channel_moments as hierarchy
from . import channel_ops as ops
from . import collisions as coll

__all__ = ["solve_collisional", "DEFAULT_TOL", "DEFAULT_MEMORY", "DEFAULT_MAX_ITER", "DEFAULT_REFACTOR"]

DEFAULT_TOL = 1e-9          #: stop when one sweep changes n, u, T_ij by less than this (of each group's max)
DEFAULT_MEMORY = 10         #: Anderson memory
DEFAULT_MAX_ITER = 300      #: sweeps
DEFAULT_REFACTOR = 0.25     #: |nu - nu_ref| / (nu_ref + 1/tau_v) that triggers new factors


class _Problem:
    """Operators, factors and the sweep of one collisional solve."""

    def __init__(self, grid, tau_v, U, D, widths, kappa, boundary, jump, switch, spheres, ly):
        self.grid, self.tau, self.U, self.D, self.spheres, self.ly, self.jump = grid, tau_v, U, D, spheres, ly, jump
        self.ny, self.nv = U.size, grid.size
        self.J = widths * self.ny
        self.widths = widths
        self.M, self.C = sp.diags(grid.weights), ops.derivative_matrix(grid)
        self.scale = sp.diags(np.repeat(self.J, self.nv))
        self.A = ops.transport_matrix(grid, self.ny, 1.0 / self.ny, kappa, boundary) + self.scale @ ops.drift_diffusion_matrix(
            grid, tau_v, D[:, 1, 1], switch)
        self.Text = ops.extended_transport(grid, self.ny, 1.0 / self.ny, kappa) if jump != 0.0 else None
        self.pin = (self.ny // 2) * self.nv + self.nv // 2
        self.factorisations = 0

    def mass(self, g):
        return float(np.sum(self.widths * (g.reshape(self.ny, self.nv) @ self.grid.weights)))

    def factor(self, nu_ref):
        """LU factors of the three operators with the loss nu_ref (ny,)."""
        self.nu_ref = nu_ref
        loss = self.scale @ sp.kron(sp.diags(nu_ref), self.M)
        A = sp.csr_matrix(self.A + loss)
        A.data[A.indptr[self.pin]:A.indptr[self.pin + 1]] = 0.0
        B = (A + sp.csr_matrix(([1.0], ([self.pin], [self.pin])), shape=A.shape)).tocsc()
        B.eliminate_zeros()
        self.lu = {0: hierarchy.factor(B)}
        e = np.zeros(B.shape[0])
        e[self.pin] = 1.0
        self.h = self.lu[0].solve(e)
        self.h_mass, self.h_loss = self.mass(self.h), self.loss_mass(self.h)
        for k in (1, 2):
            self.lu[k] = hierarchy.factor(self.A + loss + self.scale @ sp.kron(sp.identity(self.ny), self.M * (k / self.tau)))
        self.factorisations += 1

    def loss_mass(self, g):
        """sum over the cells of J nu_ref int g dv_y: 1^T (A + loss) g, since 1^T A = 0."""
        return float(np.sum(self.J * self.nu_ref * (g.reshape(self.ny, self.nv) @ self.grid.weights)))

    def _density(self, rhs):
        """g_00 of unit mass from (A + loss) g = rhs: the pinned solve x0 (x0_p = 0) plus t h, with t
        the value that satisfies the dropped row p, (sum rhs - loss_mass(x0)) / loss_mass(h) (the
        sums of all rows, 1^T A = 0), then scaled to unit mass (a fixed point has mass 1 already).
        Without loss (nu_ref = 0) t is set by the mass, as in the collisionless solve."""
        total = float(np.sum(rhs))
        rhs = rhs.copy()
        rhs[self.pin] = 0.0
        x0 = self.lu[0].solve(rhs)
        if self.h_loss > 0:
            g = x0 + (total - self.loss_mass(x0)) / self.h_loss * self.h
            return (g / self.mass(g)).reshape(self.ny, self.nv)
        return (x0 + (1.0 - self.mass(x0)) / self.h_mass * self.h).reshape(self.ny, self.nv)

    def frequency(self, n, T):
        return coll.collision_frequency(self.spheres, self.spheres.number_density * self.ly * n,
                                        np.trace(T, axis1=1, axis2=2) / 3.0)

    def sweep(self, g_old):
        """One sweep of the module doc: (new g (dict), nu of g_old)."""
        grid, ny, nv = self.grid, self.ny, self.nv
        n, mean, T = coll.cell_statistics(grid, g_old)
        nu = self.frequency(n, T)
        G = coll.gaussian_moments(grid, n, mean, coll.relaxed_covariance(T))
        lag = (nu - self.nu_ref)[:, None]
        new = {}
        for order in coll.ORDERS:
            rhs = self.J[:, None] * ((nu[:, None] * G[order] - lag * g_old[order]) * grid.weights)
            if order == (0, 0):
                new[order] = self._density(rhs.ravel())
                continue
            rhs += self.J[:, None] * hierarchy._sources(order, new, self.M, self.C, self.U, self.D, self.tau)
            if self.Text is not None and order[0] > 0:
                rhs -= (self.Text @ hierarchy._ghost_terms(order, new, ny, self.jump).ravel()).reshape(ny, nv)
            new[order] = self.lu[sum(order)].solve(rhs.ravel()).reshape(ny, nv)
        return new, nu


def _profile_change(grid, a, b):
    """Largest change of n, u, T_ij between the states ``a`` and ``b``, each group relative to its max."""
    pa, pb = coll.cell_statistics(grid, a), coll.cell_statistics(grid, b)
    Tscale = np.max(np.abs(pb[2]))
    uscale = max(np.max(np.abs(pb[1])), np.sqrt(Tscale))
    return max(np.max(np.abs(pa[0] - pb[0])) / np.max(np.abs(pb[0])), np.max(np.abs(pa[1] - pb[1])) / uscale,
               np.max(np.abs(pa[2] - pb[2])) / Tscale)


def _sanitised(n, mean, T):
    """A start that a Gaussian can take: n >= 1e-3 of its mean, T's eigenvalues >= 1e-3 of its largest
    (a coarse collisionless start can dip below 0 in the wall cells)."""
    w, Q = np.linalg.eigh(0.5 * (T + np.swapaxes(T, 1, 2)))
    w = np.maximum(w, 1e-3 * np.max(w))
    return np.maximum(n, 1e-3 * np.mean(np.abs(n))), mean, np.einsum("yik,yk,yjk->yij", Q, w, Q)


def _physical(grid, x):
    """True when the state ``x`` (6, ny, nv) has n > 0 and a positive definite T in every y cell."""
    n, _, T = coll.cell_statistics(grid, dict(zip(coll.ORDERS, x)))
    if not (np.all(n > 0) and np.all(np.isfinite(T))):
        return False
    return bool(np.all(np.linalg.eigvalsh(T)[:, 0] > 0))


def _anderson(hist, gx, f, weights, memory):
    """Type-II Anderson update from the history ``hist`` (dict: last f, last G(x), dF, dG lists)."""
    if hist["f"] is not None:
        hist["dF"].append(f - hist["f"])
        hist["dG"].append(gx - hist["g"])
        if len(hist["dF"]) > memory:
            del hist["dF"][0], hist["dG"][0]
    hist["f"], hist["g"] = f, gx
    if not hist["dF"]:
        return gx
    F = np.stack([d.ravel() for d in hist["dF"]], 1) * np.repeat(weights, gx[0].size)[:, None]
    gamma = np.linalg.lstsq(F, (f * weights[:, None, None]).ravel(), rcond=1e-12)[0]
    return gx - np.tensordot(gamma, np.stack(hist["dG"]), axes=(0, 0))


def solve_collisional(grid, tau_v, U, D, widths, kappa, boundary, jump, switch, spheres, ly, start,
                      tol=DEFAULT_TOL, memory=DEFAULT_MEMORY, max_iter=DEFAULT_MAX_ITER, refactor=DEFAULT_REFACTOR):
    """(g (dict over :data:`ffs.kinetic.collisions.ORDERS`, g_00 of mass 1), info) of the collisional
    channel problem; ``start`` = (n (ny,), mean (ny, 3), T (ny, 3, 3)) at the cell centres, the initial
    Gaussian. info: iterations, factorisations, change (last sweep's profile change), history, nu (ny,),
    converged, rejected (Anderson steps replaced by plain ones), g."""
    P = _Problem(grid, tau_v, U, D, widths, kappa, boundary, jump, switch, spheres, ly)
    g = coll.gaussian_moments(grid, *_sanitised(*start))
    P.nu_ref = None                                 # factored at the first sweep
    x = np.stack([g[o] for o in coll.ORDERS])
    weights = 1.0 / np.maximum(np.max(np.abs(x), axis=(1, 2)), 1e-300)
    hist = {"f": None, "g": None, "dF": [], "dG": []}
    history, change, it, rejected = [], np.inf, 0, 0
    for it in range(1, max_iter + 1):
        n, _, T = coll.cell_statistics(grid, dict(zip(coll.ORDERS, x)))
        nu = P.frequency(n, T)
        if P.nu_ref is None or np.max(np.abs(nu - P.nu_ref) / (P.nu_ref + 1.0 / tau_v)) > refactor:   # small lag
            P.factor(nu)
            hist = {"f": None, "g": None, "dF": [], "dG": []}
        new, _ = P.sweep(dict(zip(coll.ORDERS, x)))
        gx = np.stack([new[o] for o in coll.ORDERS])
        change = _profile_change(grid, new, dict(zip(coll.ORDERS, x)))
        history.append(change)
        if change < tol:
            break
        x = _anderson(hist, gx, gx - x, weights, memory)
        if not _physical(grid, x):                 # an extrapolation out of the state space: plain step
            hist = {"f": None, "g": None, "dF": [], "dG": []}
            x = gx
            rejected += 1
    else:
        warnings.warn(f"collisions: the fixed point did not converge in {max_iter} sweeps (last change "
                      f"{change:.2g} > tol {tol:g})", RuntimeWarning, stacklevel=3)
    n, _, T = coll.cell_statistics(grid, new)
    info = {"iterations": it, "factorisations": P.factorisations, "change": float(change), "history": history,
            "nu": P.frequency(n, T), "converged": bool(change < tol),
            "rejected": rejected, "g": new}
    return new, info
