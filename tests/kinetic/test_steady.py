"""Steady states of kinetic.solve_steady against the closed forms of ffs.theory."""
import numpy as np
import pytest

from ffs import theory
from ffs.kinetic import solve_steady

TAU = 2.0
D2 = np.array([[0.5, -0.2], [-0.2, 0.3]])                     # D_xy != 0
TAU3 = 223.2                                                   # section 3.1 validation tensor
D3 = np.array([[210.34, -17.40, 0.0], [-17.40, 4.46, 0.0], [0.0, 0.0, 31.51]]) / TAU3 ** 2


def _gauss(T, mean=None):
    m = np.zeros(len(T)) if mean is None else mean
    return lambda v: theory.gaussian_pdf(v - m, T)


@pytest.mark.parametrize("n, D, cells, tol", [
    (1, np.array([[0.5]]), 48, 1e-4),
    (2, D2, 48, 1e-4),
])
def test_default_gaussian_1d_2d(n, D, cells, tol):
    sol = solve_steady(TAU, D, cells=cells)
    T = theory.temperature(TAU, D)
    # Q2, h ~ 0.1-0.4 sd: the observed error is ~7e-5; 1e-4 is the performance goal
    assert sol.relative_l2(_gauss(T)) < tol
    assert abs(sol.mass() - 1.0) < 1e-12                       # bordered constraint
    np.testing.assert_allclose(sol.covariance(), T, atol=1e-6 * np.abs(T).max())
    np.testing.assert_allclose(sol.mean(), 0.0, atol=1e-9)


def test_paper_tensor_3d():
    sol = solve_steady(TAU3, D3, cells=12)                     # tensor solver (auto in 3-D)
    T = theory.temperature(TAU3, D3)
    assert sol.info["solver"] == "tensor"
    # 12 cells of Q2 give 4.9e-3 (24 cells, the default, give 6.3e-4); order-3 error
    assert sol.relative_l2(_gauss(T), intorder=5) < 6e-3
    np.testing.assert_allclose(sol.covariance(), T, atol=2e-3 * np.abs(T).max())
    assert abs(sol.mass() - 1.0) < 1e-12


@pytest.mark.parametrize("solver", ["direct", "tensor"])
def test_shear_2d_against_shear_temperature(solver):
    g = 0.5
    T = theory.shear_temperature(TAU, D2, g)
    sol = solve_steady(TAU, D2, g, cells=32, solver=solver)
    # The sheared steady state is still Gaussian (linear drift); error of Q2 at 32 cells ~2e-4
    assert sol.relative_l2(_gauss(T)) < 5e-4
    np.testing.assert_allclose(sol.covariance(), T, atol=1e-5 * np.abs(T).max())


def test_shear_3d_paper_tensor_against_shear_temperature():
    g = 10.06 / TAU3                                          # St_gamma of Table 3, run 1
    T = theory.shear_temperature(TAU3, D3, g)
    sol = solve_steady(TAU3, D3, g, cells=10)
    # St_gamma = 10 stretches T_xx by ~3x; Q2 on 10 cells: covariance within 1 % of the largest entry
    np.testing.assert_allclose(sol.covariance(), T, atol=1e-2 * np.abs(T).max())
    assert sol.relative_l2(_gauss(T), intorder=5) < 2e-2
    assert sol.info["iterations"] > 0                          # GMRES really ran (shear couples axes)


def test_direct_and_tensor_solvers_agree():
    a = solve_steady(TAU, D2, 0.3, u=[0.1, -0.2], cells=12, solver="direct")
    b = solve_steady(TAU, D2, 0.3, u=[0.1, -0.2], cells=12, solver="tensor")
    # the same discrete problem: agreement to the GMRES tolerance
    np.testing.assert_allclose(a.dofs, b.dofs, atol=1e-9 * np.abs(a.dofs).max())


def test_mean_velocity_u_shifts_the_gaussian():
    u = np.array([0.3, -0.1])
    g = 0.2
    sol = solve_steady(TAU, D2, g, u=u, cells=24)
    # steady mean m solves (-I/tau - g e_x e_y^T) m + u/tau = 0
    A = -np.eye(2) / TAU
    A[0, 1] -= g
    m = np.linalg.solve(A, -u / TAU)
    np.testing.assert_allclose(sol.mean(), m, atol=1e-6)
    T = theory.shear_temperature(TAU, D2, g)
    assert sol.relative_l2(_gauss(T, m)) < 2e-3


@pytest.mark.parametrize("element, order, cells", [
    ("P1", 1, (12, 24)), ("Q1", 1, (12, 24)), ("P2", 2, (8, 16)), ("Q2", 2, (8, 16)),
])
def test_observed_convergence_order(element, order, cells):
    T = theory.temperature(TAU, D2)
    errs = [solve_steady(TAU, D2, element=element, cells=c, grading=0.0).relative_l2(_gauss(T))
            for c in cells]
    observed = np.log2(errs[0] / errs[1])
    # L2 error ~ h^(p+1): allow 0.3 below p + 1 for the pre-asymptotic range
    assert observed > order + 1 - 0.3, (element, errs, observed)


def test_most_negative_is_reported_and_small():
    coarse = solve_steady(TAU, D2, element="P1", cells=8, grading=0.0)
    # h = 1.5 sd: the P1 solution undershoots; the report is the minimum over nodes
    assert coarse.most_negative() <= min(coarse.dofs.min(), 0.0)
    assert coarse.most_negative() < 0.0
    fine = solve_steady(TAU, D2)                               # the defaults
    assert abs(fine.most_negative()) < 1e-6 * fine.dofs.max()


@pytest.mark.parametrize("kwargs, name", [
    (dict(D=[[1.0, 2.0], [2.0, 1.0]]), "D"),                  # indefinite
    (dict(D=[[1.0, 0.1], [0.2, 1.0]]), "D"),                  # not symmetric
    (dict(tau_v=-1.0), "tau_v"),
    (dict(D=[[1.0]], shear_rate=0.1), "shear_rate"),
    (dict(extent=3.0), "extent"),                              # cuts the Gaussian off
    (dict(element="P3"), "element"),
    (dict(cells=1), "cells"),
    (dict(u=[0.0]), "u"),
    (dict(solver="lu"), "solver"),
])
def test_bad_input_names_the_argument(kwargs, name):
    args = dict(tau_v=TAU, D=D2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        solve_steady(**args)


def test_solution_repr_is_one_short_line():
    from ffs import kinetic

    sol = kinetic.solve_steady(2.0, [[0.5]])
    text = repr(sol)
    assert "\n" not in text and len(text) < 120 and text.startswith("KineticSolution(dim=1, steady")
    assert f"mass={sol.mass():.6g}" in text
