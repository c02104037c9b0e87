"""Kronecker-product assembly and a fast-diagonalisation solver for tensor (Q) elements.

On the structured box of :mod:`ffs.kinetic.mesh`, mapped affinely by v = c + L z, the
Q1/Q2 space is the tensor product of 1-D P1/P2 spaces in z, and every term of the
weak form of :mod:`ffs.kinetic.forms` is a Kronecker product of 1-D matrices:

    k(f, g) = |det L| [ sum_ij Dz_ij (d_j f, d_i g) - sum_ij Bz_ij (z_j f, d_i g) - sum_i b0_i (f, d_i g) ]

with Dz = L^-1 D L^-T, Bz = L^-1 A L, b0 = L^-1 (A c + u / tau_v), A the drift matrix
of :func:`ffs.kinetic._checks.drift_matrix`. The 1-D matrices are assembled by scikit-fem on
MeshLine; K is the sum of their Kronecker products (the same matrix scikit-fem builds
in n dimensions, up to round-off and the ordering of the unknowns).

Solver. The separable part P = sum_k m (x) .. (x) K_k (x) .. (x) m, with
K_k = Dz_kk s - Bz_kk (z f, g') - b0_k (f, g'), is diagonalised by the 1-D generalised
eigenproblems K_k V_k = m_k V_k Lambda_k (fast diagonalisation), so (alpha M + beta P)^-1
costs O(N n_1d). Without shear, in the principal frame Dz = I / tau_v, Bz = -I / tau_v and
P = K exactly; otherwise P^-1 preconditions GMRES on the remainder. The steady state is
f = f0 + g with f0 the null vector of P (a product of 1-D null vectors) and K g = -K f0
solved by GMRES with the pseudo-inverse of P, then normalised: no time-stepping.
"""
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, gmres
from skfem import BilinearForm, CellBasis, MeshLine
from skfem import ElementLineP1, ElementLineP2


@BilinearForm
def _m(f, g, w):
    return f * g


@BilinearForm
def _s(f, g, w):
    return f.grad[0] * g.grad[0]


@BilinearForm
def _dtrial(f, g, w):
    return f.grad[0] * g


@BilinearForm
def _dtest(f, g, w):
    return f * g.grad[0]


@BilinearForm
def _zdtest(f, g, w):
    return w.x[0] * f * g.grad[0]


@BilinearForm
def _zm(f, g, w):
    return w.x[0] * f * g


def _kron_all(mats):
    out = mats[0]
    for a in mats[1:]:
        out = sp.kron(out, a, format="csr")
    return out


@dataclass(frozen=True, eq=False)
class TensorOperator:
    """The 1-D ingredients of M and K and the permutation to scikit-fem's dof order."""

    one_d: tuple        # per axis: dict of 1-D sparse matrices
    Dz: np.ndarray
    Bz: np.ndarray
    b0: np.ndarray
    detL: float
    perm: np.ndarray    # perm[i] = Kronecker index of scikit-fem dof i

    @property
    def shape(self):
        return tuple(d["m"].shape[0] for d in self.one_d)

    def separable_1d(self, k):
        d = self.one_d[k]
        return (self.Dz[k, k] * d["s"] - self.Bz[k, k] * d["zdtest"] - self.b0[k] * d["dtest"]).toarray()

    def mass(self):
        return self.detL * _kron_all([d["m"] for d in self.one_d])

    def stiffness(self):
        """K in Kronecker order (see module doc)."""
        n = len(self.one_d)
        terms = []
        for i in range(n):
            for j in range(n):
                mats = [d["m"] for d in self.one_d]
                if i == j:
                    mats[i] = self.Dz[i, i] * self.one_d[i]["s"] - self.Bz[i, i] * self.one_d[i]["zdtest"]
                    terms.append(_kron_all(mats))
                    continue
                if self.Dz[i, j] != 0.0:
                    mats_d = list(mats)
                    mats_d[i] = self.one_d[i]["dtest"]
                    mats_d[j] = self.one_d[j]["dtrial"]
                    terms.append(self.Dz[i, j] * _kron_all(mats_d))
                if self.Bz[i, j] != 0.0:
                    mats_b = list(mats)
                    mats_b[i] = self.one_d[i]["dtest"]
                    mats_b[j] = self.one_d[j]["zm"]
                    terms.append(-self.Bz[i, j] * _kron_all(mats_b))
            if self.b0[i] != 0.0:
                mats = [d["m"] for d in self.one_d]
                mats[i] = self.one_d[i]["dtest"]
                terms.append(-self.b0[i] * _kron_all(mats))
        return self.detL * sum(terms[1:], terms[0]).tocsr()


def build_operator(vmesh, basis, tau_v, D, A, u):
    """The TensorOperator of the module doc for a Q1/Q2 VelocityMesh and its nD basis."""
    if vmesh.order not in (1, 2) or basis.elem.refdom.name not in ("Quadrilateral", "Hexahedral", "One-dimensional"):
        raise ValueError("the tensor solver needs tensor-product elements (element 'Q1' or 'Q2')")
    Linv = np.linalg.inv(vmesh.L)
    Dz = Linv @ D @ Linv.T
    Bz = Linv @ A @ vmesh.L
    b0 = Linv @ (A @ vmesh.centre + u / tau_v)
    # round-off of the change of frame must not create cross terms (exact zeros matter for speed)
    for a in (Dz, Bz):
        a[np.abs(a) < 1e-13 * np.max(np.abs(np.diag(a)))] = 0.0
    b0[np.abs(b0) < 1e-13 * np.max(np.abs(np.diag(Bz)))] = 0.0
    elem = ElementLineP1() if vmesh.order == 1 else ElementLineP2()
    one_d, locs = [], []
    for nodes in vmesh.nodes_1d:
        b1 = CellBasis(MeshLine(nodes), elem, intorder=2 * vmesh.order + 1)
        one_d.append({name: form.assemble(b1).tocsr() for name, form in
                      (("m", _m), ("s", _s), ("dtrial", _dtrial), ("dtest", _dtest),
                       ("zdtest", _zdtest), ("zm", _zm))})
        locs.append(b1.doflocs[0])
    z = vmesh.to_scaled(basis.doflocs)
    perm = np.zeros(basis.N, dtype=np.int64)
    for k, loc in enumerate(locs):
        order = np.argsort(loc)
        srt = loc[order]
        j = np.clip(np.searchsorted(srt, z[k]), 1, srt.size - 1)
        j = np.where(np.abs(srt[j - 1] - z[k]) < np.abs(srt[j] - z[k]), j - 1, j)
        if np.max(np.abs(srt[j] - z[k])) > 1e-8 * vmesh.extent:
            raise RuntimeError("degrees of freedom are not on the tensor grid")
        perm = perm * loc.size + order[j]
    return TensorOperator(one_d=tuple(one_d), Dz=Dz, Bz=Bz, b0=b0,
                          detL=abs(float(np.linalg.det(vmesh.L))), perm=perm)


class FastDiagonalisation:
    """(alpha M + beta P)^-1 for the separable part P of a TensorOperator (module doc).

    ``alpha = 0`` gives the pseudo-inverse of P: the mode with the zero eigenvalue in
    every direction (the null vector f0) is dropped.
    """

    def __init__(self, op, alpha, beta):
        self.shape = op.shape
        self.W, self.V, lam, self.null = [], [], [], []
        for k, d in enumerate(op.one_d):
            m = d["m"].toarray()
            w, V = sla.eig(op.separable_1d(k), m)
            self.V.append(V)
            self.W.append(np.linalg.solve(m @ V, np.eye(m.shape[0])))   # V^-1 m^-1
            lam.append(w)
            self.null.append(int(np.argmin(np.abs(w))))
        total = alpha * op.detL
        grid = np.zeros(self.shape, dtype=complex)
        for k, w in enumerate(lam):
            grid = grid + (beta * op.detL * w).reshape([-1 if j == k else 1 for j in range(len(lam))])
        grid = grid + total
        with np.errstate(divide="ignore"):
            inv = 1.0 / grid
        if alpha == 0:
            inv[tuple(self.null)] = 0.0
        self.inv = inv
        self.lam = lam

    def _apply_each(self, x, mats):
        X = x.reshape(self.shape).astype(complex)
        for k, A in enumerate(mats):
            X = np.moveaxis(np.tensordot(A, X, axes=(1, k)), 0, k)
        return X

    def solve(self, r):
        X = self._apply_each(r, self.W) * self.inv
        return np.real(self._apply_each(X.ravel(), self.V)).ravel()

    def null_vector(self):
        """Product of the 1-D null vectors: the null vector of P (unnormalised, real)."""
        vecs = [np.real(V[:, j]) for V, j in zip(self.V, self.null)]
        out = vecs[0]
        for v in vecs[1:]:
            out = np.multiply.outer(out, v)
        return out.ravel()


def steady_null_vector(op, rtol=1e-12, maxiter=20):
    """Normalised null vector of K (Kronecker order): f0 + g with K g = -K f0 (module doc).

    GMRES stops when ||K f|| <= rtol ||(|K| |f0|)||, a residual relative to the size of
    the terms that cancel. Returns (f, n_iterations, relative residual).
    """
    K = op.stiffness()
    c = op.mass() @ np.ones(K.shape[0])
    fd = FastDiagonalisation(op, 0.0, 1.0)
    f0 = fd.null_vector()
    f0 = f0 / (c @ f0)
    r = -(K @ f0)
    count = [0]

    def cb(_):
        count[0] += 1

    scale = np.linalg.norm(abs(K) @ np.abs(f0))
    if np.linalg.norm(r) <= rtol * scale:
        return f0, 0, float(np.linalg.norm(r) / scale)
    pre = LinearOperator(K.shape, matvec=fd.solve, dtype=float)
    g, info = gmres(K, r, M=pre, rtol=0.0, atol=rtol * scale, restart=100, maxiter=maxiter,
                    callback=cb, callback_type="pr_norm")
    f = f0 + g
    f = f / (c @ f)
    res = float(np.linalg.norm(K @ f) / scale)
    if info != 0 and res > 100 * rtol:
        raise RuntimeError(f"GMRES did not converge (residual {res:.2g}); use solver='direct'")
    return f, count[0], res
