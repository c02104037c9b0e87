"""The kick of eqs. (2.9)-(2.11) and the flow-table kernel, against NumPy twins and theory/."""
import numpy as np
import pytest
from numba import njit
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

import naive
from ffs import theory
from ffs.particles._kernels.flowkernel import _eval_flow, make_lut
from ffs.particles._kernels.kicks import _chol3_psd, _initial_velocities, _kick_steps_serial, kick_words, scheme_constants
from ffs.particles._kernels.rng import STREAM_VELOCITY
from ffs.flow.profiles import as_flow


@njit
def _eval_flow_many(knots, coef, lut, inv, ys):
    """(M, 7) values of the engine's flow look-up (_eval_flow) at the positions ``ys``."""
    out = np.empty((ys.shape[0], 7))
    for m in range(ys.shape[0]):
        v = _eval_flow(knots, coef, lut, inv, ys[m])
        for c in range(7):
            out[m, c] = v[c]
    return out


def _lower(l):
    l00, l10, l11, l20, l21, l22 = l
    return np.array([[l00, 0, 0], [l10, l11, 0], [l20, l21, l22]])


def _sym(v):
    dxx, dyy, dzz, dxy, dxz, dyz = v
    return np.array([[dxx, dxy, dxz], [dxy, dyy, dyz], [dxz, dyz, dzz]])


def _sym6(D):
    return D[0, 0], D[1, 1], D[2, 2], D[0, 1], D[0, 2], D[1, 2]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=9, max_size=9), st.integers(1, 3))
def test_psd_factor_reproduces_D_for_any_rank(entries, rank):
    """L L^T = D for random PSD D of rank 1, 2, 3 (zero pivots -> zero columns, no NaN)."""
    A = np.array(entries).reshape(3, 3)[:, :rank]
    D = A @ A.T
    L = _lower(_chol3_psd(*_sym6(D)))
    assert np.all(np.isfinite(L))
    scale = max(np.abs(D).max(), 1e-300)
    # Pivots below 1e-12 of the scale S are clamped to zero, which loses at most
    # sqrt(1e-12) S. A pivot p kept just above it carries the rounding of its cancellation,
    # about eps S, into the next column divided by p: up to eps S / 1e-12 ~ 2e-4 S in the
    # worst case (hypothesis found 2.1e-6 S, with p = 1.6e-10 S). Well-conditioned D are
    # reproduced to rounding.
    if np.linalg.eigvalsh(D)[0] >= 1e-6 * scale:
        np.testing.assert_allclose(L @ L.T, D, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(L @ L.T, D, rtol=0, atol=2.5e-4 * scale)


@pytest.mark.parametrize("D", [
    np.diag([0.0, 2.0, 3.0]),                           # D_xx = 0 (fig. 21)
    np.diag([1.5, 0.0, 0.0]),                           # D_yy = D_zz = 0 (section 5)
    np.zeros((3, 3)),
    np.array([[4.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),   # singular xy block
])
def test_psd_factor_special_cases(D):
    L = _lower(_chol3_psd(*_sym6(D)))
    assert np.all(np.isfinite(L))
    np.testing.assert_allclose(L @ L.T, D, atol=1e-12)


def test_factor_of_paper_tensor_is_eq_2_11():
    """For D_xz = D_yz = 0 the factor is the force of eq. (2.11) times sqrt(dt/2)."""
    dxx, dyy, dzz, dxy = np.array([210.34, 4.46, 31.51, -17.40]) / 50.0 ** 2
    l00, l10, l11, l20, l21, l22 = _chol3_psd(dxx, dyy, dzz, dxy, 0.0, 0.0)
    rho = dxy / np.sqrt(dxx * dyy)
    np.testing.assert_allclose([l00, l10, l11, l22],
                               [np.sqrt(dxx), np.sqrt(dyy) * rho, np.sqrt(dyy) * np.sqrt(1 - rho ** 2),
                                np.sqrt(dzz)], rtol=1e-14)
    assert l20 == 0.0 and l21 == 0.0


@pytest.mark.parametrize("h, tau", [(1.0, 5.0), (0.1, 100.0), (30.0, 10.0)])
def test_exact_scheme_noise_is_ou_step_covariance(h, tau):
    """c_noise^2 D = theory.ou_step_covariance(h, tau_v, D) and c_decay = exp(-h/tau_v)."""
    D = _sym((1.0, 0.3, 0.5, -0.2, 0.1, 0.05))
    c_decay, c_noise = scheme_constants("exact", h, tau)
    np.testing.assert_allclose(c_noise ** 2 * D, theory.ou_step_covariance(h, tau, D), rtol=1e-12)
    np.testing.assert_allclose(c_decay, theory.propagator(h, tau, 1)[0, 0], rtol=1e-14)


def test_euler_scheme_is_eq_2_10():
    c_decay, c_noise = scheme_constants("euler", 0.5, 4.0)
    assert c_decay == 1 - 0.5 / 4.0 and c_noise == np.sqrt(2 * 0.5)
    with pytest.raises(ValueError, match="scheme"):
        scheme_constants("rk4", 0.5, 4.0)


def _tables(ly=10.0, seed=0):
    """Cubic-spline tables of a smooth y-dependent flow with D positive definite everywhere,
    read-only as Flow.tables() gives them (the kernels then compile as for a run)."""
    y = np.linspace(0.0, ly, 9)
    U = 0.3 * (y - ly / 2) + 0.1 * np.sin(y)
    D = np.stack([1.0 + 0.2 * np.cos(y), 0.5 + 0.1 * y / ly, 0.7 + 0 * y,
                  -0.2 + 0.05 * np.sin(y), 0.1 + 0 * y, 0.05 * y / ly], axis=-1)
    cs = CubicSpline(y, np.column_stack([U, D]), axis=0)
    coef = np.ascontiguousarray(np.transpose(cs.c[::-1], (1, 2, 0)))   # (K-1, 7, 4), ascending
    y.flags.writeable = coef.flags.writeable = False
    return y, coef, cs


def test_flow_kernel_matches_twin_and_scipy():
    knots, coef, cs = _tables()
    ys = np.concatenate([[0.0, 1.25, 5.0, 10.0], knots, np.random.default_rng(0).uniform(0, 10, 200)])
    got = _eval_flow_many(knots, coef, *make_lut(knots), ys)
    np.testing.assert_allclose(got, naive.eval_flow(knots, coef, ys), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(got, cs(ys), rtol=1e-12, atol=1e-13)
    flow = as_flow((knots, coef))
    U, D = flow.mean_velocity(ys), flow.diffusion(ys)
    np.testing.assert_allclose(U, cs(ys)[:, 0], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(D[:, 0, 1], cs(ys)[:, 4], rtol=1e-12)
    np.testing.assert_array_equal(D, np.swapaxes(D, 1, 2))


def _kernel_and_twin(knots, coef, scheme, n, seed):
    """One kick (dt = 0.7, tau_v = 3) of n random particles by the kernel and by the twin:
    (kernel, twin, pos, vel, c_decay)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 10, size=(n, 3))
    vel = rng.normal(size=(n, 3))
    c_decay, c_noise = scheme_constants(scheme, 0.7, 3.0)
    want = naive.kick(pos, vel, knots, coef, c_decay, c_noise, 11, 5)
    got = vel.copy()
    _kick_steps_serial(pos, got, knots, coef, *make_lut(knots), c_decay, c_noise, 11, 5, 1, np.arange(n), kick_words(1))
    return got, want, pos, vel, c_decay


def test_initial_velocities_match_twin():
    """U(y) e_x + sqrt(tau_v) L(y) zeta of eqs. (2.7)-(2.8), zeta the first three of the twin's
    _gauss4 for (seed, i, step 0, stream 1), L the twin's outer-product factor of D(y)."""
    knots, coef, _ = _tables()
    pos = np.random.default_rng(4).uniform(0, 10, size=(30, 3))
    tau_v, seed = 3.0, 17
    got = _initial_velocities(pos, knots, coef, *make_lut(knots), np.sqrt(tau_v), seed)
    vals = naive.eval_flow(knots, coef, pos[:, 1])
    for i in range(len(pos)):
        u, dxx, dyy, dzz, dxy, dxz, dyz = vals[i]
        L = naive.psd_lower_factor(np.array([[dxx, dxy, dxz], [dxy, dyy, dyz], [dxz, dyz, dzz]]))
        want = np.array([u, 0.0, 0.0]) + np.sqrt(tau_v) * (L @ np.array(naive.gauss4(seed, i, 0, STREAM_VELOCITY)[:3]))
        # the same normals; L and the products in another order: round-off of a few ulps
        np.testing.assert_allclose(got[i], want, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("scheme", ["exact", "euler"])
def test_kick_kernel_matches_twin(scheme):
    knots, coef, _ = _tables()
    got, want, *_ = _kernel_and_twin(knots, coef, scheme, 20, 2)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)


_A = np.array([1.2, -0.7, 0.4])
_PAPER = dict(zip(("xx", "yy", "zz", "xy"), np.array([210.34, 4.46, 31.51, -17.40]) / 50.0 ** 2))


@pytest.mark.parametrize("scheme", ["exact", "euler"])
@pytest.mark.parametrize("D", [
    _PAPER,                                                     # section 3.1, fig. 3
    dict(xx=0.0, yy=0.5, zz=0.3, yz=0.1),                       # D_xx = 0 (fig. 21)
    dict(xx=0.8),                                               # D_yy = D_zz = 0 (section 5)
    dict(zip(("xx", "yy", "zz", "xy", "xz", "yz"), np.outer(_A, _A)[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]])),
], ids=["paper", "Dxx0", "Dyy0Dzz0", "rank1"])
def test_kick_kernel_matches_twin_for_singular_D(D, scheme):
    """Uniform flows (Flow.uniform, with shear) whose D is PSD and possibly singular: the
    kernel equals the twin (its own outer-product factor) to round-off, with no NaN."""
    from ffs.flow.profiles import Flow
    knots, coef = Flow.uniform(10.0, shear_rate=0.3, D=D).tables()
    Dm = _sym([D.get(k, 0.0) for k in ("xx", "yy", "zz", "xy", "xz", "yz")])
    # the twin's factor itself: lower triangular, L L^T = D = the eigen factor's product
    L = naive.psd_lower_factor(Dm)
    E = naive.psd_factor(Dm)
    assert np.all(np.triu(L, 1) == 0)
    np.testing.assert_allclose(L @ L.T, Dm, rtol=0, atol=1e-14)
    np.testing.assert_allclose(L @ L.T, E @ E.T, rtol=0, atol=1e-14)
    got, want, pos, vel, c_decay = _kernel_and_twin(knots, coef, scheme, 30, 3)
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)
    # components with zero diffusion only decay toward the mean (closed form, no noise)
    U = 0.3 * (pos[:, 1] - 5.0)
    mean = np.column_stack([U + c_decay * (vel[:, 0] - U), c_decay * vel[:, 1:]])
    quiet = np.diag(Dm) == 0
    np.testing.assert_allclose(got[:, quiet], mean[:, quiet], rtol=1e-14, atol=1e-14)
