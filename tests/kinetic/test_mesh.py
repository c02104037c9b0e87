"""Covariance-aligned meshes and the structured point locator."""
import numpy as np
import pytest
from scipy.stats import norm

from ffs.kinetic.mesh import build_mesh, tail_mass

S = np.array([[2.0, -0.6], [-0.6, 0.5]])


@pytest.mark.parametrize("element", ["P1", "P2", "Q1", "Q2"])
@pytest.mark.parametrize("frame", ["principal", "axes"])
def test_locate_finds_the_containing_element(element, frame):
    vm = build_mesh(S, [0.3, -0.1], element=element, cells=[5, 7], extent=5.0, frame=frame, grading=1.0)
    rng = np.random.default_rng(0)
    z = rng.uniform(-5.0, 5.0, size=(2, 400))
    v = vm.centre[:, None] + vm.L @ z
    e = vm.locate(v)
    assert np.all(e >= 0)
    # independent check: the reference coordinates of v in element e lie in the reference cell
    from skfem import CellBasis
    basis = CellBasis(vm.mesh, vm.element)
    X = basis.mapping.invF(v[:, :, None], tind=e)[:, :, 0]
    tol = 1e-9
    if element.startswith("Q"):
        assert np.all((X >= -tol) & (X <= 1 + tol))
    else:
        assert np.all(X >= -tol) and np.all(X.sum(axis=0) <= 1 + tol)
    assert np.all(vm.locate(v + 100.0) == -1)


def test_box_covers_extent_standard_deviations():
    vm = build_mesh(S, element="Q1", cells=4, extent=5.0, frame="principal")
    w, Q = np.linalg.eigh(S)
    for k in range(2):
        tip = 5.0 * np.sqrt(w[k]) * Q[:, k] * (1 - 1e-9)
        assert vm.locate(tip[:, None])[0] >= 0
        assert vm.locate(1.01 * tip[:, None])[0] == -1


def test_tail_mass_bound():
    # the union bound is exact in 1-D: 2 (1 - Phi(R))
    assert tail_mass(4.0, 1) == pytest.approx(2 * norm.sf(4.0), rel=1e-12)
    with pytest.raises(ValueError, match="extent"):
        build_mesh(S, extent=3.5)
    with pytest.raises(ValueError, match="grading"):
        build_mesh(S, grading=-1.0)
    with pytest.raises(ValueError, match="frame"):
        build_mesh(S, frame="diagonal")
