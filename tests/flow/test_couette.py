"""The embedded Couette flow model (ffs.flow.couette) against closed forms, an independent
quadrature, symmetry and the numbers printed in the paper's Tables 1, 2 and 4."""
import importlib.util
import pathlib

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson
from scipy.interpolate import CubicSpline

from ffs.flow.couette import (DEFAULT_MODEL, DELTA, LX, LY, LZ, WALL_SPEED, CouetteModel, chebyshev_grid,
                               couette_profile)

ROOT = pathlib.Path(__file__).resolve().parents[2]

# Printed rows (Goswami & Kumaran 2010, part 2), copied here so the test does not read the paper.
# Table 2, runs 1-5: tau_v, tau_v*D_xx, tau_v*D_yy
TABLE2 = np.array([[223.2, 0.85, 0.12], [267.8, 0.71, 0.10], [357.1, 0.53, 0.08],
                   [446.4, 0.43, 0.06], [535.7, 0.35, 0.05]])
# Table 4, runs 10-16: tau_v, tau_v*(D_xx + D_yy + D_zz)/3, tau_v*D_xy
TABLE4 = np.array([[509.3, 0.164, -0.093], [679.0, 0.123, -0.070], [848.8, 0.098, -0.056],
                   [1018.5, 0.082, -0.047], [1358.0, 0.061, -0.035], [1697.5, 0.047, -0.027],
                   [2037.0, 0.041, -0.023]])
# Table 1: tau_v and St = tau_v / tau_f (runs 1-4, 6-16)
TABLE1 = np.array([[223.2, 4.1], [267.8, 4.9], [357.1, 6.6], [446.4, 8.2], [193.9, 3.6], [242.4, 4.5],
                   [290.8, 5.4], [339.3, 6.3], [509.3, 9.4], [679.0, 12.6], [848.8, 15.7], [1018.5, 18.8],
                   [1358.0, 25.1], [1697.5, 31.4], [2037.0, 37.6]])


@pytest.fixture(scope="module")
def grid():
    return couette_profile(223.2)


@pytest.fixture(scope="module")
def fine():
    return couette_profile(1.0, y=np.linspace(0.0, LY, 4001))


def test_constants_are_the_papers_box():
    assert LY == pytest.approx(105.4, abs=1e-12)
    assert LX == pytest.approx(10 * np.pi * 52.7) and LZ == pytest.approx(4 * np.pi * 52.7)
    assert WALL_SPEED == 14.2 and DELTA == 52.7


def test_total_stress_balance_holds_to_round_off(grid, fine):
    # dU+/dy+ - <u'v'>+ = 1 across the gap (no pressure gradient), exactly by construction
    for p in (grid, fine):
        assert np.max(np.abs(p["dU_dy"] - p["uv"] - 1.0)) < 4e-16


def test_wall_velocities_and_antisymmetry(grid):
    U = grid["U"]
    assert U[0] == pytest.approx(-WALL_SPEED, abs=1e-11)
    assert U[-1] == pytest.approx(WALL_SPEED, abs=1e-11)
    assert grid["y"] == pytest.approx(LY - grid["y"][::-1], abs=1e-12)
    assert np.max(np.abs(U + U[::-1])) < 1e-12
    assert abs(U[64]) < 1e-14
    assert np.all(np.diff(U) > 0)


def test_mean_velocity_matches_independent_quadrature(fine):
    # U from the module's Gauss-Legendre panels against Simpson's rule on a uniform fine grid
    y = fine["y"]
    U_simpson = -WALL_SPEED + cumulative_simpson(fine["dU_dy"], x=y, initial=0.0)
    assert np.max(np.abs(U_simpson - fine["U"])) < 1e-7     # Simpson error at h = 0.026


def test_D_is_even_about_the_centre(grid):
    for k in ("D_xx", "D_yy", "D_zz", "D_xy", "Theta_xx", "Theta_xy"):
        a = grid[k]
        assert np.max(np.abs(a - a[::-1])) <= 1e-12 * np.max(np.abs(a)), k


def test_centre_values_reproduce_the_papers_tables(grid):
    c = 64                                           # the centre y = delta (odd grid)
    assert grid["y"][c] == DELTA
    # The printed inputs have 2-3 significant figures: the products tau_v * (tau_v D) scatter by
    # up to 2.5 % between rows (4 % for one Table-4 row). Tolerance: 3 % of the row mean.
    Kxx = np.mean(TABLE2[:, 0] * TABLE2[:, 1])        # 189.7
    Kyy = np.mean(TABLE2[:, 0] * TABLE2[:, 2])        # 27.2
    trace3 = np.median(TABLE4[:, 0] * TABLE4[:, 1])   # 83.5 (the median drops the 4 % row)
    Kxy = np.mean(TABLE4[:, 0] * TABLE4[:, 2])        # -47.2
    tau_f = np.mean(TABLE1[:, 0] / TABLE1[:, 1])      # 54.2
    assert grid["K_xx"][c] == pytest.approx(Kxx, rel=0.03)
    assert grid["K_yy"][c] == pytest.approx(Kyy, rel=0.03)
    assert grid["K_xy"][c] == pytest.approx(Kxy, rel=0.03)
    assert (grid["K_xx"][c] + grid["K_yy"][c] + grid["K_zz"][c]) / 3 == pytest.approx(trace3, rel=0.03)
    assert grid["Theta_xx"][c] == pytest.approx(tau_f, rel=0.03)
    # and D = K / tau_v^2 (eq. 3.1) at the tau_v the profile was built for
    assert grid["D_xx"][c] * 223.2 == pytest.approx(0.85, rel=0.03)


def test_streamwise_integral_time_is_the_largest_at_the_centre(grid):
    # section 4.1: the streamwise integral time exceeds the wall-normal and spanwise ones
    c = 64
    assert grid["Theta_xx"][c] > grid["Theta_yy"][c] and grid["Theta_xx"][c] > grid["Theta_zz"][c]


def test_force_distribution_shapes_stated_in_the_text(fine):
    # section 4.1: the wall-normal forcing is strongest at the centre (particles migrate to the
    # walls); section 4.3: the streamwise forcing is larger near the walls than at the centre.
    y, Dyy, Dxx = fine["y"], fine["D_yy"], fine["D_xx"]
    centre = np.argmin(np.abs(y - DELTA))
    assert np.argmax(Dyy) == centre
    near = y < 0.5 * DELTA
    assert Dxx[near].max() > 1.3 * Dxx[centre]


def test_positive_semidefinite_at_every_y(fine):
    D = np.zeros((fine["y"].size, 3, 3))
    for i, j, k in ((0, 0, "xx"), (1, 1, "yy"), (2, 2, "zz"), (0, 1, "xy"), (1, 0, "xy")):
        D[:, i, j] = fine[f"K_{k}"]
    w = np.linalg.eigvalsh(D)
    assert np.all(w[:, 0] >= -1e-12 * np.abs(D).max())
    assert np.all(fine["K_xy"] ** 2 <= fine["K_xx"] * fine["K_yy"])


def test_cubic_spline_of_the_grid_is_accurate_and_stays_psd(grid, fine):
    # the engine interpolates the 129-point profile by cubic splines (not-a-knot)
    y = fine["y"]
    s = {k: CubicSpline(grid["y"], grid[k] * 223.2 ** 2 if k.startswith("D_") else grid[k])(y)
         for k in ("U", "D_xx", "D_yy", "D_zz", "D_xy")}
    for k in ("D_xx", "D_yy", "D_zz", "D_xy"):
        ref = fine["K_" + k[2:]]
        assert np.max(np.abs(s[k] - ref)) < 1e-5 * np.max(np.abs(ref)), k
    assert np.max(np.abs(s["U"] - fine["U"])) < 1e-5
    assert np.all(s["D_xy"] ** 2 <= s["D_xx"] * s["D_yy"] + 1e-14)


@pytest.mark.parametrize("key, power", [("uu", 2), ("vv", 4), ("ww", 2), ("uv", 3), ("K_xx", 2),
                                        ("K_yy", 4), ("K_zz", 2), ("K_xy", 3)])
def test_no_slip_wall_asymptotics(key, power):
    # no-slip + continuity: u' ~ y, v' ~ y^2, w' ~ y; Theta finite, so K_ij has the same powers
    y = np.geomspace(1e-4, 1e-3, 5)
    for yy in (y, LY - y):
        p = couette_profile(1.0, y=yy)
        slope = np.polyfit(np.log(y), np.log(np.abs(p[key])), 1)[0]
        assert slope == pytest.approx(power, abs=2e-3)


def test_reynolds_shear_stress_wall_limit_is_reichardts():
    # nu_t = kappa (y - y_n tanh(y/y_n)) ~ kappa y^3 / (3 y_n^2)  =>  <u'v'> / y^3 -> -kappa/(3 y_n^2)
    y = np.array([1e-3])
    p = couette_profile(1.0, y=y)
    m = DEFAULT_MODEL
    assert p["uv"][0] / y[0] ** 3 == pytest.approx(-m.kappa / (3 * m.y_n ** 2), rel=1e-4)


def test_integral_times_finite_and_positive(fine):
    for k in ("Theta_xx", "Theta_yy", "Theta_zz", "Theta_xy"):
        assert np.all(np.isfinite(fine[k])) and np.all(fine[k] > 0), k


def test_D_scales_as_inverse_tau_v_squared():
    a, b = couette_profile(100.0), couette_profile(400.0)
    assert np.allclose(a["D_xx"], 16.0 * b["D_xx"], rtol=1e-14, atol=0)
    assert np.array_equal(a["K_xy"], b["K_xy"])


def test_chebyshev_grid_is_symmetric_and_dense_near_walls():
    y = chebyshev_grid(DELTA, 129)
    assert y[0] == 0.0 and y[-1] == LY and y[64] == DELTA
    assert np.all(np.diff(y) > 0) and np.diff(y)[0] < 0.02
    assert np.max(np.abs(y - (LY - y[::-1]))) < 1e-13


@pytest.mark.parametrize("kwargs, match", [
    ({"tau_v": 0.0}, "tau_v"), ({"tau_v": float("nan")}, "tau_v"), ({"tau_v": 1.0, "n_points": 2}, "n_points"),
    ({"tau_v": 1.0, "y": [-1.0, 3.0]}, "y must lie"), ({"tau_v": 1.0, "model": "couette"}, "model"),
])
def test_bad_arguments_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        couette_profile(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"tau_f": -1.0}, "tau_f"), ({"K_xy_centre": 5.0}, "K_xy_centre"), ({"v_ell": float("inf")}, "v_ell"),
    ({"K_xy_centre": -100.0}, "positive semi-definite"), ({"wall_speed": 60.0}, "wall_speed"),
])
def test_bad_model_parameters_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CouetteModel(**kwargs)


def test_example_script_numbers():
    # docs/examples/flow_profiles.py computes at import and plots only under __main__
    path = ROOT / "docs" / "examples" / "flow_profiles.py"
    spec = importlib.util.spec_from_file_location("flow_profiles", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.centre["K_xx"] == pytest.approx(190.0, rel=1e-12)
    assert mod.centre["trace_over_3"] == pytest.approx(83.5, rel=1e-12)
    assert mod.centre["Theta_xx"] == pytest.approx(54.0, rel=1e-12)
