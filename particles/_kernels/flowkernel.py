"""Evaluation of the flow tables (mean velocity U(y) and D_ij(y), section 3) inside kernels.

Tables are ``(knots, coef)``: ``knots`` (K,) strictly increasing, ``coef`` (K-1, 7, 4)
with components [U, D_xx, D_yy, D_zz, D_xy, D_xz, D_yz]; on [knots[i], knots[i+1]] a
component is sum_k coef[i, c, k] (y - knots[i])**k (the piecewise cubic of a spline,
ascending powers). Outside [knots[0], knots[-1]] the end polynomials are extrapolated
(the engine never asks there: tables cover the channel).

Wall units.
"""
import numpy as np
from numba import njit


def make_lut(knots):
    """Look-up table for the interval search: (lut, inv_width).

    Uniform bins of width (knots[-1] - knots[0]) / M, M = max(64, 8 K); lut[b] is the
    interval holding the start of bin b, so the interval of y is found from lut[b] by a
    short forward scan (a few steps even for the wall-clustered Chebyshev knots).
    """
    knots = np.asarray(knots, dtype=np.float64)
    m = max(64, 8 * knots.size)
    inv = m / (knots[-1] - knots[0])
    starts = knots[0] + np.arange(m) / inv
    lut = np.clip(np.searchsorted(knots, starts, side="right") - 1, 0, knots.size - 2).astype(np.int64)
    return lut, float(inv)


@njit(cache=True, inline="always")
def _find_interval_lut(knots, lut, inv, y):
    """Index i with knots[i] <= y < knots[i+1] (clamped to [0, K-2]) via the look-up table."""
    b = int((y - knots[0]) * inv)
    if b < 0:
        b = 0
    elif b >= lut.shape[0]:
        b = lut.shape[0] - 1
    i = lut[b]
    last = knots.shape[0] - 2
    while i < last and knots[i + 1] <= y:
        i += 1
    return i


@njit(cache=True, inline="always")
def _eval_component(coef, i, c, s):
    return ((coef[i, c, 3] * s + coef[i, c, 2]) * s + coef[i, c, 1]) * s + coef[i, c, 0]


@njit(cache=True, inline="always")
def _eval_flow(knots, coef, lut, inv, y):
    """(U, D_xx, D_yy, D_zz, D_xy, D_xz, D_yz) at the wall-normal position y (Horner)."""
    i = _find_interval_lut(knots, lut, inv, y)
    s = y - knots[i]
    return (_eval_component(coef, i, 0, s), _eval_component(coef, i, 1, s),
            _eval_component(coef, i, 2, s), _eval_component(coef, i, 3, s),
            _eval_component(coef, i, 4, s), _eval_component(coef, i, 5, s),
            _eval_component(coef, i, 6, s))
