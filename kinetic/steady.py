"""Steady state of eq. (2.3) with the mean-shear term of eq. (2.1): one sparse direct solve.

The discrete operator K of :mod:`ffs.kinetic.forms` is singular: 1^T K = 0 (mass
conservation), and its right null vector is the steady density. It is found from the
bordered system

    [ K    c ] [ f      ]   [ 0 ]
    [ c^T  0 ] [ lambda ] = [ 1 ],   c = M 1  (c^T f = int f_h dv),

which is non-singular when the null space of K is one-dimensional; lambda = 0 at the
solution because 1^T K = 0. No time-stepping to convergence is involved.
Wall units; index 0 = x, 1 = y, 2 = z.
"""
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from skfem import CellBasis

from ffs import theory

from . import _checks, forms, tensor
from .mesh import build_mesh
from .solution import KineticSolution

#: Grid intervals per direction of the default mesh, by dimension (Q2 elements, extent 6):
#: relative L2 error of the steady Gaussian below 1e-4 (1-D, 2-D) and 1e-3 (3-D).
DEFAULT_CELLS = {1: 48, 2: 48, 3: 24}
DEFAULT_EXTENT = 6.0
DEFAULT_GRADING = 2.0


def expected_covariance(tau_v, D, shear_rate):
    """Steady covariance from ffs.theory: tau_v D (eq. 2.8), or theory.shear_temperature with shear."""
    if shear_rate == 0.0:
        return theory.temperature(tau_v, D)
    return theory.shear_temperature(tau_v, D, shear_rate)


def assemble(basis, tau_v, D, shear_rate, u):
    """Mass matrix M and Fokker-Planck matrix K (M df/dt = -K f) on ``basis``."""
    M = forms.mass.assemble(basis)
    K = forms.fokker_planck(tau_v, D, shear_rate, u).assemble(basis)
    return M.tocsr(), K.tocsr()


def bordered_solve(K, c):
    """Solve the bordered system of the module doc for f (with c^T f = 1)."""
    N = K.shape[0]
    A = sp.bmat([[K, sp.csc_matrix(c[:, None])], [sp.csr_matrix(c[None, :]), None]], format="csc")
    rhs = np.zeros(N + 1)
    rhs[-1] = 1.0
    sol = splu(A, permc_spec="COLAMD").solve(rhs)
    return sol[:N]


def solve_steady(tau_v, D, shear_rate=0.0, *, u=None, element="Q2", cells=None,
                 extent=DEFAULT_EXTENT, frame="principal", grading=DEFAULT_GRADING, intorder=None,
                 solver="auto", rtol=1e-12):
    """Steady velocity distribution of eq. (2.3) with mean shear (eq. 2.1 without collisions).

    Parameters
    ----------
    tau_v : float
        Viscous relaxation time (> 0).
    D : (n, n) array
        Velocity-space diffusion tensor, symmetric positive definite, n = 1, 2, 3.
    shear_rate : float
        Mean shear rate dU/dy (the particle sees dv'_x = -shear_rate v'_y dt + ...).
    u : (n,) array, optional
        Mean fluid velocity relative to the frame of v (zero by default).
    element : {"Q2", "Q1", "P2", "P1"}
        Tensor-product (Q) or simplex (P) Lagrange elements.
    cells : int or sequence, optional
        Grid intervals per direction; DEFAULT_CELLS[n] by default.
    extent : float
        Half-width of the domain in standard deviations of the expected covariance.
    frame : {"principal", "axes"}
        Align the domain with the principal axes of the covariance or with v_x, v_y, v_z.
    grading : float
        0 = uniform grid; > 0 refines the centre (see :func:`ffs.kinetic.mesh.graded_nodes`).
    intorder : int, optional
        Quadrature order for assembly (default: exact for the polynomial integrands).
    solver : {"auto", "direct", "tensor"}
        "direct": sparse LU of the bordered system (any element). "tensor": Kronecker
        assembly and GMRES preconditioned by fast diagonalisation (Q elements only, see
        :mod:`ffs.kinetic.tensor`). "auto" picks "tensor" for Q elements in 3-D, else "direct".
    rtol : float
        Relative residual tolerance of GMRES (tensor solver).

    Returns
    -------
    KineticSolution
        With ``info`` keys n_dofs, element, cells, assemble_s, solve_s.

    Notes
    -----
    The mesh comes from the expected steady covariance, tau_v D (eq. 2.8) without shear
    and :func:`ffs.theory.shear_temperature` with it, centred on the steady mean
    m = -A^-1 u / tau_v. Without shear the truncated Gaussian (2.7) has zero flux J
    everywhere, so it solves the truncated problem exactly and the only error is that of
    the finite-element space.

    Examples
    --------
    >>> sol = solve_steady(2.0, [[0.5]])
    >>> round(float(sol.covariance()[0, 0]), 6)   # tau_v D
    1.0
    """
    tau, D, g, u = _checks.physics(tau_v, D, shear_rate, u)
    n = D.shape[0]
    cells = DEFAULT_CELLS[n] if cells is None else cells
    t0 = time.perf_counter()
    S = expected_covariance(tau, D, g)
    vmesh = build_mesh(S, _checks.steady_mean(tau, g, u), element=element, cells=cells,
                       extent=extent, frame=frame, grading=grading)
    if solver not in ("auto", "direct", "tensor"):
        raise ValueError(f"solver must be 'auto', 'direct' or 'tensor', got {solver!r}")
    if solver == "auto":
        solver = "tensor" if (element.startswith("Q") and n == 3) else "direct"
    basis = CellBasis(vmesh.mesh, vmesh.element, intorder=intorder or 2 * vmesh.order + 1)
    iterations, residual = 0, None
    if solver == "direct":
        M, K = assemble(basis, tau, D, g, u)
        c = M @ np.ones(M.shape[0])
        t1 = time.perf_counter()
        f = bordered_solve(K, c)
    else:
        op = tensor.build_operator(vmesh, basis, tau, D, _checks.drift_matrix(tau, n, g), u)
        t1 = time.perf_counter()
        fk, iterations, residual = tensor.steady_null_vector(op, rtol=rtol)
        f = fk[op.perm]
    t2 = time.perf_counter()
    info = {"n_dofs": int(basis.N), "element": element, "cells": cells, "extent": extent,
            "frame": frame, "grading": grading, "solver": solver, "iterations": iterations, "residual": residual,
            "assemble_s": t1 - t0, "solve_s": t2 - t1}
    return KineticSolution(dofs=f, vmesh=vmesh, basis=basis, time=np.inf, info=info)
