"""D_ij from Eulerian velocity signals (ffs.flow.eulerian): the FFT correlation against a
slow NumPy twin, and the integral against AR(1) signals whose correlation is known exactly."""
import numpy as np
import pytest
from scipy.signal import lfilter

from ffs.flow.eulerian import diffusion_from_signals

K_SE = 4.0   # statistical assertions: |estimate - exact| < 4 standard errors (two-sided p ~ 6e-5)


def _ar1(n, T, dt, rng, size=()):
    """Stationary AR(1) with unit variance and R(k dt) = exp(-k dt / T) exactly."""
    phi = np.exp(-dt / T)
    x0 = rng.standard_normal(size)
    xi = np.sqrt(1.0 - phi ** 2) * rng.standard_normal((n,) + size)
    x, _ = lfilter([1.0], [1.0, -phi], xi, axis=0, zi=(phi * x0)[None])
    return x


def _trapezoid_of_ar1(T, dt, cutoff, shift=0):
    """Trapezoid rule on [0, cutoff] of R(k) = exp(-|k + shift| dt / T), summed term by term."""
    k = np.arange(int(round(cutoff / dt)) + 1)
    r = np.exp(-np.abs(k + shift) * dt / T)
    return dt * (r.sum() - 0.5 * (r[0] + r[-1]))


def _naive(ens, dt, cutoff):
    """The slow, obvious twin: pooled mean, lag-by-lag dot products, unbiased counts, trapezoid."""
    flat = [a.reshape(a.shape[0], a.shape[1], -1, a.shape[-1]) for a in ens]
    n_y, c = flat[0].shape[1], flat[0].shape[-1]
    mean = np.concatenate(flat, axis=0).mean(axis=(0, 2))
    steps = cutoff / dt
    n_full = int(np.floor(steps + 1e-9))
    frac = steps - n_full
    n_lags = n_full + (2 if frac > 1e-9 else 1)
    R = np.zeros((n_lags, n_y, c, c))
    count = np.zeros(n_lags)
    for a in flat:
        x = a - mean[None, :, None, :]
        n = x.shape[0]
        for k in range(n_lags):
            for i in range(c):
                for j in range(c):
                    R[k, :, i, j] += np.sum(x[k:, :, :, i] * x[:n - k, :, :, j], axis=(0, 2))
            count[k] += (n - k) * x.shape[2]
    R /= count[:, None, None, None]
    t = dt * np.arange(n_lags)
    grid = np.append(t[:n_full + 1], cutoff) if frac > 1e-9 else t
    vals = np.concatenate([R[:n_full + 1], (R[n_full] + frac * (R[n_full + 1] - R[n_full]))[None]]) \
        if frac > 1e-9 else R
    integral = np.trapezoid(vals, grid, axis=0)
    return R, integral


@pytest.mark.parametrize("cutoff", [3.0, 3.3])
def test_fft_correlation_matches_naive_twin(cutoff):
    rng = np.random.default_rng(0)
    ens = [rng.standard_normal((n, 2, 3, 2, 3)) + 0.5 for n in (40, 33)]   # homogeneous axes (3, 2)
    ens[0][:, :, :, :, 1] += 0.3 * ens[0][:, :, :, :, 0]
    res = diffusion_from_signals(ens, dt=0.25, tau_v=2.0, cutoff=cutoff)
    R, integral = _naive(ens, 0.25, cutoff)
    assert np.allclose(res.correlation, R, rtol=0, atol=1e-13)
    assert np.allclose(res.integral, integral, rtol=0, atol=1e-13)
    sym = 0.5 * (integral + np.swapaxes(integral, -1, -2)) / 4.0
    assert np.allclose(res.D, sym, rtol=0, atol=1e-14)
    assert np.allclose(res.covariance, R[0], rtol=0, atol=1e-13)


def test_single_array_equals_list_of_one():
    rng = np.random.default_rng(1)
    u = rng.standard_normal((64, 3, 3))
    a = diffusion_from_signals(u, 0.5, 1.0, cutoff=5.0)
    b = diffusion_from_signals([u], 0.5, 1.0, cutoff=5.0)
    assert np.array_equal(a.D, b.D) and a.D_standard_error is None


@pytest.fixture(scope="module")
def ou_run():
    """16 ensembles x 4 independent positions of AR(1)-built signals with known correlations."""
    rng = np.random.default_rng(2026)
    dt, n, n_y, Tp, Tq = 0.5, 2 ** 15, 4, 5.0, 2.0
    c, s, lag = 0.6, 0.8, 6          # u_y = c p + s q; u_z(t) = p(t - lag dt)
    ens = []
    for _ in range(16):
        p = _ar1(n + lag, Tp, dt, rng, (n_y,))
        q = _ar1(n, Tq, dt, rng, (n_y,))
        ux = p[lag:]
        ens.append(np.stack([ux, c * ux + s * q, p[:-lag]], axis=-1))
    res = diffusion_from_signals(ens, dt, tau_v=2.0, cutoff=40.0)
    return res, dict(dt=dt, n=n, Tp=Tp, Tq=Tq, c=c, s=s, lag=lag, cutoff=40.0, tau_v=2.0, n_ens=16)


def _check(res, pars, i, j, exact):
    # standard error: spread of the 16 x 4 independent (ensemble, position) estimates / sqrt(64).
    # The bias of subtracting the pooled sample mean, -cutoff Cov(mean_i, mean_j) / tau_v^2
    # (~0.03 % here, ~0.02 s.e.), is added to the exact value for completeness.
    est = res.D_ensembles[:, :, i, j].ravel()
    se = est.std(ddof=1) / np.sqrt(est.size)
    expected = exact + _bias(pars, i, j)
    assert abs(est.mean() - expected) < K_SE * se, (i, j, est.mean(), expected, se)
    return se


def _bias(pars, i, j):
    """-cutoff Cov(pooled mean_i, pooled mean_j) / tau_v^2; Var(AR(1) mean) = 2 T / T_total."""
    T_total = pars["n"] * pars["dt"] * pars["n_ens"]
    vp, vq = 2 * pars["Tp"] / T_total, 2 * pars["Tq"] / T_total
    c, s = pars["c"], pars["s"]
    cov = {(0, 0): vp, (1, 1): c * c * vp + s * s * vq, (0, 1): c * vp, (2, 2): vp, (0, 2): vp, (1, 2): c * vp}
    return -pars["cutoff"] * cov[(min(i, j), max(i, j))] / pars["tau_v"] ** 2


def test_ou_autocorrelation_integral_within_standard_errors(ou_run):
    res, p = ou_run
    exact = _trapezoid_of_ar1(p["Tp"], p["dt"], p["cutoff"]) / p["tau_v"] ** 2   # ~ T_p / tau_v^2
    se = _check(res, p, 0, 0, exact)
    assert se < 0.02 * exact                      # the test has the power to see a 10 % error
    assert res.D_standard_error.shape == (4, 3, 3)


def test_cross_correlated_pair_has_the_known_D_xy_and_D_yy(ou_run):
    res, p = ou_run
    Ip = _trapezoid_of_ar1(p["Tp"], p["dt"], p["cutoff"])
    Iq = _trapezoid_of_ar1(p["Tq"], p["dt"], p["cutoff"])
    tv2 = p["tau_v"] ** 2
    _check(res, p, 0, 1, p["c"] * Ip / tv2)
    _check(res, p, 1, 1, (p["c"] ** 2 * Ip + p["s"] ** 2 * Iq) / tv2)


def test_delayed_pair_is_symmetrised(ou_run):
    # u_z(t) = u_x(t - L): R_xz(t) = R_p(t + L), R_zx(t) = R_p(|t - L|). The one-sided integrals
    # differ, their mean is (1/2) int_{-cutoff}^{cutoff} R_p(t + L) dt, and D_xz is that mean.
    res, p = ou_run
    L, dt, T, C = p["lag"], p["dt"], p["Tp"], p["cutoff"]
    I_xz = _trapezoid_of_ar1(T, dt, C, shift=L)
    I_zx = _trapezoid_of_ar1(T, dt, C, shift=-L)
    _check(res, p, 0, 2, 0.5 * (I_xz + I_zx) / p["tau_v"] ** 2)
    one_sided = res.integral.mean(axis=0)
    assert one_sided[0, 2] < one_sided[2, 0]          # R_xz(t) = R_p(t + L) decays from t = 0
    assert one_sided[2, 0] - one_sided[0, 2] == pytest.approx(I_zx - I_xz, rel=0.1)
    assert np.array_equal(res.D, np.swapaxes(res.D, 1, 2))


def test_integral_time_of_ou_and_undefined_where_variance_vanishes():
    rng = np.random.default_rng(3)
    n, dt, T = 2 ** 15, 0.5, 4.0
    u = np.zeros((n, 2, 3))
    u[:, 1, 0] = _ar1(n, T, dt, rng)
    u[:, 1, 1] = rng.standard_normal(n)
    res = diffusion_from_signals(u, dt, 1.0, cutoff=40.0)
    assert np.all(res.D[0] == 0.0)                     # a wall point: zero signal, zero D, no NaN
    assert not res.integral_time_defined[0].any() and np.all(np.isnan(res.integral_time[0]))
    # integral time of one record of length 4096 T: relative s.e. ~ sqrt(4 cutoff / T_total) ~ 10 %
    assert res.integral_time[1, 0, 0] == pytest.approx(T, rel=0.2)
    assert np.all(np.isfinite(res.D))


@pytest.mark.parametrize("args, kwargs, match", [
    ((np.zeros((10, 2, 3)), 1.0, 1.0), {"cutoff": 20.0}, "cutoff"),
    ((np.zeros((10, 2, 3)), 0.0, 1.0), {"cutoff": 2.0}, "dt"),
    ((np.zeros((10, 2, 3)), 1.0, -1.0), {"cutoff": 2.0}, "tau_v"),
    ((np.zeros((10, 3)), 1.0, 1.0), {"cutoff": 2.0}, "shape"),
    ((np.full((10, 2, 3), np.nan), 1.0, 1.0), {"cutoff": 2.0}, "finite"),
    (([np.zeros((10, 2, 3)), np.zeros((10, 3, 3))], 1.0, 1.0), {"cutoff": 2.0}, r"u\[1\]"),
    (([], 1.0, 1.0), {"cutoff": 2.0}, "non-empty"),
])
def test_bad_input_raises_naming_the_argument(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        diffusion_from_signals(*args, **kwargs)


def test_result_arrays_are_read_only():
    res = diffusion_from_signals(np.random.default_rng(4).standard_normal((32, 1, 2)), 1.0, 1.0, cutoff=4.0)
    with pytest.raises(ValueError):
        res.D[0, 0, 0] = 1.0
