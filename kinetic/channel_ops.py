"""Discrete operators of the steady collisionless channel problems in (y, v_y) (docs/kinetic.md).

Each problem of the moment hierarchy (:mod:`ffs.kinetic.channel_moments`) has the form

    v_y dg/dy = d/dv_y [ v_y g / tau_v + D_yy(y) dg/dv_y ] - k g / tau_v + s(y, v_y),

a transport in y without diffusion in y. It is discretised by finite volumes in both directions
on a tensor grid of cells (y_i, v_j): in y uniform in xi of the map :func:`channel_map` (cells
clustered at the walls; the equation is written in xi, times dy/dxi, so it stays conservative), in
v_y the sinh map of :func:`velocity_grid` (cells clustered at v_y = 0), symmetric about 0:

- in y, the upwind-biased kappa-scheme: the flux v_y g at a face is reconstructed from the two
  cells upwind of it and the one downwind, the upwind side chosen by the sign of v_y of each
  velocity cell (third-order fluxes for kappa = 1/3, second order overall);
- in v_y, the Scharfetter-Gummel (exponential-fitting) flux of the drift-diffusion operator,
  J = (D / dv) [B(-z) g_j - B(z) g_(j+1)], z = b dv / D, b = -(v_j + v_(j+1)) / (2 tau_v),
  dv = v_(j+1) - v_j, B(z) = z / (e^z - 1), where |z| <= 1/2: second order there and exact for the
  local Gaussian (zero flux at f_(j+1) / f_j = exp(-(v_(j+1)^2 - v_j^2) / (2 tau_v D))); where the
  drift dominates (|z| > 1/2: most of the near-wall layer of the embedded flow, D_yy ~ y^4) SG
  degrades to the first-order upwind flux, so there the drift flux takes the upwind quadratic and
  the diffusion the central difference, second order; zero flux through the ends of the range;
- the specular walls f(v_y) = f(-v_y) at y = lo, hi through two ghost cells at each wall, the mirror
  images, cell by cell in v_y, of the cells inside; or periodic ghosts.

The net particle flux through every y face is then sum_j dv v_j g_j = 0 exactly: the operator in
v_y conserves mass, so the flux is the same through every face, and it vanishes at a wall.
Wall units.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["VelocityGrid", "velocity_grid", "channel_map", "stretched", "transport_matrix", "extended_transport", "drift_diffusion_matrix",
           "derivative_matrix", "wall_fluxes", "face_weights"]


@dataclass(frozen=True)
class VelocityGrid:
    """Cells of v_y on [-v_max, v_max], symmetric about v_y = 0 (an even number of cells)."""
    faces: np.ndarray          # (nv + 1,) cell boundaries

    @property
    def nodes(self):
        """(nv,) cell centres v_j."""
        return 0.5 * (self.faces[1:] + self.faces[:-1])

    @property
    def size(self):
        return self.faces.size - 1

    @property
    def weights(self):
        """Cell widths: int g dv_y = weights . g (midpoint rule)."""
        return np.diff(self.faces)


def stretched(t, grading):
    """Map of t in [-1, 1] onto itself, sinh(grading t) / sinh(grading): cells finer near 0."""
    return t if grading == 0 else np.sinh(grading * t) / np.sinh(grading)


def velocity_grid(v_max, cells, grading=0.0, fine=None, fraction=0.5):
    """``cells`` (even, >= 4) cells on [-v_max, v_max], symmetric about 0.

    ``fine`` None: uniform in t of v = v_max stretched(t, grading) (the sinh map). ``fine`` = v0 > 0:
    the mixed map, cell density in |v| proportional to (1 - q) / v_max + q / (asinh(v_max / v0)
    sqrt(v^2 + v0^2)), q = ``fraction``: half-uniform, half-logarithmic, cells of about v0 q-fold
    finer at 0, geometric growth from v0 up to where the uniform part takes over.
    """
    cells = int(cells)
    if cells < 4 or cells % 2:
        raise ValueError(f"v_cells must be an even integer >= 4, got {cells!r}")
    if not (np.isfinite(grading) and grading >= 0):
        raise ValueError(f"v_grading must be a finite number >= 0, got {grading!r}")
    if fine is None:
        faces = v_max * stretched(np.linspace(-1.0, 1.0, cells + 1), grading)
        faces[cells // 2] = 0.0
        return VelocityGrid(faces)
    if not (np.isfinite(fine) and 0 < fine) or not 0.0 <= fraction < 1.0:
        raise ValueError(f"v_fine must be > 0 and v_fraction in [0, 1), got {fine!r}, {fraction!r}")
    t = np.linspace(0.0, 1.0, cells // 2 + 1)
    total = np.arcsinh(v_max / fine)
    T = lambda v: (1.0 - fraction) * v / v_max + fraction * np.arcsinh(v / fine) / total   # noqa: E731
    lo, hi = np.zeros_like(t), np.full_like(t, v_max)
    for _ in range(60):                                        # bisection: T is increasing
        mid = 0.5 * (lo + hi)
        below = T(mid) < t
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    pos = 0.5 * (lo + hi)
    pos[0], pos[-1] = 0.0, v_max
    return VelocityGrid(np.concatenate([-pos[::-1], pos[1:]]))


def channel_map(lo, hi, cells, grading, boundary):
    """Cell edges in y, uniform in xi in [0, 1] of y = lo + L (xi - a sin(2 pi xi) / (2 pi)), a = grading:
    cells (1 - a) / (1 + a) times finer at the walls than at the centre, the mirror image at each wall."""
    if not (np.isfinite(grading) and 0.0 <= grading < 1.0):
        raise ValueError(f"y_grading must lie in [0, 1), got {grading!r}")
    if boundary != "walls" and grading != 0.0:
        raise ValueError("y_grading must be 0 with boundary='periodic'")
    xi = np.linspace(0.0, 1.0, cells + 1)
    return lo + (hi - lo) * (xi - grading * np.sin(2.0 * np.pi * xi) / (2.0 * np.pi))


def _bernoulli(z):
    """B(z) = z / (e^z - 1), B(0) = 1; B(+inf) = 0 (z is finite here)."""
    with np.errstate(over="ignore", invalid="ignore"):
        b = z / np.expm1(z)
    return np.where(np.abs(z) < 1e-12, 1.0, b)


def _upwind_drift(grid):
    """(cols (3, nf), weights (3, nf), ok (nf,)): the quadratic through the far-upwind, upwind and
    downwind centres of each interior face, evaluated at the face; upwind is away from v_y = 0 (the
    drift -v_y / tau_v points to 0). ``ok`` is False where the far-upwind cell lies outside the range."""
    v, x = grid.nodes, grid.faces[1:-1]
    nv, j = grid.size, np.arange(grid.size - 1)
    pos = x > 0
    cols = np.stack([np.where(pos, j + 2, j - 1), np.where(pos, j + 1, j), np.where(pos, j, j + 1)])
    ok = (cols[0] >= 0) & (cols[0] < nv)
    cols[0] = np.clip(cols[0], 0, nv - 1)
    p = v[cols]
    w = np.ones_like(p)
    for a in range(3):
        for b in range(3):
            if a != b:
                with np.errstate(divide="ignore", invalid="ignore"):
                    w[a] *= np.where(ok, (x - p[b]) / (p[a] - p[b]), 0.0)
    return cols, np.where(ok, w, 0.0), ok


def drift_diffusion_matrix(grid, tau_v, D_yy, switch=0.5):
    """Block diagonal over the y cells of -int_cell d/dv_y (v_y g / tau_v + D_yy dg/dv_y), D_yy (ny,) >= 0
    at the cell centres. Face fluxes J = -(v g / tau_v + D dg/dv): Scharfetter-Gummel where the cell
    Peclet number |z| = |v| dv / (tau_v D) <= ``switch`` (exact for the local Gaussian), elsewhere the
    drift from the upwind quadratic (:func:`_upwind_drift`) and the central diffusion flux, second
    order where the drift dominates (SG is first order there: the upwind flux). ``switch`` = inf:
    Scharfetter-Gummel everywhere."""
    ny, nv = D_yy.size, grid.size
    v = grid.nodes
    dv = np.diff(v)                                                              # centre to centre
    b = np.broadcast_to(-0.5 * (v[1:] + v[:-1]) / tau_v, (ny, nv - 1))          # exact for the Gaussian
    D = np.broadcast_to(D_yy[:, None], b.shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = b * dv / D
        small = ~np.isfinite(z) | (np.abs(z) > 600.0)                           # upwind limit
        alpha = np.where(small, np.maximum(b, 0.0), D / dv * _bernoulli(-np.where(small, 0.0, z)))
        beta = np.where(small, -np.minimum(b, 0.0), D / dv * _bernoulli(np.where(small, 0.0, z)))
    cols, w, ok = _upwind_drift(grid)
    high = (~np.isfinite(z) | (np.abs(z) > switch)) & ok[None, :]
    drift = -grid.faces[1:-1] / tau_v
    j = np.arange(nv - 1)
    # J_(j+1/2) = sum_c coef_c g_c; row j gets +J_(j+1/2), row j + 1 gets -J_(j+1/2)
    terms = [(j, np.where(high, D / dv, alpha)), (j + 1, np.where(high, -D / dv, -beta))]
    terms += [(cols[k], np.where(high, drift * w[k], 0.0)) for k in range(3)]
    base = (np.arange(ny) * nv)[:, None]
    rows, cs, vals = [], [], []
    for col, coef in terms:
        for shift, sign in ((0, 1.0), (1, -1.0)):
            rows.append((base + j + shift).ravel())
            cs.append((base + col).ravel())
            vals.append(sign * np.broadcast_to(coef, b.shape).ravel())
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cs))), shape=(ny * nv, ny * nv))


def derivative_matrix(grid):
    """int_cell dg/dv_y = g(upper face) - g(lower face), face values interpolated linearly between
    the centres, g = 0 at the ends of the range."""
    v, f = grid.nodes, grid.faces[1:-1]
    t = (f - v[:-1]) / (v[1:] - v[:-1])            # face j + 1/2: (1 - t) g_j + t g_(j+1)
    n = grid.size
    P = sp.csr_matrix((np.concatenate([1 - t, t]), (np.r_[np.arange(n - 1), np.arange(n - 1)],
                                                     np.r_[np.arange(n - 1), np.arange(1, n)])), shape=(n - 1, n))
    up = sp.csr_matrix((np.ones(n - 1), (np.arange(n - 1), np.arange(n - 1))), shape=(n, n - 1))
    down = sp.csr_matrix((np.ones(n - 1), (np.arange(1, n), np.arange(n - 1))), shape=(n, n - 1))
    return ((up - down) @ P).tocsr()


def face_weights(kappa):
    """Weights of the upwind-biased reconstruction at a face: (far upwind, upwind, downwind)."""
    return np.array([-(1.0 - kappa) / 4.0, 1.0 - kappa / 2.0, (1.0 + kappa) / 4.0])


def _divergence(ny, h, kappa):
    """(Dp, Dm): ny x (ny + 4) maps of the extended cells (two ghosts each side) to the flux
    divergence (Phi_{i+1/2} - Phi_{i-1/2}) / h, for the v_y > 0 and the v_y < 0 cells."""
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


def _extension(grid, ny, boundary):
    """(ny + 4) Nv x ny Nv map from the cells to the extended cells (ghosts included)."""
    nv = grid.size
    eye = sp.identity(nv, format="csr")
    if boundary == "walls":
        edge = sp.csr_matrix(eye[np.arange(nv)[::-1]])             # v_y -> -v_y
        src = {0: 1, 1: 0, ny + 2: ny - 1, ny + 3: ny - 2}
    else:
        edge = eye
        src = {0: ny - 2, 1: ny - 1, ny + 2: 0, ny + 3: 1}
    ghosts = sp.csr_matrix((np.ones(4), (list(src), list(src.values()))), shape=(ny + 4, ny))
    inner = sp.csr_matrix((np.ones(ny), (np.arange(2, ny + 2), np.arange(ny))), shape=(ny + 4, ny))
    return (sp.kron(inner, eye) + sp.kron(ghosts, edge)).tocsr()


def extended_transport(grid, ny, h, kappa):
    """The y-flux divergence acting on the extended cells: (ny Nv, (ny + 4) Nv)."""
    vy = grid.nodes * grid.weights
    Vp, Vm = sp.diags(np.maximum(vy, 0.0)), sp.diags(np.minimum(vy, 0.0))
    Dp, Dm = _divergence(ny, h, kappa)
    return (sp.kron(Dp, Vp, format="csr") + sp.kron(Dm, Vm, format="csr")).tocsr()


def transport_matrix(grid, ny, h, kappa, boundary):
    """The y-flux divergence of all cells, ghost cells eliminated: (ny Nv, ny Nv)."""
    return (extended_transport(grid, ny, h, kappa) @ _extension(grid, ny, boundary)).tocsr()


def wall_fluxes(grid, F, kappa, boundary):
    """Net wall-normal flux sum_j dv v_j (reconstructed g)_j at every face (ny + 1,) of F (ny, Nv)."""
    ny = F.shape[0]
    ext = (_extension(grid, ny, boundary) @ F.ravel()).reshape(ny + 4, -1)
    vy = grid.nodes * grid.weights
    a = face_weights(kappa)
    out = np.empty(ny + 1)
    for j in range(ny + 1):
        up = a[0] * ext[j] + a[1] * ext[j + 1] + a[2] * ext[j + 2]
        down = a[0] * ext[j + 3] + a[1] * ext[j + 2] + a[2] * ext[j + 1]
        out[j] = np.sum(np.maximum(vy, 0.0) * up + np.minimum(vy, 0.0) * down)
    return out
