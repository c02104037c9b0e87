"""The distribution in v_x of the channel solution: an exact triangular hierarchy of Hermite coefficients.

With a centre c(y) and a width s(y) > 0 (here the local U_p and sqrt(T_xx) of the moment hierarchy)
and w = (v_x - c) / s, write the (y, v_x, v_y) marginal as

    f(y, v_x, v_y) = sum_m h_m(y, v_y) s^(-m-1) phi_m(w),   phi_m = He_m(w) exp(-w^2 / 2) / sqrt(2 pi),

He_m the probabilists' Hermite polynomials. Since phi_m' = -phi_(m+1), w phi_m = phi_(m+1) + m phi_(m-1)
and d/dw (w phi_m) + phi_m'' = -m phi_m, the steady equation projects, with no closure, onto

    v_y dh_m/dy = L_y h_m - m h_m / tau_v + (D_xx - s^2 / tau_v - v_y s s') h_(m-2)
                  + ((U - c) / tau_v - v_y c') h_(m-1) - 2 D_xy dh_(m-1)/dv_y,

L_y as in :mod:`ffs.kinetic.channel_moments` (the operator of g_ab with a + b = m): each h_m is a
(y, v_y) problem with sources from h_(m-1), h_(m-2) only; h_0 = g_00. Truncating at m <= M keeps
h_0..h_M exact (to the grid), so f converges in M as its Hermite series (geometrically for a
distribution narrower than sqrt(2) s). The v_x moments follow: int f dv_x = h_0,
int v_x f dv_x = c h_0 + h_1, int v_x^2 f dv_x = (c^2 + s^2) h_0 + 2 c h_1 + 2 h_2, equal to the
hierarchy's g_00, g_10, g_20 up to the discretisation error (docs/kinetic.md). The walls keep
h_m(v_y) = h_m(-v_y); periodic needs c(y + L) = c(y) + dU (Lees-Edwards), then h_m is periodic.
Wall units.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import channel_moments as hierarchy
from . import channel_ops as ops

__all__ = ["hermite_coefficients", "hermite_functions", "DEFAULT_VX_TERMS"]

DEFAULT_VX_TERMS = 12        #: Hermite terms m = 0 .. M of the v_x expansion


def _slopes(y, a, boundary, ly, jump=0.0):
    """da/dy at the cell centres (second order, non-uniform); periodic: wrapped, ``jump`` added per period."""
    if boundary == "periodic":
        ye = np.r_[y[-1] - ly, y, y[0] + ly]
        ae = np.r_[a[-1] - jump, a, a[0] + jump]
        return np.gradient(ae, ye)[1:-1]
    return np.gradient(a, y)


def hermite_coefficients(grid, terms, tau_v, U, D, y, widths, g00, centre, width, operator, kappa, boundary,
                         ly, jump=0.0):
    """h_m (terms + 1, ny, nv) of the module doc; ``operator`` is A of g_00 (channel_moments), g00 the
    (y, v_y) marginal, ``centre`` and ``width`` c and s at the cell centres. One LU per m >= 1."""
    ny, nv = g00.shape
    J = widths * ny
    M = sp.diags(grid.weights)
    C = ops.derivative_matrix(grid)
    v = grid.nodes
    dc = _slopes(y, centre, boundary, ly, jump)
    ds = _slopes(y, width, boundary, ly)
    a2 = lambda h: ((D[:, 0, 0] - width ** 2 / tau_v)[:, None] - v[None, :] * (width * ds)[:, None]) * (h @ M)  # noqa: E731
    a1 = lambda h: (((U - centre) / tau_v)[:, None] - v[None, :] * dc[:, None]) * (h @ M) \
        - 2.0 * D[:, 0, 1][:, None] * (h @ C.T)                                                               # noqa: E731
    scale = sp.diags(np.repeat(J, nv))
    h = [g00]
    for m in range(1, terms + 1):
        rhs = a1(h[m - 1]) + (a2(h[m - 2]) if m >= 2 else 0.0)
        lu = hierarchy.factor(operator + scale @ sp.kron(sp.identity(ny), M * (m / tau_v)))
        h.append(lu.solve((J[:, None] * rhs).ravel()).reshape(ny, nv))
    return np.stack(h)


def hermite_functions(w, terms):
    """phi_m(w) = He_m(w) exp(-w^2/2) / sqrt(2 pi), m = 0 .. terms: shape (terms + 1,) + w.shape."""
    w = np.asarray(w, dtype=float)
    out = np.empty((terms + 1,) + w.shape)
    out[0] = np.exp(-0.5 * w * w) / np.sqrt(2.0 * np.pi)
    if terms >= 1:
        out[1] = w * out[0]
    for m in range(1, terms):
        out[m + 1] = w * out[m] - m * out[m - 1]
    return out
