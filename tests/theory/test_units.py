"""Units against Table 1 and against the Stokes law in SI units."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ffs import theory

T1, R1 = theory.load_table("table1"), theory.table_rounding("table1")
DIAM = 2 * theory.RE_TAU / T1["channel_over_d"]  # d = 2 delta / (2 delta / d), 2 delta = 105.4


def test_relaxation_time_reproduces_table1():
    tau = theory.relaxation_time(T1["rho_p"], DIAM)
    # With 2 delta = 105.4 the printed tau_v is 0.15-0.26 % higher in every run: more than the
    # rounding of 2 delta/d (0.13 % in tau for 76.6, 0.01 % for 103.97). It matches 2 delta = 105.5
    # instead (docs/theory.md); the assertion is the observed 0.3 % band.
    np.testing.assert_allclose(tau, T1["tau_v"], rtol=3e-3)
    assert np.all(T1["tau_v"] > tau)
    tau_55 = theory.relaxation_time(T1["rho_p"], 105.5 / T1["channel_over_d"])
    lo, hi = theory.rounding_interval(lambda r, c: theory.relaxation_time(r, 105.5 / c),
                                      {"r": T1["rho_p"], "c": T1["channel_over_d"]},
                                      {"c": R1["channel_over_d"]})
    assert np.all((T1["tau_v"] + R1["tau_v"] >= lo) & (T1["tau_v"] - R1["tau_v"] <= hi)), tau_55


def test_tau_over_rho_is_constant_within_each_regime_to_rounding():
    """tau_v / rho_p = d^2 / (18 rho_f) at fixed d: the ratio's printed-rounding intervals overlap."""
    for regime in "abc":
        sel = T1["regime"] == regime
        lo = (T1["tau_v"][sel] - R1["tau_v"][sel]) / T1["rho_p"][sel]
        hi = (T1["tau_v"][sel] + R1["tau_v"][sel]) / T1["rho_p"][sel]
        assert lo.max() <= hi.min(), regime


def test_volume_fraction_reproduces_table1():
    lx, ly, lz = theory.paper_box()
    phi = theory.volume_fraction(T1["n_particles"], DIAM, lx, ly, lz)
    lo, hi = theory.rounding_interval(lambda c: theory.volume_fraction(T1["n_particles"], 105.4 / c, lx, ly, lz),
                                      {"c": T1["channel_over_d"]}, {"c": R1["channel_over_d"]})
    assert np.all((T1["phi"] + R1["phi"] >= lo) & (T1["phi"] - R1["phi"] <= hi)), phi
    # phi depends on the box only through (2 delta / d): the same with delta = 52.75
    np.testing.assert_allclose(theory.volume_fraction(T1["n_particles"], 105.5 / T1["channel_over_d"],
                                                      *theory.paper_box(52.75)), phi, rtol=1e-13)
    # number density back from phi: the count per box volume
    n = theory.number_density(phi, DIAM)
    np.testing.assert_allclose(n * lx * ly * lz, T1["n_particles"], rtol=1e-13)


def test_one_integral_time_reproduces_every_printed_stokes_number():
    """St = tau_v / tau_f with a single tau_f = 54.105 reproduces all 15 printed St to rounding."""
    have = ~np.isnan(T1["stokes_tau_v_over_tau_f"])
    lo, hi = theory.rounding_interval(lambda t: theory.stokes_number(t, 54.105),
                                      {"t": T1["tau_v"][have]}, {"t": R1["tau_v"][have]})
    St, half = T1["stokes_tau_v_over_tau_f"][have], R1["stokes_tau_v_over_tau_f"][have]
    assert np.all((St + half >= lo) & (St - half <= hi))
    # and no single tau_f outside [54.10, 54.11] does (the intersection of the row intervals)
    for tau_f in (54.0, 54.2):
        St_off = theory.stokes_number(T1["tau_v"][have], tau_f)
        assert np.any(np.abs(St_off - St) > half + R1["tau_v"][have] / tau_f)


def test_wall_units_against_stokes_law_in_si():
    """tau_v from SI (rho_p d_p^2 / (18 mu)) converted to wall units equals the wall-unit formula."""
    nu, u_star = 1.5e-5, 0.39  # air; u* for which d_p = 39 um is about 1 wall unit (runs 6-9)
    d_m = 39e-6
    d_plus = theory.diameter_to_wall(d_m, nu, u_star)
    t_si = theory.relaxation_time_si(4000.0, d_m, nu)
    np.testing.assert_allclose(theory.time_to_wall(t_si, nu, u_star), theory.relaxation_time(4000.0, d_plus), rtol=1e-14)
    # the channel 2 delta = 105.4 wall units is then about 4 mm (section 4: "about 4 mm")
    assert 3.5e-3 < float(theory.length_from_wall(105.4, nu, u_star)) < 4.5e-3
    # a velocity: the wall speed 14.2 u*
    assert float(theory.velocity_from_wall(14.2, u_star)) == pytest.approx(14.2 * 0.39, rel=1e-15)


@settings(max_examples=40, deadline=None)
@given(x=st.floats(-1e3, 1e3), nu=st.floats(1e-7, 1e-3), u=st.floats(1e-3, 10.0))
def test_conversions_round_trip(x, nu, u):
    assert float(theory.length_from_wall(theory.length_to_wall(x, nu, u), nu, u)) == pytest.approx(x, rel=1e-13, abs=1e-300)
    assert float(theory.time_from_wall(theory.time_to_wall(x, nu, u), nu, u)) == pytest.approx(x, rel=1e-13, abs=1e-300)
    assert float(theory.velocity_from_wall(theory.velocity_to_wall(x, u), u)) == pytest.approx(x, rel=1e-13, abs=1e-300)
    # dimensions: (length / time) in wall units is a velocity in wall units
    L, t = theory.viscous_length(nu, u), theory.viscous_time(nu, u)
    assert L / t == pytest.approx(u, rel=1e-13)


def test_bad_inputs_name_the_argument():
    with pytest.raises(ValueError, match="rho_p"):
        theory.relaxation_time(-1.0, 1.0)
    with pytest.raises(ValueError, match="d must be > 0"):
        theory.relaxation_time(1000.0, 0.0)
    with pytest.raises(ValueError, match="u_star"):
        theory.length_to_wall(1.0, 1e-5, 0.0)
    with pytest.raises(ValueError, match="lz"):
        theory.volume_fraction(10, 1.0, 1.0, 1.0, -1.0)
    with pytest.raises(ValueError, match="tau_f"):
        theory.stokes_number(100.0, 0.0)
    with pytest.raises(ValueError, match="length_m"):
        theory.length_to_wall(np.nan, 1e-5, 0.3)
