"""The radial balance (5.2) by upwind DG against theory.radial_pdf (eq. 5.16)."""
import numpy as np
import pytest

from ffs import theory
from ffs.kinetic import solve_radial

T_XX = 4.30                                                    # Table 3, run 1
TAU = 223.2


@pytest.mark.parametrize("eps", [0.2148, 0.5, 1.0, 2.5])
def test_against_radial_pdf(eps):
    sol = solve_radial(T_XX, eps, TAU)
    # measured L1(2 pi v dv) errors 1e-3 - 2.5e-3 at the defaults (P2, 48 + 8/decade)
    assert sol.relative_l1() < 5e-3
    assert sol.mean_square() == pytest.approx(theory.radial_mean_square(T_XX, eps), rel=1e-6)
    assert abs(sol.mass() - 1.0) < 1e-8
    assert sol.most_negative() > -1e-3


def test_mass_identity_is_exact():
    """sum of the element balances with g = 1: 2 pi int v f_h = (tau/eps) 2 pi int v N_in (discrete)."""
    from skfem import LinearForm
    eps = 0.3
    sol = solve_radial(T_XX, eps, TAU, cells=6, per_decade=1)

    @LinearForm
    def influx(g, w):
        return theory.radial_influx(w.x[0], T_XX, eps, TAU) * w.x[0] * g

    rate = 2 * np.pi * influx.assemble(sol.basis).sum()
    assert sol.mass() == pytest.approx(TAU / eps * rate, rel=1e-12)


@pytest.mark.parametrize("order", [1, 2])
def test_observed_order(order):
    errs = [solve_radial(T_XX, 0.5, TAU, order=order, cells=12 * k, per_decade=2 * k).relative_l1()
            for k in (2, 4)]
    observed = np.log2(errs[0] / errs[1])
    assert observed > order + 1 - 0.3, (errs, observed)       # L1 error ~ h^(p+1)


def test_independent_of_tau():
    a, b = solve_radial(T_XX, 0.4, 1.0), solve_radial(T_XX, 0.4, 500.0)
    np.testing.assert_allclose(a.dofs, b.dofs, rtol=1e-9)


def test_pdf_values_match_between_nodes():
    sol = solve_radial(T_XX, 0.5, TAU)
    v = np.linspace(0.5, 8.0, 20)
    # pointwise: P2 DG at the defaults is within 1 % where f has fallen by 1e9
    np.testing.assert_allclose(sol.pdf(v), theory.radial_pdf(v, T_XX, 0.5), rtol=1e-2)


@pytest.mark.parametrize("kwargs, name", [
    (dict(T_xx=-1.0), "T_xx"), (dict(eps=0.0), "eps"), (dict(tau_v=np.inf), "tau_v"),
    (dict(extent=2.0), "extent"), (dict(order=3), "order"), (dict(cells=0), "cells"),
])
def test_bad_input(kwargs, name):
    args = dict(T_xx=T_XX, eps=0.2, tau_v=TAU)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        solve_radial(**args)
