"""theory.esbgk: the homogeneous ES-BGK balance against a direct integration of its moment ODE, the
collision frequency against quadrature, and the Grad-level matching of the relaxation rate."""
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from ffs import theory

D = np.array([[1.0, -0.1, 0.05], [-0.1, 0.2, 0.02], [0.05, 0.02, 0.3]])


def _ode(tau, D, S, nd, d):
    """dT/dt of the module doc of ffs.theory.esbgk, T flattened; nu from its own formula here."""
    chi = lambda phi: (1 - phi / 2) / (1 - phi) ** 3   # noqa: E731  Carnahan-Starling
    phi = nd * np.pi * d ** 3 / 6
    N = np.zeros((3, 3))
    N[0, 1] = 1.0

    def rhs(t, x):
        T = x.reshape(3, 3)
        Ti = max(np.trace(T) / 3, 0.0)
        rate = 0.8 * 4 * chi(phi) * nd * d ** 2 * np.sqrt(np.pi * Ti)
        return (-2 / tau * T + 2 * D - S * (N @ T + T @ N.T) - rate * (T - Ti * np.eye(3))).ravel()
    return rhs


@pytest.mark.parametrize("S, nd, branch, start", [(0.5, 0.1, "cold", 0.0), (5.0, 0.1, "cold", 0.0),
                                                  (5.0, 0.1, "hot", 600.0), (2.0, 1.0, "cold", 0.0)])
def test_closed_form_is_the_steady_state_of_the_moment_ode(S, nd, branch, start):
    """Integrated from rest (T = 0) the moment ODE reaches the "cold" root; from a hot start
    (T_iso = 600 > the unstable middle root) the "hot" one; five-point agreement to 1e-8."""
    tau, d = 1.0, 0.5
    T = theory.esbgk_homogeneous(tau, D, S, nd, d, branch=branch)
    sol = solve_ivp(_ode(tau, D, S, nd, d), (0.0, 400.0 * tau), (start * np.eye(3)).ravel(), method="LSODA",
                    rtol=1e-11, atol=1e-12)
    end = sol.y[:, -1].reshape(3, 3)
    assert np.max(np.abs(end - T)) < 1e-8 * np.max(np.abs(T))
    assert np.max(np.abs(_ode(tau, D, S, nd, d)(0, T.ravel()))) < 1e-11 * np.max(np.abs(T))


def test_bistable_case_has_distinct_branches():
    """S tau_v = 5 at n = 0.1 (d = 0.5) has three roots: the two stable ones differ ~200-fold."""
    cold = theory.esbgk_homogeneous(1.0, D, 5.0, 0.1, 0.5)
    hot = theory.esbgk_homogeneous(1.0, D, 5.0, 0.1, 0.5, branch="hot")
    assert np.trace(hot) > 100 * np.trace(cold)


def test_no_collisions_is_the_shear_temperature():
    for S in (0.0, 0.7, 40.0):
        T = theory.esbgk_homogeneous(3.0, D, S, 0.0, 1.0)
        assert np.allclose(T, theory.shear_temperature(3.0, D, S), rtol=1e-13, atol=0)


def test_broadcasts_over_points():
    Ds = np.stack([D, 2 * D, 0.5 * D])
    S = np.array([0.1, 0.5, 1.0])
    T = theory.esbgk_homogeneous(2.0, Ds, S, 0.05, 0.8)
    for k in range(3):
        assert np.allclose(T[k], theory.esbgk_homogeneous(2.0, Ds[k], S[k], 0.05, 0.8), rtol=1e-13)


def test_collision_frequency_is_chi_n_pi_d2_mean_relative_speed():
    """nu = chi n pi d^2 <|g|>, g the relative velocity of two Gaussian particles (variance 2 T per
    component), <|g|> by quadrature of the Maxwell speed distribution."""
    T, nd, d = 0.37, 2e-3, 1.3
    s2 = 2 * T
    mean_g = quad(lambda g: g * 4 * np.pi * g ** 2 * np.exp(-g * g / (2 * s2)) / (2 * np.pi * s2) ** 1.5, 0, np.inf)[0]
    phi = nd * np.pi * d ** 3 / 6
    chi = (1 - phi / 2) / (1 - phi) ** 3
    assert theory.hard_sphere_collision_frequency(nd, d, T) == pytest.approx(chi * nd * np.pi * d ** 2 * mean_g, rel=1e-12)


def test_relaxation_rate_is_p_over_the_chapman_enskog_viscosity():
    """nu (1 - b) = chi p / mu, mu = 5 sqrt(T / pi) / (16 d^2) (first Chapman-Enskog, unit mass)."""
    T, nd, d = 0.8, 1e-4, 2.0
    phi = nd * np.pi * d ** 3 / 6
    chi = (1 - phi / 2) / (1 - phi) ** 3
    mu = 5 * np.sqrt(T / np.pi) / (16 * d ** 2)
    assert theory.esbgk_relaxation_rate(nd, d, T) == pytest.approx(chi * nd * T / mu, rel=1e-12)
    assert theory.enskog_chi(0.2) == pytest.approx(0.9 / 0.512, rel=1e-14)


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="positive semi-definite"):
        theory.esbgk_homogeneous(1.0, [[1, 2, 0], [2, 1, 0], [0, 0, 1]], 0.0, 0.1, 1.0)
    with pytest.raises(ValueError, match="number_density"):
        theory.esbgk_homogeneous(1.0, D, 0.0, 10.0, 1.0)           # phi = 5.2 > 0.74
    with pytest.raises(ValueError, match="branch"):
        theory.esbgk_homogeneous(1.0, D, 0.0, 0.1, 1.0, branch="warm")
    with pytest.raises(ValueError, match="tau_v"):
        theory.esbgk_homogeneous(-1.0, D, 0.0, 0.1, 1.0)
