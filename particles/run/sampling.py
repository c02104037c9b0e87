"""Sampling of particle snapshots: wall-normal profiles, core moments and core histograms.

Definitions (docs/configuration.md has the full text):

- Profiles: uniform bins of y. Per bin b, over all snapshots, the count n_b, the mean
  velocity m_b = <v>_b and the second moments of the fluctuation v' about the local mean:
  the time-averaged least-squares line of v against y inside the bin, so that
  <v'_i v'_j>_b = C_ij - C_iy C_jy / C_yy with C the covariance of (v, y) in the bin.
  (The plain bin-mean form C_ij would add (dm/dy)^2 h^2 / 12 for a bin of width h: 0.5
  of tau_v D for a uniform shear of 1 and h = 2.5; the line removes it. Bins with fewer
  than three samples, or no spread in y, use C_ij.)
- Core moments: the same per-bin moments over ``core_bins`` bins of the centre core, pooled
  with weights n_b, i.e. sum_b n_b <v'_i v'_j>_b / sum_b n_b.
- Core histograms: of w = v - (a + b (y - y_ref)), a linear reference profile fitted to the
  core-bin means of a pilot pass (the second half of the warm-up), per component and
  w_r = sqrt(w_y^2 + w_z^2).

Snapshots are taken by the caller (``simulate`` takes one every ``sample_every`` steps).
Wall units throughout.
"""
from __future__ import annotations

import math

import numpy as np

from ffs.particles._files import cf as _cf
from ffs.particles._files.ncgroup import Group
from ffs.particles._kernels.sampling import _bin_moments
from ffs.flow.tensor import KEYS as MOMENT_KEYS
from ffs.flow.tensor import PAIRS as _PAIRS

__all__ = ["BinnedMoments", "CoreHistograms", "TimeSeries", "MOMENT_KEYS", "linear_fit"]


def _add_histograms(pos, vel, lo, hi, y_ref, ref_a, ref_b, h_lo, h_inv, hist, outside):
    """_kernels.sampling._core_histograms in NumPy (the same counts; not hot, and one kernel
    less to compile): of the particles with y in [lo, hi], w = v - (ref_a + ref_b (y - y_ref))
    and |w_yz| into the rows of ``hist``; a value outside its bins (or not finite) into ``outside``."""
    y = pos[:, 1]
    keep = (y >= lo) & (y <= hi)
    dy = y[keep] - y_ref
    v = vel[keep]
    w = [v[:, c] - (ref_a[c] + ref_b[c] * dy) for c in range(3)]
    w.append(np.sqrt(w[1] * w[1] + w[2] * w[2]))
    m = hist.shape[1]
    for k in range(4):
        x = (w[k] - h_lo[k]) * h_inv[k]
        inside = (x >= 0.0) & (x < m)
        hist[k] += np.bincount(x[inside].astype(np.int64), minlength=m)[:m]
        outside[k] += x.size - np.count_nonzero(inside)


def _snapshot(pos, vel):
    """Read-only C-contiguous float64 views of a snapshot: the kernels compile once, for the
    State's read-only arrays, whatever arrays they are given."""
    pos = np.ascontiguousarray(pos, dtype=np.float64).view()
    vel = np.ascontiguousarray(vel, dtype=np.float64).view()
    if pos.ndim != 2 or pos.shape[1] != 3 or vel.shape != pos.shape:
        raise ValueError(f"pos and vel must both have shape (N, 3), got {pos.shape} and {vel.shape}")
    pos.flags.writeable = vel.flags.writeable = False
    return pos, vel


def _restore(dst, arrays, key):
    """Copy arrays[key] into the accumulator array dst (ValueError naming key on a mismatch)."""
    if key not in arrays:
        raise ValueError(f"{key} is missing")
    src = np.asarray(arrays[key])
    if src.shape != dst.shape or src.dtype != dst.dtype:
        raise ValueError(f"{key} has shape {src.shape} and dtype {src.dtype}, expected {dst.shape} and {dst.dtype}")
    dst[...] = src


def _central(counts, s1, s2, h):
    """From shifted sums: mean of w (..., 3), mean offset of y from the bin centre (...,) and
    the moments (..., 6) about the within-bin least-squares line; NaN where counts == 0."""
    n = counts.astype(np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        m = s1[..., :3] / n[..., None]
        me = s1[..., 3] / n
        cww = np.stack([s2[..., k] / n - m[..., i] * m[..., j] for k, (i, j) in enumerate(_PAIRS)], -1)
        cew = s2[..., 6:9] / n[..., None] - me[..., None] * m
        cee = s2[..., 9] / n - me * me
        ok = (n >= 3) & (cee > 1e-8 * h * h)
        trend = np.stack([cew[..., i] * cew[..., j] for i, j in _PAIRS], -1) / np.where(ok, cee, 1.0)[..., None]
        c = cww - np.where(ok[..., None], trend, 0.0)
    return m, me, c


def linear_fit(x, y, w):
    """Weighted least squares y ~ a + b (x - xbar); returns (a at x = x0 = weighted mean of x, b, x0).

    Points with w == 0 are ignored; needs two distinct x with w > 0.
    """
    x, y, w = (np.asarray(a, dtype=np.float64) for a in (x, y, w))
    keep = w > 0
    if np.unique(x[keep]).size < 2:
        raise ValueError("a linear fit needs at least two non-empty bins")
    x, y, w = x[keep], y[keep], w[keep]
    x0 = np.sum(w * x) / np.sum(w)
    dx = x - x0
    a = np.sum(w * y) / np.sum(w)
    b = np.sum(w * dx * (y - a)) / np.sum(w * dx * dx)
    return a, b, x0


class BinnedMoments:
    """Accumulate per-bin counts, mean velocities and second moments over uniform y bins.

    Parameters
    ----------
    lo, hi : float
        Range of y covered by the bins; particles outside are not counted.
    nbins : int
        Number of uniform bins.
    shift : (nbins, 3) array, optional
        Reference velocity subtracted per bin before summing (conditioning only; e.g. the
        fluid mean velocity at the bin centres). Zero by default.
    blocks : int
        Number of separate accumulators (time blocks for batch-means standard errors).

    Examples
    --------
    >>> bm = BinnedMoments(0.0, 2.0, 2)
    >>> bm.add([[0, 0.5, 0], [0, 0.7, 0], [0, 1.5, 0]], [[1, 0, 0], [3, 0, 0], [5, 0, 0]])
    >>> bm.mean()[:, 0], bm.moments()[:, 0]
    (array([2., 5.]), array([1., 0.]))
    """

    def __init__(self, lo, hi, nbins, shift=None, blocks=1):
        self.lo, self.hi = float(lo), float(hi)
        if not (np.isfinite(self.lo) and np.isfinite(self.hi) and self.hi > self.lo):
            raise ValueError(f"need finite lo < hi, got lo = {lo!r}, hi = {hi!r}")
        self.nbins = int(nbins)
        if self.nbins < 1:
            raise ValueError(f"nbins must be >= 1, got {nbins!r}")
        self.blocks = int(blocks)
        if self.blocks < 1:
            raise ValueError(f"blocks must be >= 1, got {blocks!r}")
        self.shift = np.zeros((self.nbins, 3)) if shift is None else np.ascontiguousarray(shift, dtype=np.float64)
        if self.shift.shape != (self.nbins, 3):
            raise ValueError(f"shift must have shape ({self.nbins}, 3), got {self.shift.shape}")
        self._counts = np.zeros((self.blocks, self.nbins), dtype=np.int64)
        self._s1 = np.zeros((self.blocks, self.nbins, 4))
        self._s2 = np.zeros((self.blocks, self.nbins, 10))
        self.snapshots = np.zeros(self.blocks, dtype=np.int64)

    @property
    def edges(self):
        return np.linspace(self.lo, self.hi, self.nbins + 1)

    @property
    def centres(self):
        e = self.edges
        return 0.5 * (e[1:] + e[:-1])

    @property
    def width(self):
        return (self.hi - self.lo) / self.nbins

    def _stats(self, per_block=False):
        if per_block:
            return self._counts, *_central(self._counts, self._s1, self._s2, self.width)
        return self.counts, *_central(self.counts, self._s1.sum(0), self._s2.sum(0), self.width)

    def add(self, pos, vel, block=0):
        """Add one snapshot (positions and velocities of shape (N, 3)) to time block ``block``."""
        pos, vel = _snapshot(pos, vel)
        if not 0 <= block < self.blocks:
            raise ValueError(f"block must be in [0, {self.blocks}), got {block!r}")
        _bin_moments(pos, vel, self.lo, self.hi, self.shift, self._counts[block], self._s1[block], self._s2[block])
        self.snapshots[block] += 1

    def arrays(self, prefix=""):
        """The accumulated sums as {prefix + name: array}: what :meth:`restore` takes back."""
        return {prefix + k: v for k, v in (("counts", self._counts), ("s1", self._s1), ("s2", self._s2),
                                           ("snapshots", self.snapshots))}

    def restore(self, arrays, prefix=""):
        """Set the sums to those of :meth:`arrays` (of an accumulator built the same way)."""
        for name, dst in self.arrays().items():
            _restore(dst, arrays, prefix + name)

    # per-bin results over all blocks
    @property
    def counts(self):
        """(nbins,) samples per bin, all blocks."""
        return self._counts.sum(0)

    def mean(self):
        """(nbins, 3) mean velocity per bin (NaN in empty bins)."""
        return self._stats()[1] + self.shift

    def mean_y(self):
        """(nbins,) mean y of the samples in each bin (NaN in empty bins)."""
        return self.centres + self._stats()[2]

    def moments(self):
        """(nbins, 6) <v'_i v'_j> about the local mean, in the order of MOMENT_KEYS (NaN if empty)."""
        return self._stats()[3]

    def pooled_moments(self, per_block=False):
        """Count-weighted average over bins of the per-bin moments: (6,), or (blocks, 6)."""
        n, _, _, c = self._stats(per_block)
        n = n.astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.nansum(c * n[..., None], axis=-2) / n.sum(-1)[..., None]

    def pooled_mean(self, per_block=False):
        """Mean velocity over all counted particles: (3,), or (blocks, 3)."""
        n, m, _, _ = self._stats(per_block)
        n = n.astype(np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.nansum((m + self.shift) * n[..., None], axis=-2) / n.sum(-1)[..., None]

    def slope(self, component=0, per_block=False):
        """d<v_i>/dy: least-squares fit (weights = counts) of the bin means against the bins' mean y."""
        n, m, me, _ = self._stats(per_block)
        y = self.centres + me
        v = (m + self.shift)[..., component]
        if not per_block:
            return linear_fit(y, v, n)[1]
        return np.array([linear_fit(y[k], v[k], n[k])[1] for k in range(self.blocks)])

    def reference(self):
        """Linear reference profile of the mean velocity: (a (3,), b (3,), y_ref) with v ~ a + b (y - y_ref)."""
        n, m, me, _ = self._stats()
        y = self.centres + me
        fits = [linear_fit(y, m[:, i] + self.shift[:, i], n) for i in range(3)]
        return np.array([f[0] for f in fits]), np.array([f[1] for f in fits]), fits[0][2]


    def to_group(self, flow, n_particles, ly):
        """The profiles over the bin centres ``y`` (docs/configuration.md): counts,
        concentration, density, mean_vx/vy/vz, fluid_U, moment_xx ... moment_yz and
        fluid_D_xx/yy/zz/xy of ``flow``; ``n_particles`` in the box of height ``ly`` sets the
        mean concentration of the density."""
        y = self.centres
        edges = self.edges
        width = np.diff(edges)
        counts = self.counts
        snaps = int(self.snapshots.sum())
        conc = counts / (snaps * width)
        mean = self.mean()
        mom = self.moments()
        D = flow.diffusion(y)
        data = {
            "counts": (("y",), counts, {"long_name": "particle samples per bin (all snapshots)"}),
            "concentration": (("y",), conc, {"long_name": "particles per unit y (integrates to N over [0, ly])"}),
            "density": (("y",), conc / (n_particles / ly),
                        {"long_name": "number density normalised by its mean N/(lx ly lz)"}),
            "mean_vx": (("y",), mean[:, 0], {"long_name": "mean particle velocity, x"}),
            "mean_vy": (("y",), mean[:, 1], {"long_name": "mean particle velocity, y"}),
            "mean_vz": (("y",), mean[:, 2], {"long_name": "mean particle velocity, z"}),
            "fluid_U": (("y",), flow.mean_velocity(y), {"long_name": "mean fluid velocity U(y)"}),
        }
        for k, key in enumerate(MOMENT_KEYS):
            data[f"moment_{key}"] = (("y",), mom[:, k],
                                     {"long_name": f"<v'_{key[0]} v'_{key[1]}> about the bin mean"})
        for key, (i, j) in zip(MOMENT_KEYS[:4], _PAIRS[:4]):
            data[f"fluid_D_{key}"] = (("y",), D[:, i, j], {"long_name": f"diffusion tensor D_{key}(y) of the flow"})
        g = Group()
        for name, (dims, values, attrs) in data.items():
            g.add(name, dims, values, attrs)
        g.add("y", "y", y, coord=True).add("y_edge", "y_edge", edges, coord=True)
        g.add("y_bounds", ("y", "nv"), np.stack([edges[:-1], edges[1:]], -1), coord=True)
        return _cf.decorate(g)


class CoreHistograms:
    """Histograms of the velocity fluctuation about a linear reference profile, over a y range.

    Parameters
    ----------
    lo, hi : float
        y range (the centre core).
    ref_a, ref_b : (3,) arrays, y_ref : float
        Reference mean velocity a + b (y - y_ref).
    sigma : (3,) array
        Standard deviations setting the ranges: w_i in [-width sigma_i, width sigma_i],
        w_r in [0, width sqrt(sigma_y^2 + sigma_z^2)].
    width : float
        Half-width of the ranges in standard deviations.
    nbins : int
        Bins per histogram.
    """

    NAMES = ("vx", "vy", "vz", "vr")

    def __init__(self, lo, hi, ref_a, ref_b, y_ref, sigma, width, nbins):
        self.lo, self.hi, self.y_ref = float(lo), float(hi), float(y_ref)
        self.ref_a = np.ascontiguousarray(ref_a, dtype=np.float64).reshape(3)
        self.ref_b = np.ascontiguousarray(ref_b, dtype=np.float64).reshape(3)
        sigma = np.asarray(sigma, dtype=np.float64).reshape(3)
        if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise ValueError(f"sigma must be finite and > 0, got {sigma}")
        self.nbins = int(nbins)
        half = float(width) * np.append(sigma, np.hypot(sigma[1], sigma[2]))
        self.h_lo = np.array([-half[0], -half[1], -half[2], 0.0])
        self.h_hi = half.copy()
        self.h_inv = self.nbins / (self.h_hi - self.h_lo)
        self.hist = np.zeros((4, self.nbins), dtype=np.int64)
        self.outside = np.zeros(4, dtype=np.int64)
        self.samples = 0

    def edges(self, k):
        return np.linspace(self.h_lo[k], self.h_hi[k], self.nbins + 1)

    def add(self, pos, vel):
        pos, vel = _snapshot(pos, vel)
        before = self.hist[0].sum() + self.outside[0]
        _add_histograms(pos, vel, self.lo, self.hi, self.y_ref, self.ref_a, self.ref_b, self.h_lo, self.h_inv,
                        self.hist, self.outside)
        self.samples += int(self.hist[0].sum() + self.outside[0] - before)

    def arrays(self, prefix=""):
        """The counts as {prefix + name: array}: what :meth:`restore` takes back."""
        return {prefix + "hist": self.hist, prefix + "outside": self.outside,
                prefix + "samples": np.array(self.samples, dtype=np.int64)}

    def restore(self, arrays, prefix=""):
        """Set the counts to those of :meth:`arrays` (of histograms built the same way)."""
        _restore(self.hist, arrays, prefix + "hist")
        _restore(self.outside, arrays, prefix + "outside")
        samples = np.zeros((), dtype=np.int64)
        _restore(samples, arrays, prefix + "samples")
        self.samples = int(samples)

    def pdf(self, k):
        """Probability density of variable k per unit of it (normalised by all core samples,
        so it integrates to the fraction inside the range)."""
        width = (self.h_hi[k] - self.h_lo[k]) / self.nbins
        return self.hist[k] / max(self.samples, 1) / width

    def to_group(self):
        """The histograms: pdf_* and counts_* over their own bin centres (and edges) for vx,
        vy, vz and vr, pdf_vr_2d = pdf_vr / (2 pi vr), the samples outside each range, the
        reference profile a + b (y - y_ref) and the number of core samples."""
        g = Group({"Conventions": _cf.CONVENTIONS,
                   "title": "core velocity distributions about the linear reference profile"})
        for k, name in enumerate(self.NAMES):
            e = self.edges(k)
            g.add(name, name, 0.5 * (e[1:] + e[:-1]), coord=True).add(f"{name}_edge", f"{name}_edge", e, coord=True)
            g.add(f"pdf_{name}", name, self.pdf(k)).add(f"counts_{name}", name, self.hist[k])
        g.add("pdf_vr_2d", "vr", self.pdf(3) / (2.0 * math.pi * g["vr"].values))
        g.add("outside", "variable", self.outside).add("variable", "variable", list(self.NAMES), coord=True)
        g.add("reference_a", "component", self.ref_a).add("reference_b", "component", self.ref_b)
        g.add("component", "component", ["x", "y", "z"], coord=True)
        g.add("reference_y", (), self.y_ref).add("core_samples", (), np.int64(self.samples))
        return _cf.decorate(g)


class TimeSeries:
    """Block averages over the sampling period: the core moments and mean v_x, the collision
    counts and the concentration in the bins at the two walls, per time block.

    Parameters
    ----------
    core : BinnedMoments
        Core bins with one block per time block (``core.blocks`` blocks).
    ly : float
        Channel height.
    wall_bin : float
        Width of the wall bins (the profile bin width).
    """

    def __init__(self, core, ly, wall_bin):
        self.core, self.ly, self.wall_bin = core, float(ly), float(wall_bin)
        self.collisions = np.zeros((core.blocks, 2), dtype=np.int64)
        self.wall = np.zeros((core.blocks, 2), dtype=np.int64)

    def add(self, pos, vel, block, collisions=(0, 0)):
        """One snapshot into time block ``block``, with the collisions (pp, pw) since the last one."""
        self.core.add(pos, vel, block=block)
        y = np.asarray(pos)[:, 1]
        self.wall[block] += (np.count_nonzero(y < self.wall_bin), np.count_nonzero(y >= self.ly - self.wall_bin))
        self.collisions[block] += np.asarray(collisions, dtype=np.int64)

    def arrays(self, prefix=""):
        """The sums as {prefix + name: array}, those of the core bins included."""
        return {**self.core.arrays(prefix + "core."), prefix + "collisions": self.collisions,
                prefix + "wall": self.wall}

    def restore(self, arrays, prefix=""):
        """Set the sums to those of :meth:`arrays` (of a series built the same way)."""
        self.core.restore(arrays, prefix + "core.")
        _restore(self.collisions, arrays, prefix + "collisions")
        _restore(self.wall, arrays, prefix + "wall")

    def to_group(self, edges):
        """Over ``time`` (block centres; ``edges`` (blocks + 1,) the block limits in time since the
        start of sampling): core_moment_xx ... core_moment_yz, core_mean_vx, collisions_pp,
        collisions_pw, concentration_wall_lower and concentration_wall_upper."""
        edges = np.asarray(edges, dtype=np.float64)
        snaps = np.maximum(self.core.snapshots, 1).astype(np.float64)
        mom = self.core.pooled_moments(per_block=True)
        g = Group()
        for i, k in enumerate(MOMENT_KEYS):
            g.add(f"core_moment_{k}", "time", mom[:, i])
        g.add("core_mean_vx", "time", self.core.pooled_mean(per_block=True)[:, 0])
        g.add("collisions_pp", "time", self.collisions[:, 0]).add("collisions_pw", "time", self.collisions[:, 1])
        conc = self.wall / (snaps[:, None] * self.wall_bin)
        g.add("concentration_wall_lower", "time", conc[:, 0]).add("concentration_wall_upper", "time", conc[:, 1])
        g.add("time", "time", 0.5 * (edges[1:] + edges[:-1]), coord=True)
        g.add("time_bounds", ("time", "nv"), np.stack([edges[:-1], edges[1:]], -1), coord=True)
        return _cf.decorate(g)
