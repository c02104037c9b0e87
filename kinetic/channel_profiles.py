"""The solution f(y, v) of the channel solver: moments per cell, at any y, in bins, and the pdf
(the (y, v_y) marginal, or with ``pdf="full"`` the (y, v_x, v_y) marginal).

Cell values are the finite-volume averages over the cells (y_i, v_j) of the (y, v_y) marginal and of
its v_x, v_z moments g_ab (:mod:`ffs.kinetic.channel_moments`); velocity integrals use the midpoint
rule of the v_y cells. Binned moments
follow ``ffs.particles.run.sampling``: per bin, the second moments about the within-bin least-squares
line of v against y, C_ij - C_iy C_jy / C_yy, with C the covariance of (v, y) over the bin.
Wall units; index 0 = x, 1 = y, 2 = z.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from ffs.theory import cf

from . import channel_ops as ops

__all__ = ["ChannelSolution", "MOMENT_KEYS"]

MOMENT_KEYS = ("xx", "yy", "zz", "xy", "xz", "yz")   #: the component order of ffs.particles
_PAIRS = tuple(("xyz".index(k[0]), "xyz".index(k[1])) for k in MOMENT_KEYS)


@dataclass(frozen=True)
class ChannelSolution:
    """The solution of :func:`ffs.kinetic.channel_solution`.

    ``F`` (ny, nv): the (y, v_y) marginal in the cells (y_i, v_j), normalised to probability
    (sum_ij h dv F_ij = 1); :meth:`profiles` scales it to the particle units of ``ffs.particles``.
    ``raw`` = (n, int v f, int v v f) per y cell (see :meth:`raw_moments`). ``vx`` (solves with
    ``pdf="full"``): the centre c, width s and Hermite coefficients h_m of f in v_x
    (:mod:`ffs.kinetic.channel_hermite`), evaluated by :meth:`pdf` at (y, (v_x, v_y)).
    """
    grid: ops.VelocityGrid
    edges: np.ndarray
    F: np.ndarray
    raw: tuple
    tau_v: float
    ly: float
    flow: object = field(repr=False)
    info: dict = field(default_factory=dict)
    vx: tuple = field(default=None, repr=False)     # (c (ny,), s (ny,), h (M + 1, ny, nv)): pdf="full"

    @property
    def y(self):
        """(ny,) cell centres."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    @property
    def widths(self):
        """(ny,) cell widths in y."""
        return np.diff(self.edges)

    def mass(self):
        """Total probability, sum_i h_i int F_i dv (1 by construction of the bordered system)."""
        return float(np.sum(self.widths * (self.F @ self.grid.weights)))

    def wall_normal_flux(self):
        """(ny + 1,) discrete particle flux int v_y f dv at every cell face (0 for the steady state)."""
        return ops.wall_fluxes(self.grid, self.F, self.info.get("kappa", 1.0 / 3.0), self.info.get("boundary", "walls"))

    def raw_moments(self):
        """Per cell: n (ny,), int v_i f (ny, 3), int v_i v_j f (ny, 6) (xx yy zz xy xz yz); NaN where absent."""
        return self.raw

    def cell_moments(self):
        """Per cell: probability density n (ny,), mean velocity (ny, 3), <v'_i v'_j> (ny, 6)."""
        n, first, second = self.raw_moments()
        mean = first / n[:, None]
        cov = np.stack([second[:, k] / n - mean[:, i] * mean[:, j] for k, (i, j) in enumerate(_PAIRS)], -1)
        return n, mean, cov

    def moments(self, y):
        """n, mean (..., 3) and <v'_i v'_j> (..., 6) at any y inside the cell centres' range
        (linear interpolation between cell centres; constant in the half cells at the walls)."""
        y = np.asarray(y, dtype=float)
        if np.any((y < self.edges[0]) | (y > self.edges[-1])):
            raise ValueError(f"y must lie in [{self.edges[0]:g}, {self.edges[-1]:g}]")
        n, mean, cov = self.cell_moments()
        interp = lambda a: np.interp(y, self.y, a)   # noqa: E731
        return (interp(n), np.stack([interp(mean[:, c]) for c in range(3)], -1),
                np.stack([interp(cov[:, k]) for k in range(6)], -1))

    def _bilinear(self, y, v_y, tables):
        """Bilinear interpolation of (..., ny, nv) ``tables`` between the cell centres at (y, v_y)."""
        if np.any((y < self.edges[0]) | (y > self.edges[-1])):
            raise ValueError(f"y must lie in [{self.edges[0]:g}, {self.edges[-1]:g}]")
        ty = np.clip(np.interp(y, self.y, np.arange(self.y.size, dtype=float)), 0, self.y.size - 1)
        tv = np.interp(v_y, self.grid.nodes, np.arange(self.grid.size, dtype=float))
        i, j = np.minimum(ty.astype(int), self.y.size - 2), np.minimum(tv.astype(int), self.grid.size - 2)
        a, b = ty - i, tv - j
        F = tables
        f = ((1 - a) * ((1 - b) * F[..., i, j] + b * F[..., i, j + 1]) + a * ((1 - b) * F[..., i + 1, j] + b * F[..., i + 1, j + 1]))
        return np.where(np.abs(v_y) <= self.grid.faces[-1], f, 0.0)

    def marginal_pdf(self, y, v_y):
        """The (y, v_y) marginal f(y, v_y) = int f dv_x dv_z (probability per unit y and v_y), bilinear
        between cell centres; constant beyond the outermost centres, 0 outside the v_y range."""
        y, v = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(v_y, dtype=float))
        return self._bilinear(y, v, self.F)

    def sample(self, n, lx, lz, rng):
        """``n`` particles drawn from the solution, as (pos, vel) arrays of shape (n, 3): y and v_y
        from the (y, v_y) marginal, v_x Gaussian about its conditional mean given v_y (from U_p,
        T_xx, T_xy), v_z Gaussian (T_zz), x and z uniform in [0, lx) and [0, lz)."""
        p = np.maximum(self.widths[:, None] * self.grid.weights[None, :] * self.F, 0.0).ravel()  # tails: -1e-19
        cell = rng.choice(p.size, size=n, p=p / p.sum())
        i, j = np.divmod(cell, self.grid.size)
        y = self.edges[i] + rng.random(n) * self.widths[i]
        vy = self.grid.faces[j] + rng.random(n) * self.grid.weights[j]
        _, mean, cov = self.cell_moments()
        slope = cov[i, 3] / cov[i, 1]
        vx = mean[i, 0] + slope * vy + rng.standard_normal(n) * np.sqrt(np.maximum(cov[i, 0] - slope * cov[i, 3], 0.0))
        vz = rng.standard_normal(n) * np.sqrt(cov[i, 2])
        pos = np.column_stack([rng.random(n) * lx, y, rng.random(n) * lz])
        return pos, np.column_stack([vx, vy, vz])

    def pdf(self, y, v):
        """f at (y, v): with the v_x expansion (``pdf="full"``) v = (v_x, v_y) (shape (..., 2)) and f the
        (y, v_x, v_y) marginal (probability per unit y, v_x, v_y: the Hermite series of
        :mod:`ffs.kinetic.channel_hermite`, c, s and h_m interpolated between cell centres); without
        it v = v_y and f the (y, v_y) marginal (:meth:`marginal_pdf`)."""
        if self.vx is None:
            return self.marginal_pdf(y, v)
        v = np.asarray(v, dtype=float)
        if v.shape[-1:] != (2,):
            raise ValueError(f"v must have shape (..., 2) = (v_x, v_y) for the full pdf, got {v.shape}")
        from .channel_hermite import hermite_functions
        c, s, h = self.vx
        y, vx, vy = np.broadcast_arrays(np.asarray(y, dtype=float), v[..., 0], v[..., 1])
        cy, sy = np.interp(y, self.y, c), np.interp(y, self.y, s)
        coef = self._bilinear(y, vy, h)                                       # (M + 1,) + y.shape
        phi = hermite_functions((vx - cy) / sy, h.shape[0] - 1)
        powers = sy[None] ** -(np.arange(h.shape[0]).reshape((-1,) + (1,) * y.ndim) + 1.0)
        return np.sum(coef * powers * phi, axis=0)

    def vx_moments(self):
        """Per cell, from the v_x expansion: n, U_p, <v'_x v'_x>, <v'_x v'_y> (each (ny,)); compare with
        :meth:`cell_moments` (the moment hierarchy): equal to the discretisation error."""
        if self.vx is None:
            raise ValueError("vx_moments needs the v_x expansion: solve with pdf='full'")
        c, s, h = self.vx
        w, vy = self.grid.weights, self.grid.nodes
        q = lambda a, p=0: a @ (w * vy ** p)   # noqa: E731
        g10, g20 = c[:, None] * h[0] + h[1], (c * c + s * s)[:, None] * h[0] + 2.0 * c[:, None] * h[1] + 2.0 * h[2]
        n = q(h[0])
        mean = q(g10) / n
        return n, mean, q(g20) / n - mean ** 2, q(g10, 1) / n - mean * q(h[0], 1) / n

    def binned(self, edges):
        """Per bin of ``edges``: probability P_b, mean (nb, 3), moments about the within-bin line
        (nb, 6). Each cell's content is spread uniformly over the cell."""
        edges = np.asarray(edges, dtype=float)
        n, first, second = self.raw_moments()
        h = self.widths
        nb = edges.size - 1
        acc = np.zeros((nb, 1 + 3 + 6 + 3 + 2))
        for b in range(nb):
            lo = np.clip(self.edges[:-1], edges[b], edges[b + 1])
            hi = np.clip(self.edges[1:], edges[b], edges[b + 1])
            frac = (hi - lo) / h
            yb, length = 0.5 * (lo + hi), hi - lo
            wgt = frac * h
            acc[b, 0] = wgt @ n
            acc[b, 1:4] = wgt @ np.nan_to_num(first, nan=0.0)
            acc[b, 4:10] = wgt @ np.nan_to_num(second, nan=0.0)
            acc[b, 10:13] = (wgt * yb) @ np.nan_to_num(first, nan=0.0)
            acc[b, 13] = (wgt * yb) @ n
            acc[b, 14] = (wgt * (yb * yb + length * length / 12.0)) @ n
        return _bin_statistics(acc, np.isnan(first[0]), np.isnan(second[0]))

    def profiles(self, bins=40, n_particles=1.0):
        """xarray.Dataset with the variables of ``ffs.particles.run.simulate(cfg).profiles`` over ``bins``
        uniform bins of [0, ly] (the bins of the simulator, wall layers of width d/2 included), plus
        the cell values over ``y_point`` (``point_density``, ``point_mean_v*``, ``point_moment_*``);
        the CF attributes of :mod:`ffs.theory.cf`, as on the simulator's profiles."""
        if int(bins) != bins or bins < 1:
            raise ValueError(f"bins must be an integer >= 1, got {bins!r}")
        if not (np.isfinite(n_particles) and n_particles > 0):
            raise ValueError(f"n_particles must be > 0, got {n_particles!r}")
        edges = np.linspace(0.0, self.ly, int(bins) + 1)
        centres = 0.5 * (edges[1:] + edges[:-1])
        width = np.diff(edges)
        prob, mean, mom = self.binned(edges)
        U, D = _flow_values(self.flow, centres, self.edges)
        data = {"counts": (("y",), n_particles * prob, {"comment": "expected particles per bin in one snapshot"}),
                "concentration": (("y",), n_particles * prob / width), "density": (("y",), prob * self.ly / width),
                "fluid_U": (("y",), U)}
        for c, name in enumerate("xyz"):
            data[f"mean_v{name}"] = (("y",), mean[:, c])
        for k, key in enumerate(MOMENT_KEYS):
            data[f"moment_{key}"] = (("y",), mom[:, k])
        for key, (i, j) in zip(MOMENT_KEYS[:4], _PAIRS[:4]):
            data[f"fluid_D_{key}"] = (("y",), D[:, i, j])
        n, cmean, cov = self.cell_moments()
        data["point_density"] = (("y_point",), n * self.ly)
        for c, name in enumerate("xyz"):
            data[f"point_mean_v{name}"] = (("y_point",), cmean[:, c])
        for k, key in enumerate(MOMENT_KEYS):
            data[f"point_moment_{key}"] = (("y_point",), cov[:, k])
        coords = {"y": ("y", centres), "y_edge": ("y_edge", edges), "y_point": ("y_point", self.y),
                  "y_bounds": (("y", "nv"), np.stack([edges[:-1], edges[1:]], -1))}
        ds = xr.Dataset({k: xr.Variable(*v) for k, v in data.items()}, coords=coords)
        ds.attrs = {"Conventions": cf.CONVENTIONS, "source": "ffs.kinetic.solve_channel", "tau_v": self.tau_v,
                    "marginal": self.info.get("marginal", ""), "y_cells": self.F.shape[0], "n_dofs": int(self.F.size)}
        spheres = self.info.get("collisions")
        if spheres is not None:
            ds.attrs.update({"collisions": "ES-BGK hard spheres", "number_density": spheres.number_density,
                             "diameter": spheres.diameter, "restitution": spheres.restitution,
                             "iterations": int(self.info["iterations"]),
                             "factorisations": int(self.info["factorisations"]),
                             "fixed_point_change": float(self.info["change"]),
                             "converged": int(self.info["converged"])})
        return cf.decorate(ds)


def _bin_statistics(acc, no_first, no_second):
    with np.errstate(invalid="ignore", divide="ignore"):
        P = acc[:, 0]
        m = acc[:, 1:4] / P[:, None]
        raw = acc[:, 4:10] / P[:, None]
        ybar = acc[:, 13] / P
        cyy = acc[:, 14] / P - ybar * ybar
        cvy = acc[:, 10:13] / P[:, None] - m * ybar[:, None]
        mom = np.stack([raw[:, k] - m[:, i] * m[:, j] - cvy[:, i] * cvy[:, j] / cyy
                        for k, (i, j) in enumerate(_PAIRS)], -1)
    m[:, no_first] = np.nan
    mom[:, no_second] = np.nan
    empty = P <= 0
    m[empty], mom[empty] = np.nan, np.nan
    return P, m, mom


def _flow_values(flow, y, span):
    """U and D at the bin centres, clipped into the solved range [span[0], span[-1]]."""
    yc = np.clip(y, min(span[0], y.min()), max(span[-1], y.max()))
    try:
        return np.asarray(flow.mean_velocity(yc)), np.asarray(flow.diffusion(yc))
    except ValueError:
        yc = np.clip(y, span[0], span[-1])
        return np.asarray(flow.mean_velocity(yc)), np.asarray(flow.diffusion(yc))
