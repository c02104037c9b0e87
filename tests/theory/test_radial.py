"""Section 5.1 (eqs. 5.1-5.21) against quadrature, the ODE, and a Monte Carlo of the collisions.

The Monte Carlo uses the three-dimensional elastic collision rule directly (pairs drawn from
eq. 5.1, line of centres weighted by (w.k)_+), so it checks the reduction (5.5)-(5.12) and
the normalisation of eps, N_in and N_out independently of the closed forms.
"""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate
from scipy.special import k0

from ffs import theory


def _pdf_oracle(v, T, eps):
    """eq. (5.16) as printed (in v, with scipy's k0), integrated by quad at 1e-13 on geometric pieces.

    Written as eps / (2 pi T v) int (s/v)^(1-eps) g(s) ds, the same integral without overflow."""
    g = lambda s: (s / v) ** (1 - eps) * np.exp(-s * s / (2 * T)) * k0(s * s / (2 * T))
    r = np.sqrt(T)
    pts = [v]
    while pts[-1] < r:
        pts.append(min(pts[-1] * 10, r))
    pts = sorted({p for p in pts + [2 * r, 4 * r, 7 * r, 12 * r] if p >= v})
    opts = dict(epsabs=0, epsrel=1e-13, limit=200)
    tot = sum(integrate.quad(g, lo, hi, **opts)[0] for lo, hi in zip(pts[:-1], pts[1:]))
    tot += integrate.quad(g, pts[-1], np.inf, **opts)[0]
    return eps / (2 * np.pi * T * v) * tot


def _log_quad(fun, T, lo=-350.0, hi=np.log(14.0)):
    """int fun(v) dv over v = sqrt(T) e^u, u in [lo, hi]: one piece below u = -10 (where the
    integrand is ~ e^(eps u)), unit pieces above. The mass below e^-350 sqrt(T) is e^(-350 eps)."""
    edges = [lo] + [u for u in np.arange(-10.0, hi, 1.0) if u > lo] + [hi]
    h = lambda u: fun(np.sqrt(T) * np.exp(u)) * np.sqrt(T) * np.exp(u)
    return sum(integrate.quad(h, a, b, epsabs=0, epsrel=1e-12)[0] for a, b in zip(edges[:-1], edges[1:]))


@pytest.mark.parametrize("eps", [1e-3, 0.2148, 1.0, 2.0, 3.5, 50.0])
@pytest.mark.parametrize("T", [0.3, 4.3])
def test_radial_pdf_against_quadrature_of_printed_integral(T, eps):
    v = np.sqrt(T) * np.geomspace(1e-6, 10, 11)
    ref = np.array([_pdf_oracle(x, T, eps) for x in v])
    # the requirement is 1e-8 relative on [1e-6, 10] sqrt(T_xx); the oracle itself is good to ~1e-12
    np.testing.assert_allclose(theory.radial_pdf(v, T, eps), ref, rtol=1e-10, atol=0)


@pytest.mark.parametrize("eps", [0.1, 0.3, 1.5])
def test_normalisation_5_17_and_mean_square_5_18_by_quadrature(eps):
    T = 2.0
    f = lambda v: theory.radial_pdf(v, T, eps)
    mass = _log_quad(lambda v: 2 * np.pi * v * f(v), T)
    m2 = _log_quad(lambda v: 2 * np.pi * v ** 3 * f(v), T)
    # quadrature at 1e-12 per piece; the tail beyond 14 sqrt(T) is below e^-196
    assert mass == pytest.approx(1.0, rel=1e-9)
    assert m2 == pytest.approx(float(theory.radial_mean_square(T, eps)), rel=1e-9)
    # the printed (5.18), 4 T eps / (3 (2 + eps)), is twice the moment of (5.16)
    assert m2 == pytest.approx(0.5 * 4 * T * eps / (3 * (2 + eps)), rel=1e-9)


@pytest.mark.parametrize("eps", [0.05, 0.7, 3.0])
def test_pdf_solves_ode_5_15_and_balance_5_2(eps):
    T, tau = 1.3, 250.0
    v = np.sqrt(T) * np.array([1e-3, 0.05, 0.4, 1.0, 2.2, 4.0])
    h = 1e-5 * v  # central differences: truncation ~ (h v / T)^2 < 1e-8, round-off ~ 1e-14 v / h = 1e-9
    f = lambda x: theory.radial_pdf(x, T, eps)
    g = np.exp(-v ** 2 / (2 * T)) * k0(v ** 2 / (2 * T))
    # second line of (5.15) times the integrating factor v^(2-eps) (avoids the cancellation of
    # f' against (2-eps) f / v where f ~ v^(eps-2)): (v^(2-eps) f)' = -eps v^(1-eps) g / (2 pi T)
    P = lambda x: x ** (2 - eps) * f(x)
    dP = (P(v + h) - P(v - h)) / (2 * h)
    np.testing.assert_allclose(dP[1:], -eps / (2 * np.pi * T) * v[1:] ** (1 - eps) * g[1:], rtol=1e-6)
    # (5.2) with the kinetic module's fluxes: -(1/(tau v)) d(v^2 f)/dv = N_in - N_out
    d_v2f = ((v + h) ** 2 * f(v + h) - (v - h) ** 2 * f(v - h)) / (2 * h)
    n_in = theory.radial_influx(v, T, eps, tau)
    n_out = theory.radial_loss_rate(eps, tau) * f(v)
    np.testing.assert_allclose(-d_v2f / (tau * v), n_in - n_out, rtol=1e-6, atol=1e-7 * np.abs(n_in).max())
    np.testing.assert_allclose(theory.radial_outflux(v, T, eps, tau), n_out, rtol=1e-14)


def _collisions(rng, size, T):
    """Pairs from (5.1), a line of centres k uniform on the sphere, and the weight (w.k)_+.

    Returns (weight, post-collisional radial speed of the first particle). With unit n d^2 the
    collision frequency of a particle is 4 pi E[weight].
    """
    vx = rng.normal(0.0, np.sqrt(T), size)
    vx_star = rng.normal(0.0, np.sqrt(T), size)
    k = rng.normal(size=(size, 3))
    k /= np.linalg.norm(k, axis=1, keepdims=True)
    w = np.zeros((size, 3))
    w[:, 0] = vx - vx_star
    wk = np.sum(w * k, axis=1)
    weight = np.maximum(wk, 0.0)
    v_post = np.zeros((size, 3))
    v_post[:, 0] = vx
    v_post -= wk[:, None] * k  # elastic, equal masses: v' = v - (w.k) k
    return weight, np.hypot(v_post[:, 1], v_post[:, 2])


def test_collision_frequency_and_influx_by_monte_carlo():
    rng = np.random.default_rng(20101)
    T, size = 2.5, 400_000
    weight, vr = _collisions(rng, size, T)
    rate = 4 * np.pi * weight.mean()
    se = 4 * np.pi * weight.std() / np.sqrt(size)
    # 4 standard errors
    assert abs(rate - float(theory.collision_frequency(1.0, 1.0, T))) < 4 * se
    # distribution of the radial speed produced: 2 pi v N_in (tau / eps) dv, eq. (5.12) corrected
    edges = np.sqrt(T) * np.array([0.0, 0.05, 0.2, 0.5, 0.9, 1.4, 2.0, 3.0])
    tau, eps = 1.0, 1.0
    p_ref = np.array([integrate.quad(lambda v: 2 * np.pi * v * theory.radial_influx(v, T, eps, tau) * tau / eps,
                                     a, b, epsrel=1e-11)[0] for a, b in zip(edges[:-1], edges[1:])])
    W = weight.sum()
    for (a, b), p in zip(zip(edges[:-1], edges[1:]), p_ref):
        ind = (vr >= a) & (vr < b)
        p_mc = np.sum(weight * ind) / W
        se_b = np.sqrt(np.sum(weight ** 2 * (ind - p_mc) ** 2)) / W  # delta-method SE of a ratio estimate
        assert abs(p_mc - p) < 4 * se_b, (a, b, p_mc, p, se_b)  # 4 standard errors
    # mean square radial speed produced by a collision: 2 T / 3 (the source of the energy balance)
    m2 = np.sum(weight * vr ** 2) / W
    se_m2 = np.sqrt(np.sum(weight ** 2 * (vr ** 2 - m2) ** 2)) / W
    assert abs(m2 - 2 * T / 3) < 4 * se_m2


def test_stationary_distribution_by_renewal_monte_carlo():
    """Collisions at rate eps/tau reset v_r to a fresh post-collisional speed; drag decays it.

    At a random time the age since the last collision is Exp(eps/tau), so v_r = V exp(-age/tau)
    = V U^(1/eps) with V a post-collisional speed: the model behind (5.2), (5.14), solved by sampling.
    """
    rng = np.random.default_rng(5)
    T, eps, size = 4.3, 0.2148, 300_000
    weight, vr = _collisions(rng, 3 * size, T)
    V = vr[rng.choice(vr.size, size, p=weight / weight.sum())]
    sample = V * rng.random(size) ** (1.0 / eps)
    edges = np.sqrt(T) * np.array([0.0, 1e-4, 1e-2, 0.1, 0.3, 0.6, 1.0, 1.6, 2.5, 4.0])
    mass = lambda v: 2 * np.pi * v * theory.radial_pdf(v, T, eps)
    p_ref = np.array([_log_quad(mass, T, np.log(a / np.sqrt(T)) if a > 0 else -350.0, np.log(b / np.sqrt(T)))
                      for a, b in zip(edges[:-1], edges[1:])])
    counts = np.histogram(sample, edges)[0] / size
    se = np.sqrt(p_ref * (1 - p_ref) / size)
    # 4.5 standard errors per bin (9 bins; resampling adds a little variance)
    np.testing.assert_array_less(np.abs(counts - p_ref), 4.5 * se + 1e-12)
    m2 = np.mean(sample ** 2)
    assert abs(m2 - float(theory.radial_mean_square(T, eps))) < 4 * np.std(sample ** 2) / np.sqrt(size)  # 4 SE


def test_small_eps_limit_5_19():
    T, tau, n, d = 4.3, 223.2, 6.905e-5, 1.377
    eps = np.array([0.1, 0.05, 0.025, 0.0125])
    err = np.abs(theory.radial_mean_square(T, eps) / theory.radial_mean_square_small_eps(T, eps) - 1)
    order = np.log2(err[:-1] / err[1:])
    np.testing.assert_allclose(order, 1.0, atol=0.04)  # first order in eps (error eps/(2+eps))
    # the second line of (5.19), corrected: (2 sqrt(pi) / 3) tau n d^2 T^(3/2)
    e1 = theory.collision_parameter(tau, n, d, T)
    assert float(theory.radial_mean_square_small_eps(T, e1)) == pytest.approx(
        2 * np.sqrt(np.pi) / 3 * tau * n * d ** 2 * T ** 1.5, rel=1e-14)


@pytest.mark.parametrize("eps", [0.2, 1.0, 1.5])
def test_large_v_asymptote_5_20(eps):
    T = 0.8
    x = np.array([5.0, 8.0, 12.0])
    v = np.sqrt(T) * x
    rel = theory.radial_pdf_large_v(v, T, eps) / theory.radial_pdf(v, T, eps) - 1
    # K0(z) = sqrt(pi/2z) e^-z (1 - 1/(8z) + ...): the asymptote is high by ~ T/(4 v^2)
    assert np.all(np.abs(rel * x ** 2 - 0.25) < 1.0 / x ** 2)  # next order: O(T^2 / v^4) relative


@pytest.mark.parametrize("eps", [0.01, 0.2, 1.0, 1.9])
def test_small_v_asymptote_5_21(eps):
    T = 2.0
    x = np.array([1e-1, 1e-2, 1e-3])
    v = np.sqrt(T) * x
    err = np.abs(theory.radial_pdf_small_v(v, T, eps) - theory.radial_pdf(v, T, eps)) * T
    # absolute error O(x^2 log x): at least a factor 40 per decade of x (order > 1.6)
    assert np.all(err[1:] < err[:-1] / 40)
    assert err[0] < 0.3 * x[0] ** 2 * abs(np.log(x[0]))
    # the printed (5.21), f ~ log(v^2/T) / (2 - eps), is not the leading behaviour for eps < 2:
    # the ratio of f to it is far from constant as v -> 0 (it grows like v^(eps-2) / log v)
    ratio = theory.radial_pdf(v, T, eps) / (np.log(v ** 2 / T) / (2 - eps))
    assert abs(ratio[-1] / ratio[0]) > 2.5


def test_gaussian_reference_is_the_2d_gaussian():
    m = 0.37
    v = np.linspace(0, 3, 7)
    two_d = theory.gaussian_pdf(np.stack([v, np.zeros_like(v)], axis=-1), 0.5 * m * np.eye(2))
    np.testing.assert_allclose(theory.radial_gaussian_pdf(v, m), two_d, rtol=1e-13)


@settings(max_examples=40, deadline=None)
@given(T=st.floats(0.05, 20.0), eps=st.floats(1e-3, 1.99), x1=st.floats(1e-5, 8.0), x2=st.floats(1e-5, 8.0))
def test_pdf_decreases_and_scales_with_sqrt_T(T, eps, x1, x2):
    """For eps < 2 the ODE gives f' = -(2 - eps) f / v - (positive) < 0; f(v; T) = f(v/sqrt(T); 1) / T."""
    lo, hi = sorted((x1, x2))
    if hi / lo < 1 + 1e-6:
        return
    f = theory.radial_pdf(np.sqrt(T) * np.array([lo, hi]), T, eps)
    assert f[0] > f[1] >= 0
    np.testing.assert_allclose(f * T, theory.radial_pdf(np.array([lo, hi]), 1.0, eps), rtol=1e-12)


def test_broadcasting_zero_and_huge_speeds():
    f = theory.radial_pdf(np.array([[0.0], [1.0], [1e200]]), 1.0, np.array([0.1, 3.0]))
    assert f.shape == (3, 2)
    assert np.all(np.isinf(f[0])) and np.all(f[2] == 0) and np.all(np.isfinite(f[1]))


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="eps"):
        theory.radial_pdf(1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="eps"):
        theory.radial_pdf(1.0, 1.0, np.nan)
    with pytest.raises(ValueError, match="eps must be <= 50"):
        theory.radial_pdf(1.0, 1.0, 51.0)
    with pytest.raises(ValueError, match="eps must be < 2"):
        theory.radial_pdf_small_v(0.1, 1.0, 2.5)
    with pytest.raises(ValueError, match="eps"):
        theory.radial_mean_square(1.0, -0.1)
    with pytest.raises(ValueError, match="v_r"):
        theory.radial_pdf(-1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="T_xx"):
        theory.radial_pdf(1.0, 0.0, 0.1)
    with pytest.raises(ValueError, match="tau_v"):
        theory.collision_parameter(-1.0, 1e-4, 1.0, 1.0)
    with pytest.raises(ValueError, match="mean_square"):
        theory.radial_gaussian_pdf(1.0, 0.0)


@pytest.mark.parametrize("eps", [0.05, 0.2])
def test_forced_mean_square_is_the_first_order_renewal_with_forcing(eps):
    """Collisions reset v at rate eps/tau; between them drag and the force act, so at a random
    time v = V exp(-A/tau) + a Gaussian of covariance tau D (1 - exp(-2A/tau)) per component,
    the age A ~ Exp(eps/tau). The superposition of fig. 23 is this model to first order in eps."""
    rng = np.random.default_rng(23)
    T, tau, Dyy, Dzz, size = 1.1, 50.0, 4e-3, 6e-3, 400_000
    weight, vr = _collisions(rng, 3 * size, T)
    V = vr[rng.choice(vr.size, size, p=weight / weight.sum())]
    decay = np.exp(-rng.exponential(tau / eps, size) / tau)
    spread = np.sqrt(tau * (1 - decay ** 2))
    angle = rng.uniform(0, 2 * np.pi, size)
    vy = V * decay * np.cos(angle) + spread * np.sqrt(Dyy) * rng.standard_normal(size)
    vz = V * decay * np.sin(angle) + spread * np.sqrt(Dzz) * rng.standard_normal(size)
    m2, se = np.mean(vy ** 2 + vz ** 2), np.std(vy ** 2 + vz ** 2) / np.sqrt(size)
    sup = float(theory.radial_mean_square_forced(T, eps, tau * Dyy, tau * Dzz))
    # the renewal model removes eps / (2 + eps) of the forced part; 4 standard errors besides
    gap = tau * (Dyy + Dzz) * eps / (2 + eps)
    assert abs(m2 - (sup - gap)) < 4 * se
    # no collisions: T_yy + T_zz of eq. (2.8); no force: eq. (5.18) corrected
    T_yz = theory.temperature(tau, np.diag([Dyy, Dzz]))
    assert float(theory.radial_mean_square_forced(T, 1e-300, tau * Dyy, tau * Dzz)) == pytest.approx(
        np.trace(T_yz), rel=1e-12)
    assert float(theory.radial_mean_square_forced(T, eps, 0.0, 0.0)) == float(theory.radial_mean_square(T, eps))


def test_collision_parameter_refuses_a_particle_count():
    """collision_parameter(223.2, 8000, 1.377, 4.3): 8000 spheres of d = 1.377 per unit volume
    fill 11000 times the volume (phi = 8000 pi d^3 / 6), so it must be refused, while the
    number density of run 1 (N / (lx ly lz)) gives the printed eps = 0.2148 (Table 3 / eq. 5.15)."""
    with pytest.raises(ValueError, match=r"volume fraction .* > 0\.74 .* not a particle count"):
        theory.collision_parameter(223.2, 8000, 1.377, 4.3)
    with pytest.raises(ValueError, match="number_density"):
        theory.collision_frequency(-1.0, 1.0, 1.0)
    eps = theory.collision_parameter(tau_v=223.2, number_density=6.905e-5, d=1.377, T_xx=4.30)
    assert float(eps) == pytest.approx(0.2148, abs=5e-5)
    # the limit is the densest packing pi / sqrt(18) = 0.7405: just below it is accepted
    n_max = 0.74 * 6 / np.pi
    assert float(theory.collision_frequency(n_max, 1.0, 1.0)) == pytest.approx(2 * n_max * np.sqrt(np.pi))
