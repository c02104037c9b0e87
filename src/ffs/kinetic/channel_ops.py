"""Discrete operators of the steady collisionless channel equation in (y, v) (docs/kinetic.md).

The equation (eq. 2.1 without collisions, steady, homogeneous in x and z)

    v_y df/dy = d/dv_i [ (v_i - U_i(y)) f / tau_v ] + D_ij(y) d2f/dv_i dv_j

is discretised by finite volumes in y (cell averages F_i, upwind-biased kappa-scheme fluxes,
one velocity node at a time) times continuous P2/Q2 finite elements in v on a uniform tensor
grid (scikit-fem assembles the one-dimensional matrices; the velocity operators are Kronecker
products of them). Per y cell

    (Phi_{i+1/2} - Phi_{i-1/2}) / h + K(y_i) F_i = 0,   K_ab = (grad phi_a, (v - U) phi_b) / tau_v
                                                              + (grad phi_a, D grad phi_b),

with the transport matrix V = diag(w v_y) lumped by the nodal (Simpson) quadrature w, so that the
flux splits exactly into V+ (v_y > 0) and V- (v_y < 0) and each node is upwinded by the sign of its
v_y. The specular wall f(v_y) = f(-v_y) enters through ghost cells: the mirror images, node by
node, of the cells inside. Wall units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from skfem import BilinearForm, ElementLineP2, MeshLine, Basis

__all__ = ["VelocityGrid", "velocity_grid", "transport_matrix", "extended_transport", "source_matrix",
           "wall_fluxes", "AXES"]

#: Velocity axes of each marginal (the index of an axis is the component: 0 = x, 1 = y, 2 = z).
AXES = {"xy": (0, 1), "yz": (1, 2), "y": (1,)}


@BilinearForm
def _mass(u, v, w):
    return u * v


@BilinearForm
def _stiffness(u, v, w):
    return u.grad[0] * v.grad[0]


@BilinearForm
def _derivative(u, v, w):
    """G_ab = (phi_a', phi_b): the test function differentiated."""
    return v.grad[0] * u


@BilinearForm
def _moment_derivative(u, v, w):
    """(phi_a', v phi_b)."""
    return v.grad[0] * w.x[0] * u


@dataclass(frozen=True)
class Axis1D:
    """One velocity direction: sorted P2 nodes and the one-dimensional matrices on them."""
    nodes: np.ndarray
    weights: np.ndarray        # nodal quadrature (row sums of the mass matrix)
    M: sp.csr_matrix
    S: sp.csr_matrix
    G: sp.csr_matrix
    Gv: sp.csr_matrix


def axis_1d(lo, hi, cells):
    """P2 elements on ``cells`` uniform intervals of [lo, hi], nodes in increasing order."""
    mesh = MeshLine(np.linspace(lo, hi, cells + 1))
    basis = Basis(mesh, ElementLineP2(), intorder=6)
    order = np.argsort(basis.doflocs[0])
    mats = [form.assemble(basis).tocsr()[order][:, order] for form in (_mass, _stiffness, _derivative,
                                                                       _moment_derivative)]
    M, S, G, Gv = mats
    return Axis1D(basis.doflocs[0][order], np.asarray(M.sum(axis=1)).ravel(), M, S, G, Gv)


@dataclass(frozen=True)
class VelocityGrid:
    """Tensor P2 grid over the velocity axes of a marginal; node index = C order over ``axes``."""
    axes: tuple
    lines: tuple               # Axis1D per axis
    cells: tuple

    @property
    def shape(self):
        return tuple(a.nodes.size for a in self.lines)

    @property
    def size(self):
        return int(np.prod(self.shape))

    def kron(self, per_axis):
        """Kronecker product over the axes of ``per_axis[p]`` (the mass matrix where None)."""
        out = None
        for p, line in enumerate(self.lines):
            m = per_axis.get(p, line.M)
            out = m if out is None else sp.kron(out, m, format="csr")
        return out

    def nodes(self, component):
        """(size,) velocity component ``component`` (0, 1, 2) at every node."""
        p = self.axes.index(component)
        grids = np.meshgrid(*[a.nodes for a in self.lines], indexing="ij")
        return grids[p].ravel()

    @property
    def weights(self):
        w = self.lines[0].weights
        for a in self.lines[1:]:
            w = np.kron(w, a.weights)
        return w

    def y_mirror(self):
        """Permutation taking each node to the one with v_y reversed (the grid is symmetric in v_y)."""
        idx = np.arange(self.size).reshape(self.shape)
        return np.flip(idx, axis=self.axes.index(1)).ravel()

    def x_shift(self, steps):
        """(source index, valid) for f(v_x) <- f(v_x - steps * node spacing); off-grid sources drop."""
        idx = np.arange(self.size).reshape(self.shape)
        p = self.axes.index(0)
        n = self.shape[p]
        j = np.arange(n) - steps
        valid = (j >= 0) & (j < n)
        src = np.take(idx, np.clip(j, 0, n - 1), axis=p)
        ok = np.broadcast_to(valid.reshape([-1 if q == p else 1 for q in range(len(self.shape))]), self.shape)
        return src.ravel(), ok.ravel()


def velocity_grid(axes, bounds, cells):
    """A :class:`VelocityGrid`: ``bounds[p] = (lo, hi)`` and ``cells[p]`` intervals per axis."""
    lines = tuple(axis_1d(lo, hi, int(c)) for (lo, hi), c in zip(bounds, cells))
    return VelocityGrid(tuple(axes), lines, tuple(int(c) for c in cells))


def source_matrix(grid, tau_v, U, D):
    """Block-diagonal K over the y cells: U (Ny,) and D (Ny, 3, 3) at the cell centres."""
    ny = U.size
    pos = {c: p for p, c in enumerate(grid.axes)}
    blocks = [(np.full(ny, 1.0 / tau_v), grid.kron({p: grid.lines[p].Gv}))
              for p in range(len(grid.axes))]
    if 0 in pos:
        blocks.append((-U / tau_v, grid.kron({pos[0]: grid.lines[pos[0]].G})))
    for a in grid.axes:
        for b in grid.axes:
            p, q = pos[a], pos[b]
            if p == q:
                term = grid.kron({p: grid.lines[p].S})
            elif p < q:
                term = grid.kron({p: grid.lines[p].G, q: grid.lines[q].G.T.tocsr()})
            else:
                continue
            coef = D[:, a, b]
            blocks.append((coef, term))
            if p != q:
                blocks.append((coef, grid.kron({p: grid.lines[p].G.T.tocsr(), q: grid.lines[q].G})))
    K = None
    for coef, term in blocks:
        if np.all(coef == 0.0):
            continue
        part = sp.kron(sp.diags(coef), term, format="csr")
        K = part if K is None else K + part
    return K.tocsr()


def face_weights(kappa):
    """Weights of the upwind-biased reconstruction at a face: (far upwind, upwind, downwind)."""
    return np.array([-(1.0 - kappa) / 4.0, 1.0 - kappa / 2.0, (1.0 + kappa) / 4.0])


def _divergence(ny, h, kappa):
    """(Dp, Dm): ny x (ny + 4) maps of the extended cells (two ghosts each side) to the flux
    divergence (Phi_{i+1/2} - Phi_{i-1/2}) / h, for the v_y > 0 and the v_y < 0 nodes."""
    a = face_weights(kappa)
    Dp, Dm = np.zeros((ny, ny + 4)), np.zeros((ny, ny + 4))
    for j in range(ny + 1):                     # face j between cells j - 1 and j (ext j + 1, j + 2)
        up = {j: a[0], j + 1: a[1], j + 2: a[2]}        # ext indices of cells j-2, j-1, j
        down = {j + 3: a[0], j + 2: a[1], j + 1: a[2]}  # cells j+1, j, j-1
        for row, sign in ((j - 1, 1.0), (j, -1.0)):
            if 0 <= row < ny:
                for e, c in up.items():
                    Dp[row, e] += sign * c / h
                for e, c in down.items():
                    Dm[row, e] += sign * c / h
    return sp.csr_matrix(Dp), sp.csr_matrix(Dm)


def _extension(grid, ny, boundary, shift_steps):
    """(ny + 4) Nv x ny Nv map from the cells to the extended cells (ghosts included)."""
    nv = grid.size
    eye = sp.identity(nv, format="csr")
    if boundary == "walls":
        mirror = sp.csr_matrix(eye[grid.y_mirror()])
        lo, hi = mirror, mirror
        src = {0: 1, 1: 0, ny + 2: ny - 1, ny + 3: ny - 2}
    elif shift_steps == 0:
        lo, hi = eye, eye
        src = {0: ny - 2, 1: ny - 1, ny + 2: 0, ny + 3: 1}
    else:
        s, ok = grid.x_shift(shift_steps)
        hi = sp.csr_matrix((ok.astype(float), (np.arange(nv), s)), shape=(nv, nv))   # f(y + L) = f(y, v_x - SL)
        s, ok = grid.x_shift(-shift_steps)
        lo = sp.csr_matrix((ok.astype(float), (np.arange(nv), s)), shape=(nv, nv))
        src = {0: ny - 2, 1: ny - 1, ny + 2: 0, ny + 3: 1}
    inner = sp.csr_matrix((np.ones(ny), (np.arange(2, ny + 2), np.arange(ny))), shape=(ny + 4, ny))
    below = sp.csr_matrix(([1.0, 1.0], ([0, 1], [src[0], src[1]])), shape=(ny + 4, ny))
    above = sp.csr_matrix(([1.0, 1.0], ([ny + 2, ny + 3], [src[ny + 2], src[ny + 3]])), shape=(ny + 4, ny))
    return (sp.kron(inner, eye) + sp.kron(below, lo) + sp.kron(above, hi)).tocsr()


def extended_transport(grid, ny, h, kappa):
    """The y-flux divergence acting on the extended cells: (ny Nv, (ny + 4) Nv)."""
    vy = grid.nodes(1) * grid.weights
    Vp, Vm = sp.diags(np.maximum(vy, 0.0)), sp.diags(np.minimum(vy, 0.0))
    Dp, Dm = _divergence(ny, h, kappa)
    return (sp.kron(Dp, Vp, format="csr") + sp.kron(Dm, Vm, format="csr")).tocsr()


def transport_matrix(grid, ny, h, kappa, boundary, shift_steps=0):
    """The y-flux divergence of all cells, ghost cells eliminated: (ny Nv, ny Nv)."""
    ext = _extension(grid, ny, boundary, shift_steps)
    return (extended_transport(grid, ny, h, kappa) @ ext).tocsr()


def wall_fluxes(grid, F, h, kappa, boundary, shift_steps=0):
    """Net wall-normal flux sum_a w_a v_ya (reconstructed f)_a at every face (ny + 1,) of F (ny, Nv)."""
    ny = F.shape[0]
    ext = (_extension(grid, ny, boundary, shift_steps) @ F.ravel()).reshape(ny + 4, -1)
    vy = grid.nodes(1) * grid.weights
    a = face_weights(kappa)
    out = np.empty(ny + 1)
    for j in range(ny + 1):
        up = a[0] * ext[j] + a[1] * ext[j + 1] + a[2] * ext[j + 2]
        down = a[0] * ext[j + 3] + a[1] * ext[j + 2] + a[2] * ext[j + 1]
        out[j] = np.sum(np.maximum(vy, 0.0) * up + np.minimum(vy, 0.0) * down)
    return out
