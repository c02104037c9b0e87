"""Flow: cubic splines against scipy, the (knots, coef) layout, validation, D_scale."""
import numpy as np
import pytest
import xarray as xr
from scipy.interpolate import CubicSpline

from ffs.particles.run.config import SimulationConfig
from ffs.flow.profiles import COMPONENTS, Flow

LY = 20.0


def _profile(m=9):
    y = np.linspace(0.0, LY, m) ** 1.2 / LY ** 0.2  # non-uniform knots
    s = y / LY
    return dict(y=y, U=10 * (s - 0.5) ** 3, D_xx=2 + np.sin(3 * s), D_yy=1 + s ** 2, D_zz=1.5 + 0 * s,
                D_xy=-0.5 * np.cos(2 * s), D_xz=0.1 * s, D_yz=-0.05 * s)


def _eval_tables(knots, coef, y):
    """The engine contract, written out: sum_k coef[i, c, k] (y - knots[i])**k on interval i."""
    out = np.empty((y.size, coef.shape[1]))
    for m, yy in enumerate(y):
        i = min(max(int(np.searchsorted(knots, yy, side="right")) - 1, 0), knots.size - 2)
        x = yy - knots[i]
        out[m] = sum(coef[i, :, k] * x ** k for k in range(4))
    return out


def test_spline_and_tables_match_scipy():
    p = _profile()
    flow = Flow.from_arrays(**p, ly=LY)
    yq = np.random.default_rng(0).uniform(0, LY, 200)
    yq = np.concatenate([yq, p["y"]])  # knots included: interpolation is exact there
    ref = {c: CubicSpline(p["y"], p[c])(yq) for c in COMPONENTS}
    # the same spline evaluated two ways: round-off only
    np.testing.assert_allclose(flow.mean_velocity(yq), ref["U"], rtol=0, atol=1e-12)
    D = flow.diffusion(yq)
    for c, (i, j) in zip(COMPONENTS[1:], ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        np.testing.assert_allclose(D[:, i, j], ref[c], rtol=0, atol=1e-12)
        np.testing.assert_allclose(D[:, j, i], ref[c], rtol=0, atol=1e-12)
    knots, coef = flow.tables()
    assert knots.dtype == coef.dtype == np.float64 and coef.flags.c_contiguous
    assert coef.shape == (p["y"].size - 1, 7, 4) and knots[0] <= 0 and knots[-1] >= LY
    np.testing.assert_allclose(_eval_tables(knots, coef, yq), np.stack([ref[c] for c in COMPONENTS], -1),
                               rtol=0, atol=1e-12)


def test_uniform_flow_tables():
    flow = Flow.uniform(LY, shear_rate=0.3, D={"xx": 2.0, "yy": 1.0, "xy": -0.4})
    knots, coef = flow.tables()
    np.testing.assert_array_equal(knots, [0.0, LY])
    y = np.linspace(0, LY, 7)
    np.testing.assert_allclose(flow.mean_velocity(y), 0.3 * (y - LY / 2), atol=1e-14)
    np.testing.assert_allclose(_eval_tables(knots, coef, y)[:, 0], 0.3 * (y - LY / 2), atol=1e-14)
    D = flow.diffusion(y)
    np.testing.assert_array_equal(D[3], [[2.0, -0.4, 0.0], [-0.4, 1.0, 0.0], [0.0, 0.0, 0.0]])


def test_not_psd_at_a_knot_names_first_bad_y_and_row():
    p = _profile()
    p["D_xy"] = p["D_xy"].copy()
    p["D_xy"][[4, 6]] = 5.0  # |D_xy| > sqrt(D_xx D_yy) from row 5 on
    with pytest.raises(ValueError, match=rf"y = {p['y'][4]:.6g} \(row 5\)"):
        Flow.from_arrays(**p, ly=LY)


def test_not_psd_between_knots_is_caught():
    # D_xx >= 0 at every knot, but the cubic spline through the isolated bump rings below zero
    y = np.linspace(0.0, LY, 9)
    z = np.zeros_like(y)
    d_xx = z.copy()
    d_xx[4] = 1.0
    ys = np.linspace(0, LY, 2001)
    assert CubicSpline(y, d_xx)(ys).min() < -0.01  # the premise
    with pytest.raises(ValueError, match=r"between rows \d+ and \d+"):
        Flow.from_arrays(y, z, d_xx, z, z, z, ly=LY)


def _dip(kind, depth, y=np.arange(4.0)):
    """Columns at y of a profile on the knots y = 0..3 whose smallest eigenvalue is -depth at
    y = 1.5 and > 0 at the knots and at the 16 grid points per interval of the first check,
    through a diagonal component, a 2x2 minor or only the determinant (D = [[1, a, a], [a, 1, a],
    [a, a, 1]] has the eigenvalues 1 + 2a and 1 - a, twice). The not-a-knot spline reproduces
    these quadratics exactly."""
    q = 0.5 * (y - 1.5) ** 2
    one, z = np.ones_like(y), np.zeros_like(y)
    if kind == "diagonal":
        return dict(y=y, U=z, D_xx=2 * q - depth, D_yy=one, D_zz=one, D_xy=z)
    if kind == "2x2 minor":
        return dict(y=y, U=z, D_xx=one, D_yy=one, D_zz=one, D_xy=1 + depth - q)
    a = -0.5 - depth / 2 + q
    return dict(y=y, U=z, D_xx=one, D_yy=one, D_zz=one, D_xy=a, D_xz=a, D_yz=a)


@pytest.mark.parametrize("kind", ["diagonal", "2x2 minor", "determinant"])
def test_not_psd_between_grid_points_is_caught(kind):
    grid = np.linspace(0.0, 3.0, 3 * 17 + 1)      # the knots and the grid of the first check
    c = _dip(kind, 1e-4, grid)
    d = np.zeros((grid.size, 3, 3))
    for (i, j), key in {(0, 0): "D_xx", (1, 1): "D_yy", (2, 2): "D_zz", (0, 1): "D_xy", (0, 2): "D_xz",
                        (1, 2): "D_yz"}.items():
        d[:, i, j] = d[:, j, i] = c.get(key, 0.0)
    assert np.linalg.eigvalsh(d)[:, 0].min() > 0.0     # the premise: the grid sees no dip
    with pytest.raises(ValueError, match=r"at y = 1\.5 \(between rows 2 and 3.*eigenvalue -0\.0001 < 0"):
        Flow.from_arrays(**_dip(kind, 1e-4), ly=3.0)


@pytest.mark.parametrize("kind", ["diagonal", "2x2 minor", "determinant"])
def test_psd_profile_touching_zero_between_knots_is_accepted(kind):
    w = np.linalg.eigvalsh(Flow.from_arrays(**_dip(kind, 0.0), ly=3.0).diffusion(1.5))
    assert abs(w[0]) < 1e-12                           # a zero eigenvalue is allowed


@pytest.mark.parametrize("y, match", [
    (np.linspace(1.0, LY, 5), "must cover the channel"),
    (np.linspace(0.0, LY - 1, 5), "must cover the channel"),
    (np.array([0.0, 5.0, 5.0, 12.0, LY]), r"strictly increasing, but y = 5.0 \(row 3\)"),
])
def test_bad_y_column(y, match):
    one = np.ones_like(y)
    with pytest.raises(ValueError, match=match):
        Flow.from_arrays(y, 0 * one, one, one, one, 0 * one, ly=LY)


def test_non_finite_value_names_column_and_row():
    p = _profile(5)
    p["D_zz"] = p["D_zz"].copy()
    p["D_zz"][2] = np.nan
    with pytest.raises(ValueError, match=r"column D_zz is not finite at y = .* \(row 3\)"):
        Flow.from_arrays(**p, ly=LY)


def test_csv_and_netcdf_read_the_same_flow(tmp_path):
    p = _profile()
    cols = list(p)
    with open(tmp_path / "p.csv", "w") as fh:
        fh.write("# comment line\n" + ",".join(cols) + "\n")
        for row in zip(*(p[c] for c in cols)):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    ds = xr.Dataset({c: ("y", p[c]) for c in cols if c != "y"}, coords={"y": p["y"]})
    ds.to_netcdf(tmp_path / "p.nc", engine="h5netcdf")
    ref = Flow.from_arrays(**p, ly=LY)
    for name in ("p.csv", "p.nc"):
        flow = Flow.from_file(tmp_path / name, ly=LY)
        np.testing.assert_array_equal(flow.tables()[1], ref.tables()[1])


def test_csv_missing_column(tmp_path):
    (tmp_path / "p.csv").write_text("y, U, D_xx, D_yy, D_zz\n0, 0, 1, 1, 1\n20, 0, 1, 1, 1\n")
    with pytest.raises(ValueError, match=r"missing columns \['D_xy'\]"):
        Flow.from_file(tmp_path / "p.csv", ly=LY)


def test_D_scale_is_S_D_S_and_keeps_psd():
    D = {"xx": 2.0, "yy": 1.0, "zz": 3.0, "xy": -1.2, "xz": 0.5, "yz": 0.3}
    flow = Flow.uniform(LY, 0.1, D)
    s = {"xx": 0.0, "yy": 0.25, "xz": 7.0}
    out = flow.scaled(s).diffusion(3.0)
    S = np.diag(np.sqrt([0.0, 0.25, 1.0]))
    expected = S @ flow.diffusion(3.0) @ S
    expected[0, 2] = expected[2, 0] = 7.0 * expected[0, 2]  # off-diagonal factor (here on a zero)
    np.testing.assert_allclose(out, expected, atol=1e-15)
    assert out[0, 0] == out[0, 1] == 0.0  # fig. 21: removing u'_x removes D_xx and D_xy
    np.testing.assert_allclose(flow.mean_velocity(3.0), flow.scaled(s).mean_velocity(3.0))


def test_config_applies_turbulence_and_D_scale():
    base = dict(lx=40.0, ly=LY, lz=30.0, n=10, diameter=1.0, tau_v=2.0, shear_rate=0.2,
                D={"xx": 2.0, "yy": 1.0, "zz": 1.0, "xy": -0.5})
    off = SimulationConfig(**base, turbulence=False).flow
    np.testing.assert_array_equal(off.diffusion(np.linspace(0, LY, 5)), 0.0)
    np.testing.assert_allclose(off.mean_velocity(15.0), 0.2 * 5.0)
    half = SimulationConfig(**base, D_scale={"xx": 0.25}).flow.diffusion(1.0)
    np.testing.assert_allclose(half[:2, :2], [[0.5, -0.25], [-0.25, 1.0]])


def test_couette_profile_through_config():
    from ffs.flow import couette
    cfg = SimulationConfig(n=100, diameter=2.682, tau_v=1018.5, profile="couette")
    p = couette.couette_profile(1018.5)
    # a spline interpolates its data exactly at the knots
    np.testing.assert_allclose(cfg.flow.mean_velocity(p["y"]), p["U"], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cfg.flow.diffusion(p["y"])[:, 0, 1], p["D_xy"], rtol=1e-12, atol=1e-18)


def test_couette_without_streamwise_fluctuation_stays_psd():
    # fig. 21: D_scale = { xx = 0 } removes D_xx and D_xy (D -> S D S) and keeps D_yy, D_zz
    base = dict(n=100, diameter=2.682, tau_v=223.2, profile="couette")
    full = SimulationConfig(**base).flow
    cut = SimulationConfig(**base, D_scale={"xx": 0.0}).flow
    y = np.linspace(0.0, 105.4, 301)
    Df, Dc = full.diffusion(y), cut.diffusion(y)
    np.testing.assert_array_equal(Dc[:, 0, :], 0.0)
    np.testing.assert_array_equal(Dc[:, 1:, 1:], Df[:, 1:, 1:])
