"""Velocity-space meshes built from the expected covariance of the distribution.

The user gives physics (a covariance and a mean), not a mesh: the domain is the box
|z_k| <= extent in the scaled coordinates z = L^-1 (v - centre), where L L^T is the
covariance. With ``frame="principal"`` L = Q Lambda^(1/2) from the eigen-decomposition
S = Q Lambda Q^T, so the box is aligned with the principal axes of the covariance and
measured in standard deviations along each; with ``frame="axes"`` L = diag(sqrt(S_kk))
and the box is aligned with the velocity axes. The structured grid of the box is
uniform or graded (``grading`` > 0 clusters nodes toward the centre with a sinh map)
and is mapped affinely into velocity space, so every element is an affine image of a
reference square, cube or simplex and finite-element spaces keep their full order.

Velocities in wall units; index 0 = x (streamwise), 1 = y (wall-normal), 2 = z.
"""
from dataclasses import dataclass, field

import numpy as np
import skfem
from scipy.special import erfc

ELEMENTS = {
    # name: {n: (mesh class, element class)}
    "P1": {1: (skfem.MeshLine, skfem.ElementLineP1), 2: (skfem.MeshTri, skfem.ElementTriP1),
           3: (skfem.MeshTet, skfem.ElementTetP1)},
    "P2": {1: (skfem.MeshLine, skfem.ElementLineP2), 2: (skfem.MeshTri, skfem.ElementTriP2),
           3: (skfem.MeshTet, skfem.ElementTetP2)},
    "Q1": {1: (skfem.MeshLine, skfem.ElementLineP1), 2: (skfem.MeshQuad, skfem.ElementQuad1),
           3: (skfem.MeshHex, skfem.ElementHex1)},
    "Q2": {1: (skfem.MeshLine, skfem.ElementLineP2), 2: (skfem.MeshQuad, skfem.ElementQuad2),
           3: (skfem.MeshHex, skfem.ElementHex2)},
}
ORDER = {"P1": 1, "P2": 2, "Q1": 1, "Q2": 2}
FRAMES = ("principal", "axes")
#: Largest admissible (union-bound) probability of the expected Gaussian outside the box.
MAX_TAIL_MASS = 1e-5


def tail_mass(extent, n):
    """Union bound on the Gaussian probability outside |z_k| <= extent, k = 1..n.

    Each scaled coordinate z_k is a standard normal marginal (in either frame), so the
    probability outside the box is at most n * erfc(extent / sqrt 2).
    """
    return n * float(erfc(extent / np.sqrt(2.0)))


def _frame_matrix(S, frame):
    if frame == "axes":
        return np.diag(np.sqrt(np.diag(S)))
    lam, Q = np.linalg.eigh(S)
    if np.linalg.det(Q) < 0:          # keep det L > 0: element orientation is preserved
        Q[:, 0] = -Q[:, 0]
    return Q * np.sqrt(lam)


def graded_nodes(cells, extent, grading):
    """Nodes z_0 < ... < z_cells on [-extent, extent]; ``grading`` = 0 is uniform.

    z(s) = extent sinh(g s) / sinh(g) for s uniform on [-1, 1]: the spacing at the
    centre is smaller than at the edge by the factor cosh(g).
    """
    s = np.linspace(-1.0, 1.0, cells + 1)
    if grading == 0.0:
        return extent * s
    return extent * np.sinh(grading * s) / np.sinh(grading)


@dataclass(frozen=True, eq=False)
class VelocityMesh:
    """A structured mesh of the box abs(z) <= extent mapped to velocity space by v = c + L z.

    Attributes
    ----------
    mesh : skfem.Mesh
        The mapped mesh (nodes in velocity space).
    element : skfem.Element
    order : int
        Polynomial order p of the element (L2 error ~ h^(p+1)).
    centre, L : arrays of shape (n,), (n, n)
    nodes_1d : tuple of n arrays
        The grid lines in scaled coordinates z, one array per direction.
    """

    mesh: object
    element: object
    order: int
    centre: np.ndarray
    L: np.ndarray
    nodes_1d: tuple
    extent: float
    _cell_elements: np.ndarray = field(repr=False)

    @property
    def dim(self):
        return self.centre.size

    def to_scaled(self, v):
        """z = L^-1 (v - centre) for v of shape (n, m)."""
        return np.linalg.solve(self.L, v - self.centre[:, None])

    def locate(self, v):
        """Element index containing each column of v (shape (n, m)); -1 outside the domain.

        The structured grid makes this a search along each axis (np.searchsorted),
        followed by a barycentric test among the few simplices of the cell.
        """
        z = self.to_scaled(v)
        m = v.shape[1]
        inside = np.all(np.abs(z) <= self.extent * (1 + 1e-12), axis=0)
        cell = np.zeros(m, dtype=np.int64)
        stride = 1
        for k, nodes in enumerate(self.nodes_1d):
            i = np.clip(np.searchsorted(nodes, z[k], side="right") - 1, 0, nodes.size - 2)
            cell += stride * i
            stride *= nodes.size - 1
        candidates = self._cell_elements[cell]          # (m, k)
        if candidates.shape[1] == 1:
            found = candidates[:, 0]
        else:
            found = self._pick_simplex(v, candidates)
        return np.where(inside, found, -1)

    def _pick_simplex(self, v, candidates):
        p, t = self.mesh.p, self.mesh.t
        best = np.full(v.shape[1], -np.inf)
        found = candidates[:, 0].copy()
        for j in range(candidates.shape[1]):
            e = candidates[:, j]
            verts = p[:, t[:, e]]                        # (n, n+1, m)
            A = verts[:, 1:, :] - verts[:, :1, :]        # (n, n, m)
            lam = np.linalg.solve(np.moveaxis(A, -1, 0), (v - verts[:, 0, :]).T[..., None])[..., 0]
            score = np.minimum(lam.min(axis=1), 1.0 - lam.sum(axis=1))
            better = score > best
            best = np.where(better, score, best)
            found = np.where(better, e, found)
        return found


def build_mesh(covariance, centre=None, *, element="Q2", cells=24, extent=6.0, frame="principal",
               grading=0.0, L=None):
    """Mesh the box of ``extent`` standard deviations around ``centre`` (see module doc).

    Parameters
    ----------
    covariance : (n, n) array
        Expected covariance of the distribution, symmetric positive definite.
    centre : (n,) array, optional
        Expected mean (zero when omitted).
    element : {"P1", "P2", "Q1", "Q2"}
        Simplices (P) or tensor-product elements (Q) of order 1 or 2.
    cells : int or sequence of int
        Number of grid intervals along each direction.
    extent : float
        Half-width of the box in standard deviations; the expected Gaussian may have at
        most MAX_TAIL_MASS of its probability outside.
    frame : {"principal", "axes"}
    grading : float >= 0
        0 for a uniform grid; g > 0 refines the centre by the factor cosh(g).
    L : (n, n) array, optional
        The map z -> v directly (det L > 0); overrides ``frame`` (used by the transient
        solver to cover a moving, spreading distribution).

    Returns
    -------
    VelocityMesh
    """
    S = np.asarray(covariance, dtype=float)
    n = S.shape[0]
    c = np.zeros(n) if centre is None else np.asarray(centre, dtype=float).reshape(n)
    if element not in ELEMENTS:
        raise ValueError(f"element must be one of {sorted(ELEMENTS)}, got {element!r}")
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    cells = np.broadcast_to(np.asarray(cells), (n,))
    if not np.all(np.mod(cells, 1) == 0) or np.any(cells < 2):
        raise ValueError(f"cells must be integers >= 2, got {cells.tolist()}")
    extent = float(extent)
    if not np.isfinite(extent) or extent <= 0:
        raise ValueError(f"extent must be a finite number of standard deviations > 0, got {extent!r}")
    if tail_mass(extent, n) > MAX_TAIL_MASS:
        raise ValueError(
            f"extent = {extent:g} standard deviations cuts the distribution off: up to "
            f"{tail_mass(extent, n):.2g} of its probability lies outside the velocity domain "
            f"(at most {MAX_TAIL_MASS:g} allowed; use extent >= 5)")
    grading = float(grading)
    if not np.isfinite(grading) or grading < 0:
        raise ValueError(f"grading must be finite and >= 0, got {grading!r}")
    mesh_cls, elem_cls = ELEMENTS[element][n]
    nodes = tuple(graded_nodes(int(k), extent, grading) for k in cells)
    zmesh = mesh_cls(nodes[0]) if n == 1 else mesh_cls.init_tensor(*nodes)
    # which structured cell each element lies in (centroid search in z)
    zc = zmesh.p[:, zmesh.t].mean(axis=1)
    cell = np.zeros(zc.shape[1], dtype=np.int64)
    stride = 1
    for k, nd in enumerate(nodes):
        cell += stride * (np.searchsorted(nd, zc[k]) - 1)
        stride *= nd.size - 1
    order = np.argsort(cell, kind="stable")
    per_cell = zc.shape[1] // stride
    cell_elements = order.reshape(stride, per_cell)
    L = _frame_matrix(S, frame) if L is None else np.array(L, dtype=float)
    mesh = zmesh.__class__(c[:, None] + L @ zmesh.p, zmesh.t)
    for a in (c, L):
        a.setflags(write=False)
    return VelocityMesh(mesh=mesh, element=elem_cls(), order=ORDER[element], centre=c, L=L,
                        nodes_1d=nodes, extent=extent, _cell_elements=cell_elements)
