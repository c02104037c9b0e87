"""A finite-element velocity distribution and what users read off it.

Moments are integrals of the finite-element function with a Gauss rule exact for the
polynomial integrands; values at arbitrary points use the structured-grid locator of
:mod:`ffs.kinetic.mesh` (zero outside the velocity domain). Wall units.
"""
from dataclasses import dataclass, field

import numpy as np
from skfem import CellBasis

from . import forms


def probe_matrix(basis, vmesh, v):
    """Sparse matrix P with (P @ dofs)[j] = f_h(v[:, j]); rows of points outside are zero."""
    from scipy.sparse import coo_matrix

    cells = vmesh.locate(v)
    ok = np.flatnonzero(cells >= 0)
    rows, cols, vals = [], [], []
    if ok.size:
        c = cells[ok]
        X = basis.mapping.invF(v[:, ok, None], tind=c)
        for k in range(basis.Nbfun):
            phi = np.asarray(basis.elem.gbasis(basis.mapping, X, k, tind=c)[0])
            rows.append(ok)
            cols.append(basis.element_dofs[k, c])
            vals.append(np.ravel(phi))
        rows, cols, vals = (np.concatenate(a) for a in (rows, cols, vals))
    return coo_matrix((vals, (rows, cols)), shape=(v.shape[1], basis.N)).tocsr()


@dataclass(frozen=True, eq=False, repr=False)
class KineticSolution:
    """The density f_h(v) at one time, on its :class:`ffs.kinetic.mesh.VelocityMesh`.

    Attributes
    ----------
    dofs : array
        Finite-element coefficients (nodal values for the Lagrange elements used here).
    vmesh : VelocityMesh
    basis : skfem.CellBasis
    time : float
        Time of this solution (``inf`` for a steady state).
    info : dict
        Discretisation facts: number of unknowns, element, wall time, ...
    """

    dofs: np.ndarray
    vmesh: object
    basis: object
    time: float = np.inf
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if not np.all(np.isfinite(self.dofs)):
            raise ValueError("dofs must be finite")
        self.dofs.setflags(write=False)

    @property
    def dim(self):
        return self.vmesh.dim

    def __repr__(self):
        """One line: dimension, time, unknowns, mass (not the arrays)."""
        t = "steady" if not np.isfinite(self.time) else f"t={self.time:.4g}"
        return f"KineticSolution(dim={self.dim}, {t}, dofs={self.dofs.size}, mass={self.mass():.6g})"

    def _integrate(self, functional, **extra):
        return float(functional.assemble(self.basis, f=self.basis.interpolate(self.dofs), **extra))

    def mass(self):
        """int f dv over the velocity domain (1 for a normalised density)."""
        return self._integrate(forms._moment0)

    def mean(self):
        """Mean velocity int v f dv / int f dv, shape (n,)."""
        n = self.dim
        m0 = self.mass()
        return np.array([self._integrate(forms.moment(tuple(int(i == k) for i in range(n))))
                         for k in range(n)]) / m0

    def covariance(self):
        """Central second moments int (v - mean)(v - mean)^T f dv / int f dv, shape (n, n)."""
        n = self.dim
        m0 = self.mass()
        mu = self.mean()
        S = np.empty((n, n))
        for i in range(n):
            for j in range(i, n):
                power = [0] * n
                power[i] += 1
                power[j] += 1
                S[i, j] = S[j, i] = self._integrate(forms.moment(tuple(power))) / m0 - mu[i] * mu[j]
        return S

    def pdf(self, v):
        """f_h at velocities ``v`` of shape (..., n); zero outside the velocity domain."""
        v = np.asarray(v, dtype=float)
        n = self.dim
        if v.shape[-1:] != (n,):
            raise ValueError(f"v must have shape (..., {n}), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError("v must be finite")
        flat = v.reshape(-1, n).T
        out = np.empty(flat.shape[1])
        chunk = 200_000
        for s in range(0, flat.shape[1], chunk):
            out[s:s + chunk] = probe_matrix(self.basis, self.vmesh, flat[:, s:s + chunk]) @ self.dofs
        return out.reshape(v.shape[:-1])

    def bounds(self):
        """(lower, upper) corners of the axis-aligned box enclosing the velocity domain."""
        n = self.dim
        corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * n, indexing="ij")).reshape(n, -1)
        pts = self.vmesh.centre[:, None] + self.vmesh.L @ (self.vmesh.extent * corners)
        return pts.min(axis=1), pts.max(axis=1)

    def marginal(self, axis, points=None, quadrature_points=None):
        """One-dimensional marginal density int f dv_(others) along velocity ``axis``.

        Parameters
        ----------
        axis : int
            0 (x), 1 (y) or 2 (z).
        points : 1-D array, optional
            Where to evaluate; 201 points across the domain by default.
        quadrature_points : int, optional
            Points per integrated direction of the composite trapezoid rule over the
            enclosing box (f_h vanishes outside the domain); default 8 per grid interval.

        Returns
        -------
        points, values : 1-D arrays
        """
        n = self.dim
        if not (isinstance(axis, (int, np.integer)) and 0 <= axis < n):
            raise ValueError(f"axis must be an integer in [0, {n - 1}], got {axis!r}")
        lo, hi = self.bounds()
        if points is None:
            points = np.linspace(lo[axis], hi[axis], 201)
        points = np.asarray(points, dtype=float)
        if points.ndim != 1 or not np.all(np.isfinite(points)):
            raise ValueError("points must be a finite 1-D array")
        if n == 1:
            return points, self.pdf(points[:, None])
        if quadrature_points is None:
            quadrature_points = 8 * max(nd.size - 1 for nd in self.vmesh.nodes_1d) + 1
        others = [k for k in range(n) if k != axis]
        grids = [np.linspace(lo[k], hi[k], int(quadrature_points)) for k in others]
        weights = [np.full(g.size, g[1] - g[0]) for g in grids]
        for w in weights:
            w[[0, -1]] *= 0.5
        W = weights[0] if len(weights) == 1 else np.multiply.outer(weights[0], weights[1])
        mesh = np.meshgrid(*grids, indexing="ij")
        out = np.empty(points.size)
        for j, s in enumerate(points):
            v = np.empty(mesh[0].shape + (n,))
            v[..., axis] = s
            for k, g in zip(others, mesh):
                v[..., k] = g
            out[j] = np.sum(W * self.pdf(v))
        return points, out

    def relative_l2(self, reference, intorder=None):
        """||f_h - f_ref||_2 / ||f_ref||_2 over the velocity domain.

        Parameters
        ----------
        reference : callable
            f_ref(v) for v of shape (..., n), returning shape (...).
        intorder : int, optional
            Gauss rule order (default 2 p + 2 for elements of order p).
        """
        if not callable(reference):
            raise ValueError("reference must be a callable f_ref(v) taking v of shape (..., n)")
        p = self.vmesh.order
        qb = CellBasis(self.vmesh.mesh, self.vmesh.element, intorder=intorder or 2 * p + 2)
        x = np.asarray(qb.global_coordinates())                 # (n, nel, nqp)
        ref = np.asarray(reference(np.moveaxis(x, 0, -1)), dtype=float)
        if ref.shape != x.shape[1:] or not np.all(np.isfinite(ref)):
            raise ValueError("reference must return finite values of shape v.shape[:-1]")
        f = qb.interpolate(self.dofs)
        num = forms.squared_difference.assemble(qb, f=f, ref=ref)
        den = forms.squared.assemble(qb, ref=ref)
        return float(np.sqrt(num / den))

    def most_negative(self):
        """The most negative value of f_h at its nodes and quadrature points (0 if none).

        Finite elements do not preserve positivity; this reports how far they miss.
        """
        at_q = np.asarray(self.basis.interpolate(self.dofs))
        return float(min(0.0, self.dofs.min(), at_q.min()))
