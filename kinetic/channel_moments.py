"""The velocity moments in v_x and v_z of the channel equation: a triangular set of (y, v_y) problems.

With g_ab(y, v_y) = int v_x^a v_z^b f dv_x dv_z, multiplying the steady equation by v_x^a v_z^b and
integrating by parts (f decays in v) gives, exactly (docs/kinetic.md; U_z = 0),

    v_y dg_ab/dy = L_y g_ab - (a + b) g_ab / tau_v + a U g_(a-1)b / tau_v + a (a-1) D_xx g_(a-2)b
                   + b (b-1) D_zz g_a(b-2) + 2 a b D_xz g_(a-1)(b-1)
                   - 2 a D_xy dg_(a-1)b/dv_y - 2 b D_yz dg_a(b-1)/dv_y,

L_y g = d/dv_y (v_y g / tau_v) + D_yy d2g/dv_y2. g_00 is the (y, v_y) marginal (a null vector, fixed
by pinning one cell); every higher g_ab solves a non-singular problem (absorption (a + b) /
tau_v) with sources from lower orders, so a + b <= 2 gives n, U_p and every <v'_i v'_j> exactly
from five two-dimensional solves. Under the Lees-Edwards shift f(y + L, v_x) = f(y, v_x - dU) the
ghost cells of g_ab carry sum_j C(a, j) dU^(a-j) g_jb. Wall units.
"""
from __future__ import annotations

from math import comb

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from . import channel_ops as ops

__all__ = ["ORDERS", "solve_hierarchy", "raw_moments"]

#: (a, b) orders of v_x^a v_z^b needed by each marginal.
ORDERS = {"y": ((0, 0),), "xy": ((0, 0), (1, 0), (2, 0)), "yz": ((0, 0), (0, 1), (0, 2)),
          "xyz": ((0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (1, 1))}


def factor(A):
    """Sparse LU (SuperLU) of A: the minimum-degree ordering of A^T + A, pivots preferred on the
    diagonal (the structure of the channel operators is nearly symmetric: about half the fill of
    COLAMD)."""
    return splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                options={"SymmetricMode": True})


def pinned_null_vector(A, pin):
    """(null vector g of A with g_p = 1, LU of the pinned matrix, residual multiplier). Row p of A is
    replaced by e_p^T: where 1^T A = 0 (the channel operator) row p is a combination of the others,
    so the pinned matrix is regular and its solution is the null vector; the multiplier
    (A g)_p = -(sum of the other rows of A g) is 0 up to round-off."""
    A = sp.csr_matrix(A, copy=True)
    A.data[A.indptr[pin]:A.indptr[pin + 1]] = 0.0
    B = (A + sp.csr_matrix(([1.0], ([pin], [pin])), shape=A.shape)).tocsc()
    B.eliminate_zeros()
    rhs = np.zeros(A.shape[0])
    rhs[pin] = 1.0
    lu = factor(B)
    return lu.solve(rhs), lu


def _sources(order, g, M, C, U, D, tau_v):
    """Right-hand side of g_ab from the lower orders ``g`` (dict (a, b) -> (ny, nv))."""
    a, b = order
    ny = U.size
    rhs = np.zeros_like(next(iter(g.values())))
    terms = [((a - 1, b), a * U / tau_v, M), ((a - 2, b), a * (a - 1) * D[:, 0, 0], M),
             ((a, b - 2), b * (b - 1) * D[:, 2, 2], M), ((a - 1, b - 1), 2 * a * b * D[:, 0, 2], M),
             ((a - 1, b), -2 * a * D[:, 0, 1], C), ((a, b - 1), -2 * b * D[:, 1, 2], C)]
    for low, coef, mat in terms:
        if min(low) < 0 or not np.any(coef):
            continue
        rhs += coef.reshape(ny, 1) * (g[low] @ mat.T)
    return rhs


def _ghost_terms(order, g, ny, jump):
    """Extended-cell values (ny + 4, nv) that the Lees-Edwards shift adds to the ghosts of g_ab."""
    a, b = order
    out = np.zeros((ny + 4, next(iter(g.values())).shape[1]))
    for j in range(a):
        c = comb(a, j)
        out[ny + 2:] += c * jump ** (a - j) * g[(j, b)][:2]          # above: cells 0, 1 shifted by +dU
        out[:2] += c * (-jump) ** (a - j) * g[(j, b)][ny - 2:]       # below: cells ny-2, ny-1 by -dU
    return out


def solve_hierarchy(grid, orders, tau_v, U, D, widths, kappa, boundary, jump=0.0, switch=np.inf):
    """(g_ab (dict (a, b) -> (ny, nv)) on the (y, v_y) grid with g_00 of mass 1, the multiplier of the
    pinned row, and a dict with the operator A of g_00 and its pinned LU). One LU per a + b. U (ny,), D (ny, 3, 3) at the cell centres, ``widths`` (ny,) the cells of
    :func:`ffs.kinetic.channel_ops.channel_map`: the transport is written in its uniform xi, the rest
    of each cell's equation multiplied by dy/dxi. ``jump`` = U(top) - U(bottom) when periodic."""
    ny, nv = U.size, grid.size
    J = widths * ny                                                  # dy/dxi of each cell, h_xi = 1/ny
    scale = sp.diags(np.repeat(J, nv))
    M = sp.diags(grid.weights)
    A = ops.transport_matrix(grid, ny, 1.0 / ny, kappa, boundary) + scale @ ops.drift_diffusion_matrix(
        grid, tau_v, D[:, 1, 1], switch)
    pin = (ny // 2) * nv + nv // 2
    g0, lu = pinned_null_vector(A, pin)
    lam = float((A @ g0)[pin])
    g = {(0, 0): (g0 / np.sum(widths * (g0.reshape(ny, nv) @ grid.weights))).reshape(ny, nv)}
    Text = ops.extended_transport(grid, ny, 1.0 / ny, kappa) if jump != 0.0 else None
    factors = {}
    for order in orders:
        if order == (0, 0):
            continue
        k = sum(order)
        if k not in factors:
            factors[k] = factor(A + scale @ sp.kron(sp.identity(ny), M * (k / tau_v)))
        rhs = J[:, None] * _sources(order, g, M, ops.derivative_matrix(grid), U, D, tau_v)
        if Text is not None and order[0] > 0:
            rhs -= (Text @ _ghost_terms(order, g, ny, jump).ravel()).reshape(ny, nv)
        g[order] = factors[k].solve(rhs.ravel()).reshape(ny, nv)
    return g, lam, {"operator": A, "lu": lu}


def raw_moments(grid, g):
    """Per cell: n (ny,), int v_i f (ny, 3), int v_i v_j f (ny, 6) (order xx yy zz xy xz yz), NaN where
    the orders in ``g`` do not give them."""
    w = grid.weights
    v = grid.nodes
    ny = g[(0, 0)].shape[0]
    q = lambda order, p=0: g[order] @ (w * v ** p) if order in g else np.full(ny, np.nan)   # noqa: E731
    n = q((0, 0))
    first = np.stack([q((1, 0)), q((0, 0), 1), q((0, 1))], -1)
    second = np.stack([q((2, 0)), q((0, 0), 2), q((0, 2)), q((1, 0), 1), q((1, 1)), q((0, 1), 1)], -1)
    return n, first, second
