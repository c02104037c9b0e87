"""Transients against the exact Ornstein-Uhlenbeck evolution (theory.ou_mean, theory.ou_covariance)."""
import numpy as np
import pytest

from ffs import theory
from ffs.kinetic import solve_transient

TAU = 2.0
D2 = np.array([[0.5, -0.2], [-0.2, 0.3]])
S0 = np.array([[0.3, 0.05], [0.05, 0.2]])
M0 = np.array([0.5, -0.3])
TIMES = [0.0, 0.5, 1.0, 2.0, 4.0]


def _moment_errors(sols, shear_rate):
    cov = max(np.abs(s.covariance() - theory.ou_covariance(s.time, TAU, D2, S0, shear_rate)).max()
              for s in sols)
    mean = max(np.abs(s.mean() - theory.ou_mean(s.time, TAU, M0, shear_rate)).max() for s in sols)
    return cov, mean


@pytest.mark.parametrize("scheme", ["cn", "bdf2"])
@pytest.mark.parametrize("shear_rate", [0.0, 0.5])
def test_moments_follow_ou_and_mass_is_conserved(scheme, shear_rate):
    sols = solve_transient(TAU, D2, S0, TIMES, shear_rate, initial_mean=M0, scheme=scheme,
                           dt=0.025, cells=24)
    cov, mean = _moment_errors(sols, shear_rate)
    # measured (cells 32): CN 1e-5, BDF2 1.3e-4 at dt = 0.025; the bounds leave a factor ~3
    tol = 3e-5 if scheme == "cn" else 4e-4
    assert cov < tol and mean < tol, (cov, mean)
    masses = np.array([s.mass() for s in sols])
    assert np.abs(masses - masses[0]).max() < 1e-10          # 1^T K = 0: round-off only
    assert abs(masses[0] - 1.0) < 1e-8                       # L2 projection of a normalised Gaussian
    assert sols[-1].info["factorisations"] == (2 if scheme == "cn" else 3)   # M, step (, BE start)
    assert all(s.most_negative() <= 0.0 for s in sols)
    assert abs(min(s.most_negative() for s in sols)) < 1e-4 * sols[0].dofs.max()


@pytest.mark.parametrize("scheme", ["cn", "bdf2"])
def test_temporal_order_two(scheme):
    errs = []
    for dt in (0.2, 0.1):
        sols = solve_transient(TAU, D2, S0, [0.0, 2.0], 0.5, initial_mean=M0, scheme=scheme,
                               dt=dt, cells=16)
        errs.append(_moment_errors(sols, 0.5)[0])
    observed = np.log2(errs[0] / errs[1])
    assert 1.7 < observed < 2.4, (errs, observed)            # second order in dt


def test_gaussian_density_matches_exact_solution_in_time():
    t = 1.5
    sols = solve_transient(TAU, D2, S0, [t], 0.5, initial_mean=M0, dt=0.01, cells=32)
    S = theory.ou_covariance(t, TAU, D2, S0, 0.5)
    m = theory.ou_mean(t, TAU, M0, 0.5)
    # the OU density stays Gaussian; Q2 space error at 32 cells ~ 2e-4, time error ~ 1e-6
    assert sols[0].relative_l2(lambda v: theory.gaussian_pdf(v - m, S)) < 1e-3


def test_user_initial_density_mixture_moments():
    """A two-Gaussian mixture: linear drift closes the moment equations, so its mean and
    covariance evolve exactly as the OU formulas with the mixture's initial moments."""
    a, b = np.array([0.6, 0.0]), np.array([-0.6, 0.0])
    Sc = np.diag([0.1, 0.15])

    def f0(v):
        return 0.5 * (theory.gaussian_pdf(v - a, Sc) + theory.gaussian_pdf(v - b, Sc))

    S_mix = Sc + np.diag([0.36, 0.0])
    sols = solve_transient(TAU, D2, S_mix, [0.0, 1.0, 3.0], 0.5, initial_density=f0,
                           dt=0.02, cells=32)
    for s in sols:
        np.testing.assert_allclose(s.covariance(), theory.ou_covariance(s.time, TAU, D2, S_mix, 0.5),
                                   atol=2e-4)
        np.testing.assert_allclose(s.mean(), 0.0, atol=1e-6)
    assert abs(sols[-1].mass() - sols[0].mass()) < 1e-10


def test_3d_tensor_transient_matches_direct_moments():
    D3 = np.diag([0.5, 0.3, 0.4])
    D3[0, 1] = D3[1, 0] = -0.1
    S03 = np.diag([0.3, 0.2, 0.25])
    kw = dict(initial_mean=[0.2, 0.0, -0.1], dt=0.1, cells=6)
    t = [1.0]
    a = solve_transient(TAU, D3, S03, t, 0.3, solver="tensor", **kw)[0]
    b = solve_transient(TAU, D3, S03, t, 0.3, solver="direct", **kw)[0]
    # same discrete problem, two linear solvers: agreement to the GMRES tolerance
    np.testing.assert_allclose(a.dofs, b.dofs, atol=1e-8 * np.abs(b.dofs).max())


def test_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="initial_density"):
        solve_transient(TAU, D2, S0, [1.0], initial_density=lambda v: np.full(v.shape[:-1], np.nan))
    with pytest.raises(ValueError, match="initial_density"):    # far wider than the mesh
        solve_transient(TAU, D2, S0, [1.0], initial_density=lambda v: theory.gaussian_pdf(v, 100 * S0))
    with pytest.raises(ValueError, match="initial_covariance"):
        solve_transient(TAU, D2, [[1.0, 0.0], [0.0, -1.0]], [1.0])
    with pytest.raises(ValueError, match="D"):
        solve_transient(TAU, [[1.0, 2.0], [2.0, 1.0]], S0, [1.0])
    with pytest.raises(ValueError, match="times"):
        solve_transient(TAU, D2, S0, [1.0, 0.5])
    with pytest.raises(ValueError, match="scheme"):
        solve_transient(TAU, D2, S0, [1.0], scheme="rk4")
    with pytest.raises(ValueError, match="dt"):
        solve_transient(TAU, D2, S0, [1.0], dt=0.0)
