"""Exact checks of the channel solver with ES-BGK hard-sphere collisions (kinetic.collisions,
kinetic.channel_collisions): limits, the Gaussian fixed point, conservation, the homogeneous closed
form of theory.esbgk_homogeneous and observed orders."""
import numpy as np
import pytest

from ffs import kinetic, theory
from ffs.kinetic import collisions as coll
from ffs.kinetic.channel import channel_solution


class ProfileFlow:
    """U(y) = shear (y - ly/2) + U0 cos(pi y / ly), D_ij uniform except D_yy (1 + amp cos(2 pi y / ly))."""

    def __init__(self, ly, D, shear=0.0, U0=0.0, amp=0.0):
        self.ly, self.D, self.shear, self.U0, self.amp = ly, np.asarray(D, float), shear, U0, amp

    def mean_velocity(self, y):
        y = np.asarray(y, float)
        return self.shear * (y - 0.5 * self.ly) + self.U0 * np.cos(np.pi * y / self.ly)

    def diffusion(self, y):
        y = np.asarray(y, float)
        D = np.broadcast_to(self.D, y.shape + (3, 3)).copy()
        D[..., 1, 1] *= 1.0 + self.amp * np.cos(2.0 * np.pi * y / self.ly)
        return D


D_SHEAR = np.array([[0.5, 0.1, 0.0], [0.1, 0.3, 0.0], [0.0, 0.0, 0.4]])
SMOOTH = ProfileFlow(10.0, D_SHEAR * [[1, 0, 1], [0, 1, 1], [1, 1, 1]], U0=1.0, amp=0.6)


def _moments(sol):
    n, mean, cov = sol.cell_moments()
    return np.concatenate([n[:, None] * sol.ly, mean, cov], axis=1)


def test_vanishing_density_gives_the_collisionless_solution():
    """Check 1: nu -> 0. The difference from the collisionless solve on the same grid falls linearly
    with the number density and is round-off at 1e-14."""
    opts = dict(marginal="xyz", y_cells=24, v_cells=32, v_max=4.0)
    ref = _moments(channel_solution(SMOOTH, 3.0, **opts))
    scale = np.max(np.abs(ref), axis=0)
    scale = np.where(scale > 1e-12, scale, 1.0)                        # mean v_y, v_z: 0
    diff = [np.max(np.abs(_moments(channel_solution(SMOOTH, 3.0, collisions=kinetic.HardSpheres(nd, 0.5),
                                                    tol=1e-13, **opts)) - ref) / scale) for nd in (1e-4, 1e-5, 1e-14)]
    assert diff[2] < 1e-11
    assert diff[0] / diff[1] == pytest.approx(10.0, rel=0.05)          # first order in nu


@pytest.mark.parametrize("nd", [1e-3, 0.3, 1.0])
def test_uniform_isotropic_forcing_without_flow_is_the_gaussian(nd):
    """Check 2: walls, D = 0.05 I, U = 0: the local Gaussian T = tau_v D I solves the collisional problem
    for any nu (G[f] = f). On a grid where Scharfetter-Gummel reproduces the Gaussian (v_switch = inf)
    the collisional solution is the collisionless one up to the one discrete anisotropy, the midpoint
    variance of the discrete Gaussian in v_y (tau_v D (1 - 1.4e-7) here), which collisions share out."""
    flow = ProfileFlow(8.0, 0.05 * np.eye(3))
    opts = dict(marginal="xyz", y_cells=24, v_cells=40, v_grading=5.0, v_switch=np.inf, v_max=9 * np.sqrt(0.2))
    ref = channel_solution(flow, 4.0, **opts)
    sol = channel_solution(flow, 4.0, collisions=kinetic.HardSpheres(nd, 0.5), tol=1e-13, **opts)
    n, mean, cov = sol.cell_moments()
    aniso = abs(ref.cell_moments()[2][0, 1] - 0.2)
    assert np.ptp(n) < 1e-12 and np.max(np.abs(mean)) < 1e-12
    assert np.max(np.abs(cov[:, :3] - ref.cell_moments()[2][:, :3])) <= aniso
    assert np.max(np.abs(cov[:, 3:])) < 1e-12
    v = sol.grid.nodes[np.abs(sol.grid.nodes) < 4 * np.sqrt(0.2)]
    ratio = sol.marginal_pdf(4.0, v) / theory.gaussian_pdf(v[:, None], [[0.2]])
    assert np.ptp(ratio) < 20 * aniso / 0.2 * ratio.mean()             # exp(-v^2 / 2 T) to 8 aniso/T at 4 sd


@pytest.fixture(scope="module")
def smooth_collisional():
    return channel_solution(ProfileFlow(10.0, D_SHEAR, U0=2.0, amp=0.8), 3.0, y_cells=100, v_cells=128,
                            v_grading=2.0, collisions=kinetic.HardSpheres(0.2, 0.8), tol=1e-12)


def test_mass_flux_and_collisional_invariants(smooth_collisional):
    """Check 3: mass 1; zero net wall-normal flux at every face; and, cell by cell, the discrete
    collision term nu (G - g) removes no mass, momentum or energy (sum over v_y cells of
    dv (G_ab - g_ab) v_y^p for the invariants a + b + p <= 2) and relaxes T_ij - T_iso delta_ij at nu (1 - b)."""
    sol = smooth_collisional
    assert sol.info["converged"] and sol.info["iterations"] < 100
    assert sol.mass() == pytest.approx(1.0, abs=1e-13)
    n, mean, cov = sol.cell_moments()
    assert np.max(np.abs(sol.wall_normal_flux())) < 1e-12 * np.max(np.abs(sol.grid.nodes)) * n.max()
    assert np.ptp(n) > 0.05 * n.mean()                                      # inhomogeneous
    g = sol.info["g"]
    nn, u, T = coll.cell_statistics(sol.grid, g)
    G = coll.gaussian_moments(sol.grid, nn, u, coll.relaxed_covariance(T))
    w, v = sol.grid.weights, sol.grid.nodes
    q = lambda d, order, p=0: d[order] @ (w * v ** p)   # noqa: E731
    for order, p in (((0, 0), 0), ((1, 0), 0), ((0, 0), 1), ((0, 1), 0)):
        assert np.max(np.abs(q(G, order, p) - q(g, order, p))) < 1e-12 * np.max(np.abs(q(g, (0, 0), 0)))
    energy = lambda d: q(d, (2, 0)) + q(d, (0, 2)) + q(d, (0, 0), 2)   # noqa: E731
    assert np.max(np.abs(energy(G) - energy(g))) < 1e-12 * np.max(energy(g))
    dev = q(G, (1, 0), 1) / nn - u[:, 0] * u[:, 1] - T[:, 0, 1]           # Lambda_xy - T_xy = -(1 - b) T_xy
    assert np.allclose(dev, -(1 - theory.ESBGK_B) * T[:, 0, 1], rtol=1e-10, atol=1e-14)


def test_wall_normal_momentum_and_energy_balances(smooth_collisional):
    """Check 3, balances: n <v_y^2> is the same at every y (y momentum: no force in y, zero flux, the
    collisions keep momentum), and the v^2 moment integrated over the channel (elastic collisions keep
    energy; the wall flux of v_y v^2 vanishes): sum n (tr<v v> - U u_x - tau_v tr D) dy = 0, both to the
    v_y discretisation."""
    sol = smooth_collisional
    n, _, second = sol.raw_moments()
    P = second[:, 1]
    assert np.ptp(P) < 5e-4 * P.mean()
    flow, w = sol.flow, sol.widths
    D = flow.diffusion(sol.y)
    work = second[:, 0] + second[:, 1] + second[:, 2] - flow.mean_velocity(sol.y) * sol.raw_moments()[1][:, 0]
    supply = 3.0 * n * np.trace(D, axis1=1, axis2=2)
    assert np.sum(w * work) / np.sum(w * supply) == pytest.approx(1.0, abs=2e-3)


def test_core_of_a_wide_channel_is_the_homogeneous_closed_form():
    """Check 4: walls 20 apart, uniform D (D_xy != 0), U = S (y - ly/2), nu tau_v ~ 6 (the boundary
    layers are ~0.6 thick): the centre cells carry theory.esbgk_homogeneous at the local density
    to 1e-3 of T_xx, and U_p has the slope S."""
    S, tau, nd, d, ly = 0.5, 1.0, 10.0, 0.3, 20.0
    sol = channel_solution(ProfileFlow(ly, D_SHEAR, shear=S), tau, y_cells=80, v_cells=96,
                           collisions=kinetic.HardSpheres(nd, d))
    n, mean, cov = sol.cell_moments()
    core = slice(38, 42)
    T = theory.esbgk_homogeneous(tau, D_SHEAR, S, nd * ly * n[core], d)
    expect = np.stack([T[:, 0, 0], T[:, 1, 1], T[:, 2, 2], T[:, 0, 1]], -1)
    assert sol.info["nu"][40] * tau > 5
    assert np.max(np.abs(cov[core, :4] - expect)) < 1e-3 * np.max(np.abs(expect))
    slope = np.diff(mean[core, 0]) / np.diff(sol.y[core])
    assert np.allclose(slope, S, rtol=1e-4)


@pytest.mark.parametrize("refine", ["y", "v"])
def test_observed_order_is_second_with_collisions(refine):
    """Check 5: errors against a fine solution fall as h^2 in y and in v_y (smooth channel, no
    grading, nu tau_v ~ 5)."""
    y = np.linspace(2.0, 8.0, 7)
    opts = dict(y_grading=0.0, v_grading=0.0, v_max=4.5, collisions=kinetic.HardSpheres(0.3, 0.8), tol=1e-11)
    runs = [dict(y_cells=c, v_cells=24) for c in (20, 40, 160)] if refine == "y" else \
        [dict(y_cells=40, v_cells=c) for c in (16, 32, 128)]
    p = []
    for r in runs:
        sol = channel_solution(SMOOTH, 3.0, **opts, **r)
        n, mean, cov = sol.moments(y)
        p.append(np.concatenate([n[:, None] * sol.ly, mean[:, :1], cov[:, [0, 1, 2, 3]]], axis=1))
    scale = np.max(np.abs(p[-1]), axis=0)
    e = [np.max(np.abs(q - p[-1]) / scale) for q in p[:2]]
    assert 2.0 < sol.info["nu"].mean() * 3.0 < 8.0
    assert 1.7 < np.log2(e[0] / e[1]) < 3.5, e      # the drift flux is third order where |z| > 1/2


def test_periodic_shear_is_homogeneous_and_matches_the_closed_form():
    """Periodic in y with the Lees-Edwards shift: the exactly homogeneous sheared gas. T is
    theory.esbgk_homogeneous to the v_y discretisation (second order: 4 times closer at twice the cells)."""
    S, tau, nd, d = 0.3, 2.0, 0.5, 0.6
    T = theory.esbgk_homogeneous(tau, D_SHEAR, S, nd, d)
    expect = np.array([T[0, 0], T[1, 1], T[2, 2], T[0, 1]])
    errs = []
    for cells in (32, 64):
        sol = channel_solution(ProfileFlow(10.0, D_SHEAR, shear=S), tau, boundary="periodic", y_cells=12, v_cells=cells,
                               v_grading=0.0, v_switch=np.inf, collisions=kinetic.HardSpheres(nd, d), tol=1e-12)
        n, mean, cov = sol.cell_moments()
        assert np.ptp(n) < 1e-10 * n.mean() and np.max(np.abs(mean[:, 0] - S * (sol.y - 5.0))) < 1e-9
        errs.append(np.max(np.abs(cov[:, :4] - expect)) / expect[0])
    assert errs[1] < 1e-3 and errs[0] / errs[1] > 3.0, errs


def test_hard_spheres_refuse_bad_input():
    with pytest.raises(ValueError, match="restitution"):
        kinetic.HardSpheres(1e-4, 1.0, restitution=0.9)
    with pytest.raises(ValueError, match="restitution"):
        kinetic.HardSpheres(1e-4, 1.0, restitution=1.5)
    with pytest.raises(ValueError, match="number_density"):
        kinetic.HardSpheres("1e-4", 1.0)
    with pytest.raises(ValueError, match="particle count"):
        kinetic.HardSpheres(8000.0, 1.0)
    with pytest.raises(ValueError, match="diameter"):
        kinetic.HardSpheres(1e-4, 0.0)
    with pytest.raises(ValueError, match="collisions"):
        channel_solution(SMOOTH, 3.0, collisions=1e-4)
    with pytest.raises(ValueError, match="pdf"):
        channel_solution(SMOOTH, 3.0, collisions=kinetic.HardSpheres(1e-4, 1.0), pdf="full")
