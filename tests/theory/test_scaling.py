"""Tables 2-3 recomputed from their printed inputs, the fig. 22 law, and the F factor of eq. (4.1).

"To the printed rounding" means: every input may be off by half a unit of its last printed
digit (theory.table_rounding), which gives an interval for each derived value
(theory.rounding_interval, exact for these monotonic power laws); the printed derived value,
itself +- half a unit of its last digit, must overlap that interval.
"""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from ffs import theory

T1, R1 = theory.load_table("table1"), theory.table_rounding("table1")
T2, R2 = theory.load_table("table2"), theory.table_rounding("table2")
T3, R3 = theory.load_table("table3"), theory.table_rounding("table3")
PHI, RPHI = T1["phi"][:5], R1["phi"][:5]  # runs 1-5, the rows of Tables 2-3
# Run 3 (row index 2): the printed (gamma d)^2 = 1.71e-3 is 1.2 % below (St_gamma d / tau_v)^2 =
# 1.731e-3 from the printed St_gamma = 10.79 and tau_v = 357.1, far outside the rounding; the
# columns printed after it were computed from 1.71e-3 (test_downstream_columns_use_printed_gamma_d).
RUN3 = 2


def _check(table, rounding, fun, inputs, half_units, column, exempt=()):
    lo, hi = theory.rounding_interval(fun, inputs, half_units)
    printed, half = table[column], rounding[column]
    ok = (printed + half >= lo) & (printed - half <= hi)
    for i in exempt:
        ok[i] = True
        assert abs(fun(**inputs)[i] / printed[i] - 1) < 0.017, (column, i)  # the documented 1.2-1.6 %
    assert ok.all(), (column, np.flatnonzero(~ok), fun(**inputs), printed)


@pytest.mark.parametrize("column,exempt", [
    ("tau_Dyy_St_gamma_sq", ()), ("gamma_d_sq", (RUN3,)), ("phi_gamma_d_sq_St_gamma_cubed", (RUN3,))])
def test_table2_derived_columns_to_printed_rounding(column, exempt):
    names = ("d", "tau_v", "St_gamma", "tau_Dxx", "tau_Dyy")
    inputs = {k: T2[k] for k in names} | {"phi": PHI}
    half = {k: R2[k] for k in names} | {"phi": RPHI}
    _check(T2, R2, lambda **kw: theory.streamwise_sources(**kw)[column], inputs, half, column, exempt)


@pytest.mark.parametrize("column,exempt", [
    ("gamma_d_sq", (RUN3,)), ("phi_gamma_d_sq_St_gamma", (RUN3,)), ("phi_sqrtTxx_tau_over_d_Txx", ())])
def test_table3_derived_columns_to_printed_rounding(column, exempt):
    names = ("d", "tau_v", "St_gamma", "tau_Dyy", "T_xx")
    inputs = {k: T3[k] for k in names} | {"phi": PHI}
    half = {k: R3[k] for k in names} | {"phi": RPHI}
    _check(T3, R3, lambda **kw: theory.crossstream_sources(**kw)[column], inputs, half, column, exempt)


def test_downstream_columns_use_printed_gamma_d():
    """phi (gamma d)^2 St^3 and phi (gamma d)^2 St from the printed (gamma d)^2: all five rows."""
    for table, rnd, column, power in ((T2, R2, "phi_gamma_d_sq_St_gamma_cubed", 3), (T3, R3, "phi_gamma_d_sq_St_gamma", 1)):
        lo, hi = theory.rounding_interval(lambda p, g, s: p * g * s ** power,
                                          {"p": PHI, "g": table["gamma_d_sq"], "s": table["St_gamma"]},
                                          {"p": RPHI, "g": rnd["gamma_d_sq"], "s": rnd["St_gamma"]})
        assert np.all((table[column] + rnd[column] >= lo) & (table[column] - rnd[column] <= hi)), column


def test_tables_2_and_3_share_inputs_and_cite_their_source():
    for k in ("d", "tau_v", "St_gamma", "tau_Dyy", "gamma_d_sq"):
        np.testing.assert_array_equal(T2[k], T3[k])
    np.testing.assert_array_equal(T2["tau_v"], T1["tau_v"][:5])
    for name, cite in (("table1", "Table 1"), ("table2", "Table 2"), ("table3", "Table 3"), ("table4", "Table 4")):
        assert any(cite in c for c in theory.table_comments(name)), name
    assert theory.table_rounding("table2")["gamma_d_sq"][0] == pytest.approx(0.5e-5)
    assert np.isnan(T1["tau_c_pp"][4])  # run 5: not printed


def test_eps_and_radial_mean_square_columns_match_section_5():
    """Table 3's extra keys against theory.collision_parameter with n = 6 phi / (pi d^3)."""
    s = theory.crossstream_sources(T3["d"], PHI, T3["tau_v"], T3["St_gamma"], T3["tau_Dyy"], T3["T_xx"])
    n = theory.number_density(PHI, T3["d"])
    eps = theory.collision_parameter(T3["tau_v"], n, T3["d"], T3["T_xx"])
    np.testing.assert_allclose(s["eps"], eps, rtol=1e-13)
    np.testing.assert_allclose(s["radial_mean_square"], theory.radial_mean_square(T3["T_xx"], eps), rtol=1e-13)
    # small-eps <v_r^2> = eps T / 3 is (4 / sqrt(pi)) times the scaling column (c)
    np.testing.assert_allclose(theory.radial_mean_square_small_eps(T3["T_xx"], eps),
                               4 / np.sqrt(np.pi) * s["phi_sqrtTxx_tau_over_d_Txx"], rtol=1e-13)


def test_fig22_law_and_collisionless_shear_comparison():
    """The fig. 22 fit against theory.shear_temperature: same D_xx term, smaller St^2 coefficient."""
    tau = 300.0
    St = np.array([8.0, 10.0, 12.0])
    txx, tyy = 0.5, 0.1
    fit = theory.fig22_streamwise_temperature(txx, tyy, St)
    D = np.diag([txx, tyy, 0.02]) / tau
    sheared = np.array([theory.shear_temperature(tau, D, s / tau)[0, 0] for s in St])
    # collisionless, D_xy = 0: T_xx = tau D_xx + (St^2 / 2) tau D_yy (Lyapunov-checked in test_ou.py)
    np.testing.assert_allclose(sheared, txx + 0.5 * St ** 2 * tyy, rtol=1e-12)
    # the fit's slope in St^2 is 0.12 tau D_yy, the collisionless one 0.5 tau D_yy
    slope_fit = np.diff(fit) / np.diff(St ** 2)
    slope_free = np.diff(sheared) / np.diff(St ** 2)
    np.testing.assert_allclose(slope_fit / slope_free, 0.24, rtol=1e-12)
    # at St = 0 the fit keeps an intercept 14 tau D_yy (the high-St branch of fig. 21)
    assert float(theory.fig22_streamwise_temperature(txx, tyy, 0.0)) == pytest.approx(txx + 14 * tyy)


def test_f_factor_against_quadrature_and_second_order_convergence():
    mt = lambda y: 1.0 + 0.5 * np.sin(np.pi * y / 2) + 0.1 * y  # smooth profiles on [0, 2 delta], delta = 1
    m0 = lambda y: 0.6 + 0.3 * np.sin(np.pi * y / 2)
    num = integrate.quad(lambda y: (mt(y) - m0(y)) ** 2, 0, 2, epsabs=1e-14)[0]
    den = integrate.quad(lambda y: mt(y) ** 2, 0, 2, epsabs=1e-14)[0]
    exact = np.sqrt(num / den)
    errs = []
    for m in (41, 81, 161):
        y = np.linspace(0, 2, m)
        errs.append(abs(float(theory.f_factor(y, mt(y), m0(y))) - exact))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    np.testing.assert_allclose(order, 2.0, atol=0.05)  # trapezoid rule
    # three components at once along the last axis, broadcast against a shared laminar profile
    y = np.linspace(0, 2, 161)
    F = theory.f_factor(y, np.stack([mt(y), 2 * mt(y), mt(y)]), m0(y))
    num2 = integrate.quad(lambda y: (2 * mt(y) - m0(y)) ** 2, 0, 2, epsabs=1e-14)[0]
    assert F.shape == (3,) and F[0] == F[2]
    assert F[0] == pytest.approx(exact, abs=2 * errs[-1])
    assert F[1] == pytest.approx(np.sqrt(num2 / (4 * den)), rel=1e-4)  # trapezoid error ~ (2/160)^2


@settings(max_examples=30, deadline=None)
@given(a=st.floats(0.01, 100.0), b=st.floats(0.0, 100.0), m=st.integers(2, 30))
def test_f_factor_of_uniform_profiles_is_relative_change(a, b, m):
    y = np.sort(np.random.default_rng(m).uniform(0, 2, m)) + np.arange(m) * 1e-3
    assert float(theory.f_factor(y, np.full(m, a), np.full(m, b))) == pytest.approx(abs(a - b) / a, rel=1e-12)


def test_sources_broadcast_like_ufuncs():
    St = np.array([[8.0], [10.0], [12.0]])
    tau = np.array([200.0, 300.0, 400.0, 500.0])
    s2 = theory.streamwise_sources(1.4, 1e-4, tau, St, 0.5, 0.1)
    s3 = theory.crossstream_sources(1.4, 1e-4, tau, St, 0.1, 3.0)
    for s in (s2, s3):
        assert all(v.shape == (3, 4) for v in s.values())
    assert s2["gamma_d_sq"][2, 1] == pytest.approx((12.0 / 300.0 * 1.4) ** 2, rel=1e-15)
    assert s3["phi_sqrtTxx_tau_over_d_Txx"][0, 3] == pytest.approx(1e-4 * 3.0 ** 1.5 * 500.0 / 1.4, rel=1e-15)


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="phi"):
        theory.streamwise_sources(1.0, -1e-4, 100.0, 5.0, 0.1, 0.1)
    with pytest.raises(ValueError, match="tau_v"):
        theory.crossstream_sources(1.0, 1e-4, 0.0, 5.0, 0.1, 1.0)
    with pytest.raises(ValueError, match="T_xx"):
        theory.crossstream_sources(1.0, 1e-4, 100.0, 5.0, 0.1, -1.0)
    with pytest.raises(ValueError, match="increasing"):
        theory.f_factor([0.0, 0.0, 1.0], [1, 1, 1], [1, 1, 1])
    with pytest.raises(ValueError, match="m2_laminar must have length"):
        theory.f_factor([0.0, 1.0, 2.0], [1, 1, 1], [1, 1])
    with pytest.raises(ValueError, match="denominator"):
        theory.f_factor([0.0, 1.0], [0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="name must be one of"):
        theory.load_table("table9")
