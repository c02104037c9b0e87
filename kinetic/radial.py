"""Section 5.1: the radial balance (5.2) for f(v_r), solved by upwind discontinuous Galerkin.

Equation (5.2) with the collisional source and loss of ffs/theory/radial.py:

    -(1/(tau_v v)) d(v^2 f)/dv = N_in(v) - (eps/tau_v) f,   0 < v <= V,   (v = v_r)

with the measure v dv (probability 2 pi v f dv). Drag carries probability toward v = 0
(characteristic speed -v/tau_v), so V is an inflow boundary (no probability enters from
v > V) and v = 0 an outflow point where the drag flux v^2 f vanishes.

Weak form. On each element (a, b), for a polynomial test function g, the drag flux is
taken from upwind (the element on the right):

    -(1/tau_v) [g(b-) b^2 f(b+) - g(a+) a^2 f(a+)] + (1/tau_v) (v^2 f, g') + (eps/tau_v) (v f, g)
        = (N_in v, g),

with f(V+) = 0. Summed with g = 1 the flux terms telescope, so 2 pi int v f_h dv =
(tau_v / eps) 2 pi int_0^V v N_in dv (= 1 up to the influx beyond V, < 1e-15 for the
default V): mass is conserved to round-off, element by element.

Singularity. The exact solution (theory.radial_pdf) behaves as C v^(eps-2) as v -> 0
(docs/theory.md corrects the printed log form of eq. 5.21), so f is not square
integrable with the measure v dv when eps < 1. The mesh is graded geometrically toward 0
(``per_decade`` elements per decade of v down to v_min = sqrt(T_xx) 10^(-decades)) and
uniform above sqrt(T_xx); errors are measured in L1 with the measure 2 pi v dv (the total
variation distance of the two probability distributions), which is finite for every eps.
"""
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve
from skfem import BilinearForm, CellBasis, ElementDG, ElementLineP1, ElementLineP2, LinearForm, MeshLine

from ffs import theory
from ffs.theory.validation import positive


def radial_nodes(T_xx, eps, *, extent=6.0, cells=24, per_decade=4, decades=None):
    """Mesh nodes: 0, a geometric part on [v_min, sqrt T], a uniform part on [sqrt T, V].

    ``decades`` defaults to min(100, 10 / eps): the probability below v_min is then
    about (v_min / sqrt T)^eps = 1e-10 for eps >= 0.1, 10^(-100 eps) below (it is still
    exactly accounted for by the first element, only not resolved inside it). The cap
    keeps v_min^2 far from floating-point underflow.
    """
    s = np.sqrt(T_xx)
    if decades is None:
        decades = min(100.0, 10.0 / eps)
    n_geo = max(1, int(np.ceil(decades * per_decade)))
    geo = s * np.logspace(-decades, 0.0, n_geo + 1)
    uni = np.linspace(s, extent * s, int(cells) + 1)
    return np.concatenate([[0.0], geo[:-1], uni])


@dataclass(frozen=True, eq=False)
class RadialSolution:
    """f_h(v_r) of eq. (5.2) on its mesh (piecewise polynomial, discontinuous)."""

    dofs: np.ndarray
    basis: object
    T_xx: float
    eps: float
    tau_v: float
    info: dict = field(default_factory=dict)

    def _integral(self, weight_power):
        b = self.basis
        x = np.asarray(b.global_coordinates())[0]
        f = np.asarray(b.interpolate(self.dofs))
        return float(np.sum(2 * np.pi * x ** weight_power * f * b.dx))

    def mass(self):
        """2 pi int v f dv (eq. 5.17: 1)."""
        return self._integral(1)

    def mean_square(self):
        """<v_r^2> = 2 pi int v^3 f dv (compare theory.radial_mean_square)."""
        return self._integral(3) / self.mass()

    def pdf(self, v):
        """f_h at speeds v (1-D array, 0 <= v <= V; the right-hand trace at element ends)."""
        v = np.atleast_1d(np.asarray(v, dtype=float))
        p = self.basis.mesh.p[0]
        if v.ndim != 1 or np.any(v < 0) or np.any(v > p[-1]) or not np.all(np.isfinite(v)):
            raise ValueError(f"v must be a 1-D array of speeds in [0, {p[-1]:.6g}]")
        e = np.clip(np.searchsorted(p, v, side="right") - 1, 0, p.size - 2)
        X = self.basis.mapping.invF(v[None, :, None], tind=e)
        out = np.zeros(v.size)
        for k in range(self.basis.Nbfun):
            phi = np.asarray(self.basis.elem.gbasis(self.basis.mapping, X, k, tind=e)[0])
            out += np.ravel(phi) * self.dofs[self.basis.element_dofs[k, e]]
        return out

    def relative_l1(self, reference=None):
        """2 pi int abs(f_h - f_ref) v dv / (2 pi int abs(f_ref) v dv); f_ref = theory.radial_pdf by default."""
        b = self.basis
        x = np.asarray(b.global_coordinates())[0]
        ref = (theory.radial_pdf(x, self.T_xx, self.eps) if reference is None
               else np.asarray(reference(x), dtype=float))
        f = np.asarray(b.interpolate(self.dofs))
        return float(np.sum(np.abs(f - ref) * x * b.dx) / np.sum(np.abs(ref) * x * b.dx))

    def most_negative(self):
        """Most negative value of 2 pi v^2 f_h (probability per unit ln v) at quadrature points.

        f itself grows like v^(eps-2) toward 0, so its values there carry no scale; the
        density in ln v is bounded and comparable across the whole mesh. 0 if none.
        """
        b = self.basis
        x = np.asarray(b.global_coordinates())[0]
        f = np.asarray(b.interpolate(self.dofs))
        return float(min(0.0, np.min(2 * np.pi * x ** 2 * f)))


def solve_radial(T_xx, eps, tau_v=1.0, *, order=2, extent=6.0, cells=48, per_decade=8,
                 decades=None, intorder=None):
    """Solve eq. (5.2) for the radial velocity density f(v_r) (module doc).

    Parameters
    ----------
    T_xx : float
        Streamwise mean square velocity of the colliding particles (eq. 5.1), > 0.
    eps : float
        Collision parameter of eq. (5.15), > 0 (tau_v / collision time).
    tau_v : float
        Viscous relaxation time; f does not depend on it (it scales both sides of 5.2).
    order : {1, 2}
        Polynomial degree of the discontinuous elements.
    extent : float
        V = extent sqrt(T_xx); the influx beyond V is below exp(-extent^2) relative.
    cells, per_decade, decades
        Uniform elements on [sqrt T, V]; geometric elements per decade below sqrt T;
        number of decades (see :func:`radial_nodes`).

    Returns
    -------
    RadialSolution

    Examples
    --------
    >>> sol = solve_radial(1.0, 0.3)
    >>> round(sol.mass(), 10)
    1.0
    """
    T, e, tau = (float(positive(x, name)) for x, name in ((T_xx, "T_xx"), (eps, "eps"), (tau_v, "tau_v")))
    if order not in (1, 2):
        raise ValueError(f"order must be 1 or 2, got {order!r}")
    if not (np.isfinite(extent) and extent >= 4.0):
        raise ValueError(f"extent must be >= 4 (V = extent sqrt(T_xx)) or the domain cuts the distribution off, got {extent!r}")
    for name, val in (("cells", cells), ("per_decade", per_decade)):
        if int(val) != val or val < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {val!r}")
    nodes = radial_nodes(T, e, extent=extent, cells=cells, per_decade=per_decade, decades=decades)
    mesh = MeshLine(nodes)
    elem = ElementDG(ElementLineP1() if order == 1 else ElementLineP2())
    basis = CellBasis(mesh, elem, intorder=intorder or 2 * order + 3)

    @BilinearForm
    def volume(f, g, w):
        x = w.x[0]
        return (x ** 2 * f * g.grad[0] + e * x * f * g) / tau

    @LinearForm
    def source(g, w):
        x = w.x[0]
        return theory.radial_influx(x, T, e, tau) * x * g

    A = volume.assemble(basis).tocoo()
    rhs = source.assemble(basis)
    # local dof at the left / right end of each element (Lagrange nodes at the vertices)
    locs = basis.doflocs[0][basis.element_dofs]                     # (Nbfun, nel)
    a, b = mesh.p[0, mesh.t[0]], mesh.p[0, mesh.t[1]]
    left = basis.element_dofs[np.argmin(np.abs(locs - a), axis=0), np.arange(mesh.t.shape[1])]
    right = basis.element_dofs[np.argmin(np.abs(locs - b), axis=0), np.arange(mesh.t.shape[1])]
    rows = np.concatenate([A.row, left, right[:-1]])
    cols = np.concatenate([A.col, left, left[1:]])
    vals = np.concatenate([A.data, a ** 2 / tau, -b[:-1] ** 2 / tau])
    S = sp.csr_matrix((vals, (rows, cols)), shape=A.shape)
    f = spsolve(S.tocsc(), rhs)
    info = {"n_dofs": int(basis.N), "elements": int(mesh.t.shape[1]), "order": order,
            "V": float(nodes[-1]), "v_min": float(nodes[1])}
    return RadialSolution(dofs=f, basis=basis, T_xx=T, eps=e, tau_v=tau, info=info)
