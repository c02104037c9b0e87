"""Convergence in dt of the kick-then-flight step under uniform mean shear (no collisions).

Between collisions eq. (2.9) with U = g (y - ly/2) gives for the fluctuation v' = v - U e_x
dv'/dt = -B v' + F, B = I/tau_v + G, G = g e_x e_y^T, <F F^T> = 2 D delta (eq. 2.6), whose
steady covariance Sigma_0 = theory.shear_temperature solves B S + S B^T = 2 D. A step
(docs/particles.md, section 1) kicks v' with U, D frozen and then drifts the particle by
v_y dt to where U differs by g v'_y dt:

    v' <- M (c v' + c_n L zeta),   M = I - dt G,   c, c_n^2 = (exp(-a), tau_v (1 - exp(-2a)))
    ("exact") or (1 - a, 2 dt) ("euler", eq. 2.10), a = dt/tau_v,

so its steady covariance solves the discrete Lyapunov equation S = (cM) S (cM)^T + c_n^2 M D M^T.

Order. Write cM = I - h B + h^2 C + O(h^3) and c_n^2 M D M^T = h Q1 + h^2 Q2 + O(h^3) (h = dt).
Then Sigma_h = Sigma_0 + h Sigma_1 + O(h^2) with B S0 + S0 B^T = Q1 = 2 D and

    B S1 + S1 B^T = C S0 + S0 C^T + B S0 B^T + Q2,
    exact: C = I/(2 tau^2) + G/tau, Q2 = -2 D/tau - 2 (G D + D G^T);
    euler: C = G/tau,               Q2 = -2 (G D + D G^T).

Sigma_1 != 0 for both schemes once g != 0 (for g = 0 it vanishes for "exact", and is D/2
for "euler", i.e. tau D / (1 - a/2) to first order): the steady covariance is first order in
dt. Below: (a) Sigma_h - Sigma_0 has observed order 1 and Sigma_h - Sigma_0 - h Sigma_1 order
2 (so Sigma_1 is the leading coefficient); (b) the engine's covariance is Sigma_h within
5 SE at dt/tau_v = 0.4, 0.2, 0.1, where Sigma_h - Sigma_0 is resolved (> 5 SE) for most
(scheme, dt). Together: the engine's statistics tend to the continuous theory at first
order in dt.
"""
import math

import numpy as np
import pytest
from scipy import linalg

from ffs import theory
from ffs.particles.engine import EngineParams, Flow, advance, initial_state
from ffs.flow.profiles import as_flow

# the paper's tensor tau_v^2 D (section 3.1, fig. 3); St_gamma = g tau_v = 1.5
TAU2D = np.array([[210.34, -17.40, 0.0], [-17.40, 4.46, 0.0], [0.0, 0.0, 31.51]])
TAU, G_RATE = 10.0, 0.15
D = TAU2D / TAU ** 2
GM = np.zeros((3, 3))
GM[0, 1] = G_RATE


def _step_coefficients(h, scheme):
    if scheme == "exact":
        return math.exp(-h / TAU), TAU * -math.expm1(-2 * h / TAU)
    return 1 - h / TAU, 2 * h


def _sigma_h(h, scheme):
    """Steady covariance of the discrete step (discrete Lyapunov equation, scipy)."""
    c, cn2 = _step_coefficients(h, scheme)
    M = np.eye(3) - h * GM
    return linalg.solve_discrete_lyapunov(c * M, cn2 * M @ D @ M.T)


def _sigma_1(scheme):
    """First-order coefficient Sigma_1 of Sigma_h (module docstring)."""
    S0 = theory.shear_temperature(TAU, D, G_RATE)
    B = np.eye(3) / TAU + GM
    if scheme == "exact":
        C, Q2 = np.eye(3) / (2 * TAU ** 2) + GM / TAU, -2 * D / TAU - 2 * (GM @ D + D @ GM.T)
    else:
        C, Q2 = GM / TAU, -2 * (GM @ D + D @ GM.T)
    return linalg.solve_continuous_lyapunov(B, C @ S0 + S0 @ C.T + B @ S0 @ B.T + Q2)


@pytest.mark.parametrize("scheme", ["exact", "euler"])
def test_discrete_steady_covariance_converges_at_first_order(scheme):
    S0 = theory.shear_temperature(TAU, D, G_RATE)
    B = np.eye(3) / TAU + GM
    np.testing.assert_allclose(S0, linalg.solve_continuous_lyapunov(B, 2 * D), rtol=1e-12, atol=1e-14)
    S1 = _sigma_1(scheme)
    assert abs(S1[0, 0]) > 1e-3 * S0[0, 0]          # a genuine first-order term
    hs = TAU * np.array([0.1, 0.05, 0.025])
    e1 = np.array([np.abs(_sigma_h(h, scheme) - S0).max() for h in hs])
    e2 = np.array([np.abs(_sigma_h(h, scheme) - S0 - h * S1).max() for h in hs])
    # halving dt: error ratios within 10 % of 2^1 and 2^2 (observed 2.02-2.06 and 4.01-4.12)
    assert np.all(np.abs(e1[:-1] / e1[1:] / 2 - 1) < 0.1)
    assert np.all(np.abs(e2[:-1] / e2[1:] / 4 - 1) < 0.1)


def _cov_se(T, n):
    """SE of each sample covariance element of n independent N(0, T) vectors:
    var(s_ij) = (T_ii T_jj + T_ij^2) / n."""
    d = np.diag(T)
    return np.sqrt((np.outer(d, d) + T ** 2) / n)


@pytest.mark.parametrize("scheme", ["exact", "euler"])
def test_engine_shear_covariance_follows_discrete_form_as_dt_shrinks(scheme):
    """Lees-Edwards, no collisions, 2e5 particles after 10 tau_v (the start N(U, tau_v D)
    has relaxed to 1e-8 of its offset). Particles are independent (no collisions) and the
    steady state of the linear step is Gaussian, so the SE of each element of the sample
    covariance of v' at the final time is _cov_se (independent particles at one time)."""
    n = 200_000
    S0 = theory.shear_temperature(TAU, D, G_RATE)
    resolved = []
    for ratio in (0.4, 0.2, 0.1):
        dt = ratio * TAU
        p = EngineParams(lx=400.0, ly=400.0, lz=400.0, diameter=1.0, tau_v=TAU, dt=dt,
                         y_boundary="lees-edwards", shear_rate=G_RATE, collisions=False, scheme=scheme,
                         seed=21)
        tab = Flow.uniform(p.ly, G_RATE, D).tables()
        s, _ = advance(initial_state(p, tab, n), p, tab, int(round(10 / ratio)))
        U = as_flow(tab).mean_velocity(s.pos[:, 1])
        v = np.array(s.vel)
        v[:, 0] -= U
        Sh = _sigma_h(dt, scheme)
        se = _cov_se(Sh, n)
        assert np.all(np.abs(np.cov(v.T) - Sh) < 5 * se)
        resolved.append(abs(Sh[0, 0] - S0[0, 0]) > 5 * se[0, 0])
    # the dt error of T_xx is resolved (exact: 18, 8.6, 4.2 SE at 0.4, 0.2, 0.1; euler: 70, 35, 18)
    assert resolved == ([True, True, False] if scheme == "exact" else [True, True, True])
