"""The OU process with mean shear against expm quadrature and the Lyapunov solver."""
import numpy as np
import pytest
from scipy import integrate, linalg

from ffs import theory

D3 = np.array([[210.34, -17.40, 0.0], [-17.40, 4.46, 0.0], [0.0, 0.0, 31.51]]) / 300.0**2


def _drift(tau, n, g):
    A = -np.eye(n) / tau
    A[0, 1] -= g
    return A


@pytest.mark.parametrize("g", [0.0, 0.03])
@pytest.mark.parametrize("n", [2, 3])
def test_steady_shear_temperature_solves_lyapunov(n, g):
    tau = 300.0
    D = D3[:n, :n]
    A = _drift(tau, n, g)
    ref = linalg.solve_continuous_lyapunov(A, -2 * D)  # A T + T A^T = -2D
    np.testing.assert_allclose(theory.shear_temperature(tau, D, g), ref, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("g", [0.0, 0.02])
def test_transient_covariance_against_expm_quadrature(g):
    tau, t = 250.0, 180.0
    S0 = np.diag([0.3, 0.01, 0.05])
    A = _drift(tau, 3, g)
    P = linalg.expm(A * t)
    noise = integrate.quad_vec(lambda s: linalg.expm(A * s) @ (2 * D3) @ linalg.expm(A * s).T, 0, t, epsabs=1e-14)[0]
    np.testing.assert_allclose(theory.ou_covariance(t, tau, D3, S0, g), P @ S0 @ P.T + noise, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(theory.ou_mean(t, tau, [1.0, 0.5, 0.0], g), P @ [1.0, 0.5, 0.0], rtol=1e-12)


def test_long_time_limits_and_small_step():
    tau = 100.0
    np.testing.assert_allclose(theory.ou_covariance(1e6, tau, D3, None, 0.01),
                               theory.shear_temperature(tau, D3, 0.01), rtol=1e-12)
    # one short step: covariance ~ 2 D h (the Euler increment of eq. 2.10), to O(h/tau)
    h = 1e-3
    np.testing.assert_allclose(theory.ou_step_covariance(h, tau, D3), 2 * D3 * h, rtol=2 * h / tau)


def test_shear_needs_two_components():
    with pytest.raises(ValueError, match="shear_rate"):
        theory.ou_covariance(1.0, 1.0, [[1.0]], None, 0.1)


def test_the_solver_order_given_to_a_closed_form_is_refused():
    """ou_covariance(t, tau_v, D, S0) called as solve_transient(tau_v, D, S0, times): D lands on
    tau_v and is refused by name; keyword calls give the same numbers in any order."""
    D, S0 = np.array([[0.5]]), np.array([[0.2]])
    with pytest.raises(ValueError, match="tau_v must be one number"):
        theory.ou_covariance(2.0, D, S0, [1.0])
    a = theory.ou_covariance(1.0, 2.0, D, S0)
    b = theory.ou_covariance(initial_covariance=S0, D=D, tau_v=2.0, t=1.0)
    # exact: S0 e^{-2t/tau} + tau D (1 - e^{-2t/tau})
    assert float(a[0, 0]) == float(b[0, 0]) == pytest.approx(0.2 * np.exp(-1) + 1.0 * (1 - np.exp(-1)), rel=1e-14)
