"""Exact checks of ffs.kinetic.channel_solution: closed forms, conservation and observed orders."""
import numpy as np
import pytest

from ffs import kinetic, theory
from ffs.kinetic.channel import channel_solution


class ProfileFlow:
    """U(y) = U0 cos(pi y / ly) + shear (y - 0), D_ij uniform except D_yy (1 + amp cos(2 pi y / ly))."""

    def __init__(self, ly, D, shear=0.0, U0=0.0, amp=0.0):
        self.ly, self.D, self.shear, self.U0, self.amp = ly, np.asarray(D, float), shear, U0, amp

    def mean_velocity(self, y):
        y = np.asarray(y, float)
        return self.shear * y + self.U0 * np.cos(np.pi * y / self.ly)

    def diffusion(self, y):
        y = np.asarray(y, float)
        D = np.broadcast_to(self.D, y.shape + (3, 3)).copy()
        D[..., 1, 1] *= 1.0 + self.amp * np.cos(2.0 * np.pi * y / self.ly)
        return D


D_SHEAR = np.array([[0.5, 0.1, 0.0], [0.1, 0.3, 0.0], [0.0, 0.0, 0.4]])
KEYS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def test_periodic_shear_is_the_lyapunov_gaussian():
    """Check 1: periodic (Lees-Edwards) in y, uniform D, U = S y: n uniform, U_p = S y and the
    covariance of theory.shear_temperature, to the v_y discretisation error (second order)."""
    tau, S, L = 2.0, 0.3, 10.0
    T = theory.shear_temperature(tau, D_SHEAR, S)
    errs = []
    for cells in (32, 64):
        sol = channel_solution(ProfileFlow(L, D_SHEAR, shear=S), tau, marginal="xyz", boundary="periodic",
                               y_cells=16, v_cells=cells, v_grading=0.0, v_switch=np.inf)
        n, mean, cov = sol.cell_moments()
        assert np.ptp(n) < 1e-12 * n.mean()
        assert np.max(np.abs(mean[:, 0] - S * sol.y)) < 1e-10
        errs.append(np.max(np.abs(cov - [T[i, j] for i, j in KEYS])) / T[0, 0])
    assert errs[1] < 1e-4
    assert np.log2(errs[0] / errs[1]) == pytest.approx(2.0, abs=0.3)


def test_walls_without_mean_flow_are_uniform_and_gaussian():
    """Check 2: walls, uniform isotropic D, U = 0: uniform n, zero mean and tau_v D, the v_y marginal
    the Gaussian of eq. (2.7) at the cell centres (Scharfetter-Gummel is exact for it)."""
    tau, d = 4.0, 0.05
    sol = channel_solution(ProfileFlow(8.0, d * np.eye(3)), tau, marginal="xyz", y_cells=24, v_cells=40,
                           v_grading=5.0, v_switch=np.inf)
    n, mean, cov = sol.cell_moments()
    assert np.ptp(n) < 1e-10
    assert np.max(np.abs(mean)) < 1e-12
    assert np.max(np.abs(cov[:, [0, 2]] - tau * d)) < 1e-12       # g_20 = tau D g_00 exactly
    assert np.max(np.abs(cov[:, 1] - tau * d)) < 1e-6              # truncation of the v_y range
    v = sol.grid.nodes
    ratio = sol.F[5] / theory.gaussian_pdf(v[:, None], [[tau * d]])
    assert np.ptp(ratio) < 1e-10 * ratio.mean()                    # the Gaussian shape, exactly
    assert ratio.mean() * 8.0 == pytest.approx(1.0, rel=1e-2)      # its midpoint-rule normalisation
    assert np.allclose(sol.pdf(3.0, v), sol.F[5], rtol=1e-9) and np.allclose(sol.marginal_pdf(3.0, v), sol.F[5], rtol=1e-9)


def test_particles_drawn_from_the_solution_have_its_moments():
    """ChannelSolution.sample on a sheared, inhomogeneous flow: the sample's mean y, <v_x>,
    <v_x v_y> and <v_z^2> equal the solution's (its cell moments weighted by cell mass) within
    4 standard errors of the sample mean (N = 200 000, the seed fixed)."""
    flow = ProfileFlow(10.0, D_SHEAR, U0=2.0, amp=0.8)
    sol = channel_solution(flow, 3.0, marginal="xyz", y_cells=40, v_cells=32)
    n = 200_000
    pos, vel = sol.sample(n, 5.0, 7.0, np.random.default_rng(3))
    assert pos.shape == vel.shape == (n, 3)
    assert 0 <= pos[:, 0].min() and pos[:, 0].max() < 5.0 and 0 <= pos[:, 2].min() and pos[:, 2].max() < 7.0
    mass, mean, cov = sol.cell_moments()
    w = mass * sol.widths / np.sum(mass * sol.widths)
    yc = 0.5 * (sol.edges[1:] + sol.edges[:-1])
    expected = {"y": np.sum(w * yc), "vx": np.sum(w * mean[:, 0]),
                "vxvy": np.sum(w * (cov[:, 3] + mean[:, 0] * mean[:, 1])), "vzvz": np.sum(w * cov[:, 2])}
    drawn = {"y": pos[:, 1], "vx": vel[:, 0], "vxvy": vel[:, 0] * vel[:, 1], "vzvz": vel[:, 2] ** 2}
    for key, x in drawn.items():
        assert abs(x.mean() - expected[key]) < 4 * x.std() / np.sqrt(n), key


def test_mass_and_zero_wall_normal_flux_at_every_face():
    """Check 3: on a strongly inhomogeneous flow, total mass 1 and int v_y f dv = 0 at every face."""
    flow = ProfileFlow(10.0, D_SHEAR, U0=2.0, amp=0.8)
    sol = channel_solution(flow, 3.0, marginal="xyz", y_cells=40, v_cells=32)
    assert sol.mass() == pytest.approx(1.0, abs=1e-13)
    flux = sol.wall_normal_flux()
    n, mean, _ = sol.cell_moments()
    assert np.max(np.abs(flux)) < 1e-13 * np.max(np.abs(sol.grid.nodes)) * n.max()
    assert abs(sol.info["multiplier"]) < 1e-10
    assert np.ptp(n) > 0.05 * n.mean()                              # the case is inhomogeneous


def _profile(sol, y):
    n, mean, cov = sol.moments(y)
    return np.concatenate([n[:, None] * sol.ly, mean[:, :1], cov[:, [0, 1, 3]]], axis=1)


@pytest.mark.parametrize("refine, switch", [("y", np.inf), ("v", np.inf), ("v", 0.0)])
def test_observed_order_is_second(refine, switch):
    """Check 4: errors against a fine solution fall as h^2 in y (kappa-scheme with the midpoint
    source) and in v_y (Scharfetter-Gummel, switch = inf; the upwind-quadratic drift with the
    central diffusion flux, switch = 0), on a smooth inhomogeneous channel."""
    flow = ProfileFlow(10.0, D_SHEAR * [[1, 0, 1], [0, 1, 1], [1, 1, 1]], U0=1.0, amp=0.6)
    y = np.linspace(2.0, 8.0, 7)
    opts = dict(marginal="xy", y_grading=0.0, v_grading=0.0, v_switch=switch)
    if refine == "y":
        runs = [dict(y_cells=c, v_cells=24) for c in (20, 40, 320)]
    else:
        runs = [dict(y_cells=48, v_cells=c) for c in (16, 32, 256)]
    p = [_profile(channel_solution(flow, 3.0, **opts, **r), y) for r in runs]
    scale = np.max(np.abs(p[-1]), axis=0)
    e = [np.max(np.abs(q - p[-1]) / scale) for q in p[:2]]
    order = np.log2(e[0] / e[1])
    assert 1.8 < order < (2.8 if np.isinf(switch) else 3.2), order     # third-order drift flux: 2.9 here


def test_bad_input_names_the_field():
    flow = ProfileFlow(10.0, D_SHEAR)
    with pytest.raises(ValueError, match="marginal"):
        channel_solution(flow, 1.0, marginal="xz")
    with pytest.raises(ValueError, match="tau_v"):
        channel_solution(flow, -1.0)
    with pytest.raises(ValueError, match="gap"):
        channel_solution(flow, 1.0, gap=20.0)
    with pytest.raises(ValueError, match="v_cells"):
        channel_solution(flow, 1.0, v_cells=7)
    with pytest.raises(TypeError, match="mean_velocity"):
        channel_solution(object(), 1.0, ly=1.0)


def test_profiles_have_the_simulator_variables_and_bins():
    """The binned Dataset: bins over [0, ly] with the excluded layer d/2 empty of centres."""
    flow = ProfileFlow(10.0, 0.05 * np.eye(3))
    prof = kinetic.solve_channel(flow, 4.0, bins=10, marginal="xyz", gap=1.0, y_cells=40, v_grading=5.0,
                                v_switch=np.inf)
    for name in ("counts", "concentration", "density", "mean_vx", "mean_vy", "mean_vz", "fluid_U",
                 "moment_xx", "moment_yy", "moment_zz", "moment_xy", "moment_xz", "moment_yz",
                 "fluid_D_xx", "fluid_D_yy", "fluid_D_zz", "fluid_D_xy"):
        assert prof[name].dims == ("y",)
    assert np.allclose(prof.y_edge, np.linspace(0.0, 10.0, 11))
    # uniform density 10/9 on [0.5, 9.5], the end bins half empty
    assert np.allclose(prof.density, [5 / 9] + [10 / 9] * 8 + [5 / 9], rtol=1e-10)
    assert float((prof.concentration * 1.0).sum()) == pytest.approx(1.0)
    assert np.allclose(prof.moment_yy, 0.2, rtol=1e-5)


def test_wall_normal_momentum_and_energy_balances():
    """Two exact consequences of the (y, v_y) equation: n <v_y^2> is the same at every y (no force in
    y, zero mean v_y), and <v_y^2> averaged with n equals tau_v D_yy averaged with n (the v_y^2
    moment integrated over the channel; the wall flux of v_y^3 vanishes by the mirror condition)."""
    flow = ProfileFlow(10.0, D_SHEAR, U0=2.0, amp=0.8)
    sol = channel_solution(flow, 3.0, marginal="y", y_cells=100, v_cells=128, v_grading=2.0)
    n, _, second = sol.raw_moments()
    P = second[:, 1]
    assert np.ptp(P) < 5e-4 * P.mean()
    D = flow.diffusion(sol.y)[:, 1, 1]
    w = sol.widths
    assert np.sum(w * P) / (3.0 * np.sum(w * n * D)) == pytest.approx(1.0, abs=2e-3)


def test_full_pdf_is_the_sheared_gaussian():
    """pdf="full": the Hermite series in v_x (channel_hermite) of the periodic shear case is the
    Gaussian of theory.shear_temperature (x, y block) about (S y, 0), to the v_y discretisation
    (second order, evaluated at the v_y cell centres)."""
    tau, S, L = 2.0, 0.3, 10.0
    T = theory.shear_temperature(tau, D_SHEAR, S)[:2, :2]
    errs = []
    for cells in (32, 64):
        sol = channel_solution(ProfileFlow(L, D_SHEAR, shear=S), tau, marginal="xy", boundary="periodic", y_cells=16,
                               v_cells=cells, v_grading=0.0, v_switch=np.inf, pdf="full", vx_terms=8)
        y, wx, vy = np.broadcast_arrays(sol.y[[3, 9]][:, None, None], np.linspace(-3, 3, 13)[:, None] * np.sqrt(T[0, 0]),
                                        sol.grid.nodes[cells // 4: 3 * cells // 4])
        f = sol.pdf(y, np.stack([wx + S * y, vy], -1)) * L
        exact = theory.gaussian_pdf(np.stack([wx, vy], -1), T)
        errs.append(np.max(np.abs(f - exact)) / exact.max())
    assert errs[1] < 1e-3
    assert np.log2(errs[0] / errs[1]) == pytest.approx(2.0, abs=0.3)


def test_full_pdf_moments_agree_with_the_hierarchy():
    """On an inhomogeneous channel with walls the v_x moments of the Hermite series (n, U_p, T_xx,
    T_xy) equal the moment hierarchy's: n exactly (h_0 = g_00), the rest to the discretisation
    error, which falls at second order or faster with the y cells."""
    flow = ProfileFlow(10.0, D_SHEAR * [[1, 0, 1], [0, 1, 1], [1, 1, 1]], U0=1.0, amp=0.6)
    diffs = []
    for cells in (20, 40):
        sol = channel_solution(flow, 3.0, marginal="xy", y_cells=cells, v_cells=32, pdf="full", vx_terms=8)
        full, (n, mean, cov) = sol.vx_moments(), sol.cell_moments()
        assert np.array_equal(full[0], n)
        diffs.append(max(np.max(np.abs(a - b)) for a, b in zip(full[1:], (mean[:, 0], cov[:, 0], cov[:, 3]))) / cov[:, 0].max())
    assert diffs[1] < 1e-3 and diffs[0] / diffs[1] > 3.5, diffs
    with pytest.raises(ValueError, match="shape"):
        sol.pdf(5.0, 0.1)
    with pytest.raises(ValueError, match="pdf"):
        channel_solution(flow, 3.0, marginal="y", pdf="full")
