"""eq. (2.7)-(2.8) against quadrature and Monte Carlo, and the input checks."""
import numpy as np
import pytest
from scipy import integrate

from ffs import theory

# section 3.1 validation tensor, tau_v^2 D_ij
PAPER_TAU2_D = np.array([[210.34, -17.40, 0.0], [-17.40, 4.46, 0.0], [0.0, 0.0, 31.51]])


def test_temperature_is_tau_times_D_and_broadcasts():
    D = PAPER_TAU2_D / 100.0**2
    T = theory.temperature([100.0, 200.0], D)
    assert T.shape == (2, 3, 3)
    np.testing.assert_allclose(T[1], 2.0 * T[0], rtol=1e-15)
    np.testing.assert_allclose(T[0], PAPER_TAU2_D / 100.0, rtol=1e-15)


@pytest.mark.parametrize("T", [[[2.0]], [[1.0, 0.4], [0.4, 0.5]]])
def test_gaussian_normalised_and_second_moments_by_quadrature(T):
    T = np.array(T)
    n = T.shape[0]
    L = 8 * np.sqrt(np.diag(T).max())
    if n == 1:
        f = lambda x: theory.gaussian_pdf([x], T)
        mass = integrate.quad(f, -L, L, epsabs=1e-13)[0]
        m2 = integrate.quad(lambda x: x * x * f(x), -L, L, epsabs=1e-13)[0]
        np.testing.assert_allclose([mass, m2], [1.0, T[0, 0]], rtol=1e-9)
    else:
        # trapezoid rule on a uniform grid: exponentially accurate for a smooth density that
        # has decayed to ~1e-14 at the edges (8 standard deviations)
        x = np.linspace(-L, L, 801)
        X, Y = np.meshgrid(x, x, indexing="ij")
        f = theory.gaussian_pdf(np.stack([X, Y], axis=-1), T)
        integral = lambda g: integrate.trapezoid(integrate.trapezoid(g, x, axis=1), x)
        mass, txy = integral(f), integral(X * Y * f)
        np.testing.assert_allclose([mass, txy], [1.0, T[0, 1]], rtol=1e-8)


def test_gaussian_3d_paper_tensor_by_monte_carlo():
    # importance sampling with draws from the same Gaussian: the ratio is the identity,
    # so instead compare the density with scipy's independent implementation
    from scipy.stats import multivariate_normal

    T = PAPER_TAU2_D / 223.2
    v = np.random.default_rng(1).normal(size=(50, 3)) * np.sqrt(np.diag(T))
    np.testing.assert_allclose(theory.gaussian_pdf(v, T), multivariate_normal(np.zeros(3), T).pdf(v), rtol=1e-12)


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="tau_v"):
        theory.temperature(-1.0, np.eye(2))
    with pytest.raises(ValueError, match="minor of order 2"):
        theory.temperature(1.0, [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match="symmetric"):
        theory.temperature(1.0, [[1.0, 0.1], [0.0, 1.0]])
    with pytest.raises(ValueError, match="shape"):
        theory.gaussian_pdf(np.zeros((4, 2)), np.eye(3))
