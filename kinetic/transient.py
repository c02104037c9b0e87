"""Transient solutions of eq. (2.3) with mean shear: Crank-Nicolson and BDF2, fixed step.

Semi-discrete system M df/dt = -K f (:mod:`ffs.kinetic.forms`). With step h:

    Crank-Nicolson  (M + h/2 K) f1 = (M - h/2 K) f0                       (A-stable, order 2)
    BDF2            (3/2 M + h K) f2 = 2 M f1 - 1/2 M f0                   (L-stable, order 2)

BDF2 starts with one backward-Euler step (local error O(h^2), so the global order stays 2)
and uses the variable-step BDF2 formula for the first step after the step size changes
(between unevenly spaced output times). Each distinct matrix is factorised (or, for the
tensor solver, diagonalised) once and reused. Every step is a combination of M and K with
1^T K = 0, so the mass 1^T M f is conserved to round-off.

The mesh covers the exact Ornstein-Uhlenbeck mean and covariance at every output time
(theory.ou_mean / theory.ou_covariance), ``extent`` standard deviations along the
principal axes of the covariance at the last time. Wall units.
"""
import time

import numpy as np
from skfem import CellBasis, LinearForm

from ffs import theory
from ffs.theory.validation import symmetric_matrix

from . import _checks
from .mesh import build_mesh
from .solution import KineticSolution
from .steady import DEFAULT_CELLS, DEFAULT_EXTENT, DEFAULT_GRADING
from .systems import DirectSystem, TensorSystem

SCHEMES = ("cn", "bdf2")
#: The initial density on the edge of the domain may be at most this fraction of its maximum.
EDGE_TOLERANCE = 1e-6


@LinearForm
def _load(g, w):
    return w["f0"] * g


def path_moments(times, tau_v, D, initial_covariance, initial_mean, shear_rate, u):
    """Exact OU mean and covariance at ``times`` (with drift A v + u / tau_v)."""
    n = D.shape[0]
    m_ss = _checks.steady_mean(tau_v, shear_rate, u)
    P = theory.propagator(times, tau_v, n, shear_rate)
    means = m_ss + (P @ (initial_mean - m_ss)[:, None])[..., 0]
    covs = theory.ou_covariance(times, tau_v, D, initial_covariance, shear_rate)
    return means, covs


def covering_frame(means, covs, extent, frame):
    """Centre c and map L so that |z| <= extent covers extent sd of every (mean, cov)."""
    n = means.shape[1]
    if frame == "axes":
        Q = np.eye(n)
    else:
        _, Q = np.linalg.eigh(covs[-1])
        if np.linalg.det(Q) < 0:
            Q[:, 0] = -Q[:, 0]
    proj_m = means @ Q                                       # (nt, n)
    proj_s = np.sqrt(np.einsum("ik,tij,jk->tk", Q, covs, Q))  # sd along each q_k
    lo = np.min(proj_m - extent * proj_s, axis=0)
    hi = np.max(proj_m + extent * proj_s, axis=0)
    c = Q @ (0.5 * (lo + hi))
    L = Q * (0.5 * (hi - lo) / extent)
    return c, L


def _check_times(times):
    t = np.asarray(times, dtype=float)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError(f"times must be a non-empty 1-D array of finite times >= 0, got {times!r}")
    if np.any(np.diff(t) < 0):
        raise ValueError("times must be non-decreasing")
    return t


def solve_transient(tau_v, D, initial_covariance, times, shear_rate=0.0, *, initial_mean=None,
                    initial_density=None, u=None, scheme="cn", dt=None, element="Q2", cells=None,
                    extent=DEFAULT_EXTENT, frame="principal", grading=DEFAULT_GRADING,
                    solver="auto", intorder=None):
    """Evolve f(v, t) from a Gaussian (or user-supplied) start; one solution per time.

    Parameters
    ----------
    tau_v, D, shear_rate, u
        As in :func:`ffs.kinetic.solve_steady`.
    initial_covariance : (n, n) array
        Covariance of the Gaussian start (symmetric positive definite). With
        ``initial_density`` it is the expected covariance of that density, used for the mesh.
    times : 1-D array
        Output times >= 0 (non-decreasing); t = 0 returns the projected start.
    initial_mean : (n,) array, optional
        Mean of the start (zero by default).
    initial_density : callable, optional
        f0(v) for v of shape (..., n); L2-projected on the mesh. It must be finite,
        non-negative and negligible (< 1e-6 of its maximum) on the edge of the domain.
    scheme : {"cn", "bdf2"}
        Crank-Nicolson or BDF2 (module doc).
    dt : float, optional
        Largest time step; tau_v / 100 by default. Each interval between output times is
        cut into equal steps no longer than dt.
    element, cells, extent, frame, grading, solver, intorder
        As in :func:`ffs.kinetic.solve_steady`; "auto" picks the tensor solver for Q elements
        in 3-D.

    Returns
    -------
    list of KineticSolution
        ``info`` has n_dofs, scheme, dt, steps, factorisations, wall_s.

    Examples
    --------
    >>> sols = solve_transient(1.0, [[1.0]], [[0.5]], [0.0, 1.0], dt=0.05)
    >>> round(float(sols[1].covariance()[0, 0]), 3)   # exact OU: 1 - 0.5 exp(-2) = 0.93233
    0.932
    """
    wall0 = time.perf_counter()
    tau, D, g, u = _checks.physics(tau_v, D, shear_rate, u)
    S0, m0, t_out, dt = _check_start(D, initial_covariance, initial_mean, times, scheme, dt,
                                     initial_density, tau)
    solver = _pick_solver(solver, element, D.shape[0])
    cells = DEFAULT_CELLS[D.shape[0]] if cells is None else cells
    vmesh, basis, system = _build_system(tau, D, g, u, S0, m0, t_out, element, cells, extent,
                                         frame, grading, solver, intorder)
    f = _project_start(vmesh, basis, system, S0, m0, initial_density)
    out = []
    for t_target, f, steps in _march(system, f, t_out, dt, scheme):
        info = {"n_dofs": int(basis.N), "element": element, "cells": cells, "scheme": scheme,
                "dt": dt, "steps": steps, "solver": solver,
                "factorisations": len(getattr(system, "_lu", getattr(system, "_fd", {}))),
                "wall_s": time.perf_counter() - wall0}
        out.append(KineticSolution(dofs=np.array(system.to_dofs(f)), vmesh=vmesh, basis=basis,
                                   time=float(t_target), info=info))
    return out


def _check_start(D, initial_covariance, initial_mean, times, scheme, dt, initial_density, tau):
    """Validated (S0, m0, output times, dt) of :func:`solve_transient`."""
    n = D.shape[0]
    S0 = symmetric_matrix(initial_covariance, "initial_covariance")
    if S0.shape != D.shape:
        raise ValueError(f"initial_covariance must have shape {D.shape}, got {S0.shape}")
    m0 = np.zeros(n) if initial_mean is None else np.asarray(initial_mean, dtype=float)
    if m0.shape != (n,) or not np.all(np.isfinite(m0)):
        raise ValueError(f"initial_mean must be finite of shape ({n},), got {initial_mean!r}")
    t_out = _check_times(times)
    if scheme not in SCHEMES:
        raise ValueError(f"scheme must be one of {SCHEMES}, got {scheme!r}")
    dt = tau / 100.0 if dt is None else dt
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be finite and > 0, got {dt!r}")
    if initial_density is not None and not callable(initial_density):
        raise ValueError("initial_density must be a callable f0(v) taking v of shape (..., n)")
    return S0, m0, t_out, dt


def _pick_solver(solver, element, n):
    """The linear solver: "auto" is the tensor solver for Q elements in 3-D, else direct."""
    if solver not in ("auto", "direct", "tensor"):
        raise ValueError(f"solver must be 'auto', 'direct' or 'tensor', got {solver!r}")
    if solver == "auto":
        solver = "tensor" if (str(element).startswith("Q") and n == 3) else "direct"
    return solver


def _build_system(tau, D, g, u, S0, m0, t_out, element, cells, extent, frame, grading, solver,
                  intorder):
    """Mesh covering the exact OU path at every output time, its basis and linear system."""
    n = D.shape[0]
    path_t = np.concatenate([[0.0], t_out])
    means, covs = path_moments(path_t, tau, D, S0, m0, g, u)
    c, L = covering_frame(means, covs, float(extent), frame)
    vmesh = build_mesh(L @ L.T, c, element=element, cells=cells, extent=extent, frame=frame,
                       grading=grading, L=L)
    basis = CellBasis(vmesh.mesh, vmesh.element, intorder=intorder or 2 * vmesh.order + 1)
    if solver == "direct":
        system = DirectSystem(basis, tau, D, g, u)
    else:
        system = TensorSystem(vmesh, basis, tau, D, _checks.drift_matrix(tau, n, g), u)
    return vmesh, basis, system


def _project_start(vmesh, basis, system, S0, m0, initial_density):
    """The initial density L2-projected on the mesh (its mass is exactly int f0 over the domain)."""
    qb = CellBasis(vmesh.mesh, vmesh.element, intorder=2 * vmesh.order + 2)
    xq = np.moveaxis(np.asarray(qb.global_coordinates()), 0, -1)
    if initial_density is None:
        f0q = theory.gaussian_pdf(xq - m0, S0)
    else:
        f0q = np.asarray(initial_density(xq), dtype=float)
        _check_density(initial_density, f0q, xq, basis)
    b = system.from_dofs(_load.assemble(qb, f0=f0q))
    return system.solve(1.0, 0.0, b)


def _check_density(initial_density, f0q, xq, basis):
    """A user's f0: the right shape, finite, non-negative and negligible on the domain's edge."""
    if f0q.shape != xq.shape[:-1]:
        raise ValueError(f"initial_density must return an array of shape v.shape[:-1], got {f0q.shape}")
    if not np.all(np.isfinite(f0q)):
        raise ValueError("initial_density must be finite at every velocity of the domain")
    peak = np.max(np.abs(f0q))
    if np.min(f0q) < -1e-12 * peak:
        raise ValueError(f"initial_density must be non-negative, its minimum is {np.min(f0q):.3g}")
    edge = basis.doflocs[:, basis.get_dofs().all()]
    f_edge = np.max(np.abs(np.asarray(initial_density(edge.T), dtype=float)))
    if not f_edge <= EDGE_TOLERANCE * peak:
        raise ValueError(
            f"initial_density is {f_edge / peak:.2g} of its maximum on the edge of the velocity "
            f"domain: the domain cuts the distribution off (give its covariance and mean as "
            f"initial_covariance and initial_mean, or raise extent)")


def _march(system, f, t_out, dt, scheme):
    """Step f through the output times; yields (t, f, steps so far) at each of them.

    Each interval is cut into equal steps no longer than dt; BDF2 starts with backward
    Euler and uses the variable-step formula (ratio w = h / h_prev) after a change of h.
    """
    M, K = system.M, system.K
    steps = 0
    t_now, f_prev, h_prev = 0.0, None, None
    for t_target in t_out:
        span = t_target - t_now
        nsteps = int(np.ceil(span / dt - 1e-9)) if span > 0 else 0
        h = span / nsteps if nsteps else 0.0
        for _ in range(nsteps):
            if scheme == "cn":
                f_new = system.solve(1.0, 0.5 * h, M @ f - 0.5 * h * (K @ f))
            elif f_prev is None:                            # BDF2 start: backward Euler
                f_new = system.solve(1.0, h, M @ f)
            else:
                w = h / h_prev
                f_new = system.solve((1 + 2 * w) / (1 + w), h,
                                     M @ ((1 + w) * f - w * w / (1 + w) * f_prev))
            f_prev, f, h_prev = f, f_new, h
            steps += 1
        t_now = t_target
        yield t_target, f, steps
