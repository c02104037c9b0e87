"""Kronecker-product assembly and the fast-diagonalisation solver against scikit-fem's nD assembly."""
import numpy as np
import pytest
import scipy.sparse as sp
from skfem import CellBasis

from ffs.kinetic import _checks, steady, tensor
from ffs.kinetic.mesh import build_mesh

TAU = 2.0


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("frame", ["principal", "axes"])
def test_kronecker_matrices_equal_skfem_assembly(n, frame):
    D = np.diag([0.5, 0.3, 0.4][:n])
    D[0, 1] = D[1, 0] = -0.1
    g, u = 0.4, np.linspace(0.1, -0.2, n)
    S = steady.expected_covariance(TAU, D, g)
    vm = build_mesh(S, _checks.steady_mean(TAU, g, u), cells=[3, 4, 5][:n], frame=frame, grading=1.0)
    basis = CellBasis(vm.mesh, vm.element, intorder=5)
    M, K = steady.assemble(basis, TAU, D, g, u)
    op = tensor.build_operator(vm, basis, TAU, D, _checks.drift_matrix(TAU, n, g), u)
    P = sp.csr_matrix((np.ones(basis.N), (op.perm, np.arange(basis.N))))
    assert abs(P.T @ op.stiffness() @ P - K).max() < 1e-13 * abs(K).max()
    assert abs(P.T @ op.mass() @ P - M).max() < 1e-13 * abs(M).max()


def test_fast_diagonalisation_inverts_the_separable_part():
    D = np.diag([0.5, 0.3])
    vm = build_mesh(TAU * D, cells=[6, 5])
    basis = CellBasis(vm.mesh, vm.element)
    op = tensor.build_operator(vm, basis, TAU, D, _checks.drift_matrix(TAU, 2, 0.0), np.zeros(2))
    # no shear, principal frame: P = K, so (M + 0.3 K)^-1 is exact
    fd = tensor.FastDiagonalisation(op, 1.0, 0.3)
    A = op.mass() + 0.3 * op.stiffness()
    r = np.random.default_rng(0).standard_normal(A.shape[0])
    assert np.linalg.norm(A @ fd.solve(r) - r) < 1e-10 * np.linalg.norm(r)


def test_conservation_identity_of_the_weak_form():
    """1^T K = 0: the test function 1 has zero gradient (mass conservation, module forms)."""
    D = np.array([[0.5, -0.2], [-0.2, 0.3]])
    for element in ("P1", "P2", "Q1", "Q2"):
        vm = build_mesh(TAU * D, element=element, cells=6)
        basis = CellBasis(vm.mesh, vm.element, intorder=5)
        M, K = steady.assemble(basis, TAU, D, 0.7, np.array([0.1, 0.2]))
        assert np.abs(np.ones(K.shape[0]) @ K).max() < 1e-12 * abs(K).max()
