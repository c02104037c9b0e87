"""The not-a-knot cubic spline of tabulated profiles, as the coefficients the engine evaluates.

The slopes s_i at the knots solve the tridiagonal system of scipy.interpolate.CubicSpline:
C2 continuity at the interior knots, and at each end the third derivative continuous across
the second knot (not-a-knot). The two end rows are not diagonally dominant, so each is first
subtracted from its neighbour (their coefficients of s_0, resp. s_{n-1}, are equal): what is
left for s_1 .. s_{n-2} is strictly diagonally dominant, where the Thomas algorithm needs no
pivoting. Three knots give the parabola through them, two the straight line, as in scipy.
tests/particles/test_spline.py compares with scipy and with cubics, which the spline
reproduces exactly. NumPy only: importing scipy.interpolate (with scipy.optimize) costs
a run a few tenths of a second.
"""
import numpy as np


def spline_coefficients(x, y):
    """(n - 1, m, 4) coefficients, ascending powers of (x - x_i), of the spline through the
    columns of ``y`` (n, m) at strictly increasing ``x`` (n >= 2)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    dx = np.diff(x)[:, None]
    slope = np.diff(y, axis=0) / dx
    if x.size == 2:
        s = np.concatenate([slope, slope])
    elif x.size == 3:
        a = (slope[1] - slope[0]) / (x[2] - x[0])   # half the parabola's second derivative
        s = np.stack([slope[0] - a * dx[0], slope[0] + a * dx[0], slope[1] + a * dx[1]])
    else:
        s = _slopes(dx[:, 0], slope)
    t = (s[:-1] + s[1:] - 2.0 * slope) / dx
    return np.stack([y[:-1], s[:-1], (slope - s[:-1]) / dx - t, t / dx], axis=-1)


def _slopes(h, slope):
    """The knot slopes for n >= 4 knots, interval widths ``h`` (n - 1), ``slope`` (n - 1, m)."""
    n = h.size + 1
    d0, d1 = h[0] + h[1], h[-1] + h[-2]
    # end rows: h_1 s_0 + d0 s_1 = r_0 and d1 s_{n-2} + h_{n-3} s_{n-1} = r_{n-1}
    r0 = ((h[0] + 2.0 * d0) * h[1] * slope[0] + h[0] ** 2 * slope[1]) / d0
    rn = (h[-1] ** 2 * slope[-2] + (2.0 * d1 + h[-1]) * h[-2] * slope[-1]) / d1
    # interior rows i = 1 .. n-2: h_i s_{i-1} + 2 (h_{i-1} + h_i) s_i + h_{i-1} s_{i+1} = r_i
    lower, diag, upper = h[1:].copy(), 2.0 * (h[:-1] + h[1:]), h[:-1].copy()
    rhs = 3.0 * (h[1:, None] * slope[:-1] + h[:-1, None] * slope[1:])
    diag[0] -= d0          # row 1 minus row 0 drops s_0
    rhs[0] -= r0
    diag[-1] -= d1         # row n-2 minus row n-1 drops s_{n-1}
    rhs[-1] -= rn
    for i in range(1, n - 2):               # Thomas: forward elimination
        w = lower[i] / diag[i - 1]
        diag[i] -= w * upper[i - 1]
        rhs[i] -= w * rhs[i - 1]
    s = np.empty((n, slope.shape[1]))
    s[n - 2] = rhs[-1] / diag[-1]
    for i in range(n - 4, -1, -1):          # back substitution, s[i + 1] is row i of the reduced system
        s[i + 1] = (rhs[i] - upper[i] * s[i + 2]) / diag[i]
    s[0] = (r0 - d0 * s[1]) / h[1]
    s[-1] = (rn - d1 * s[-2]) / h[-2]
    return s
