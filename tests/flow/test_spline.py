"""The flow's not-a-knot spline (ffs.flow.spline) against scipy's CubicSpline and against
the polynomials it must reproduce exactly."""
import subprocess
import sys

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from ffs.flow.spline import spline_coefficients


def _evaluate(x, coef, xq):
    i = np.clip(np.searchsorted(x, xq, side="right") - 1, 0, x.size - 2)
    t = (xq - x[i])[:, None]
    return sum(coef[i, :, k] * t ** k for k in range(4))


def _grid(rng, n):
    x = np.cumsum(rng.uniform(0.05, 1.0, n))    # widths differing by up to 20x
    return x - x[0]


@pytest.mark.parametrize("n", [2, 3, 4, 5, 6, 17, 129, 3000])
def test_coefficients_are_scipys(n):
    rng = np.random.default_rng(n)
    x = _grid(rng, n)
    y = rng.normal(size=(n, 7))
    ref = CubicSpline(x, y, axis=0, bc_type="not-a-knot" if n > 2 else "natural")
    expected = np.transpose(ref.c[::-1], (1, 2, 0))
    coef = spline_coefficients(x, y)
    assert coef.shape == (n - 1, 7, 4)
    # two solutions of one linear system: round-off times its condition
    np.testing.assert_allclose(coef, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("n, degree", [(2, 1), (3, 2), (4, 3), (9, 3), (200, 3)])
def test_reproduces_polynomials_of_its_degree(n, degree):
    """Not-a-knot makes the spline through a cubic that cubic (a parabola through three
    points, a line through two); nothing else passes through the data with that degree."""
    rng = np.random.default_rng(degree * 100 + n)
    x = _grid(rng, n)
    p = rng.normal(size=(degree + 1, 3))
    poly = lambda s: sum(p[k] * s[:, None] ** k for k in range(degree + 1))   # noqa: E731
    coef = spline_coefficients(x, poly(x))
    xq = rng.uniform(x[0], x[-1], 500)
    scale = np.abs(poly(xq)).max()
    # round-off of the slopes, amplified by the 20x spread of the widths and up to 200 rows
    np.testing.assert_allclose(_evaluate(x, coef, xq), poly(xq), rtol=0, atol=1e-11 * scale)


def test_interpolates_and_is_twice_continuously_differentiable():
    rng = np.random.default_rng(3)
    x = _grid(rng, 40)
    y = np.sin(x)[:, None] + rng.normal(scale=0.1, size=(40, 1))
    c = spline_coefficients(x, y)
    h = np.diff(x)[:-1, None]
    np.testing.assert_allclose(c[:, :, 0], y[:-1], rtol=0, atol=0)
    # continuity to round-off of O(1) values (1e-11); the third derivative, c3 = t / h with t
    # a difference of slopes, loses a few digits more (1e-9)
    right = c[:-1]   # value, slope and curvature at the right end of each interval
    for k, (v, w) in enumerate([
            (right[..., 0] + right[..., 1] * h + right[..., 2] * h ** 2 + right[..., 3] * h ** 3, c[1:, :, 0]),
            (right[..., 1] + 2 * right[..., 2] * h + 3 * right[..., 3] * h ** 2, c[1:, :, 1]),
            (2 * right[..., 2] + 6 * right[..., 3] * h, 2 * c[1:, :, 2])]):
        np.testing.assert_allclose(v, w, rtol=0, atol=1e-11 * np.abs(w).max(), err_msg=f"derivative {k}")
    # not-a-knot: the third derivative is continuous across the second and the next-to-last knots
    np.testing.assert_allclose(c[0, :, 3], c[1, :, 3], rtol=1e-9)
    np.testing.assert_allclose(c[-2, :, 3], c[-1, :, 3], rtol=1e-9)


def test_a_run_imports_none_of_scipys_interpolation_or_optimisation():
    """The Flow of run 13 is built with NumPy alone (importing those costs a run a few tenths
    of a second)."""
    code = ("import sys\n"
            "from ffs.particles import SimulationConfig\n"
            "cfg = SimulationConfig(n=200, diameter=105.4 / 39.3, tau_v=1018.5, profile='couette')\n"
            "cfg.flow\n"
            "print(sorted(m for m in ('scipy.interpolate', 'scipy.optimize', 'scipy.special')"
            " if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
