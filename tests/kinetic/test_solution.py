"""Outputs of KineticSolution: point values, marginals, L2 distance."""
import numpy as np
import pytest

from ffs import theory
from ffs.kinetic import solve_steady

TAU = 2.0
D2 = np.array([[0.5, -0.2], [-0.2, 0.3]])
T2 = theory.temperature(TAU, D2)


@pytest.fixture(scope="module")
def sol2():
    return solve_steady(TAU, D2, cells=32)


def test_pdf_at_points_matches_gaussian(sol2):
    rng = np.random.default_rng(1)
    v = rng.multivariate_normal(np.zeros(2), T2, size=500)
    f = sol2.pdf(v)
    ref = theory.gaussian_pdf(v, T2)
    # pointwise error of Q2 at 32 cells ~ 1e-4 of the peak
    assert np.max(np.abs(f - ref)) < 1e-3 * ref.max()
    assert f.shape == (500,)


def test_pdf_is_zero_outside_the_domain(sol2):
    far = np.array([[50.0, 50.0], [-40.0, 3.0]])
    np.testing.assert_array_equal(sol2.pdf(far), 0.0)


def test_pdf_nodal_values(sol2):
    """At the Lagrange nodes the interpolant returns its coefficients exactly."""
    v = sol2.basis.doflocs[:, ::37].T
    np.testing.assert_allclose(sol2.pdf(v), sol2.dofs[::37], rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("axis", [0, 1])
def test_marginals_are_one_dimensional_gaussians(sol2, axis):
    s, m = sol2.marginal(axis, points=np.linspace(-2.0, 2.0, 9))
    ref = theory.gaussian_pdf(s[:, None], T2[axis:axis + 1, axis:axis + 1])
    # trapezoid over the enclosing box of a C0 piecewise quadratic: ~1e-4 relative
    np.testing.assert_allclose(m, ref, rtol=2e-3, atol=1e-5)


def test_marginal_3d():
    D3 = np.diag([0.5, 0.3, 0.4])
    sol = solve_steady(1.0, D3, cells=10)
    s, m = sol.marginal(2, points=np.array([0.0, 0.5]), quadrature_points=41)
    np.testing.assert_allclose(m, theory.gaussian_pdf(s[:, None], [[0.4]]), rtol=1e-2)


def test_relative_l2_is_zero_for_itself_and_one_for_zero(sol2):
    assert sol2.relative_l2(sol2.pdf) < 1e-12
    assert sol2.relative_l2(lambda v: 2 * sol2.pdf(v)) == pytest.approx(0.5, rel=1e-10)


def test_bad_arguments(sol2):
    with pytest.raises(ValueError, match="axis"):
        sol2.marginal(2)
    with pytest.raises(ValueError, match="v"):
        sol2.pdf(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="reference"):
        sol2.relative_l2(np.ones(3))
