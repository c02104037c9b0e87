"""The fluid seen by the particles: mean velocity U(y) and diffusion tensor D_ij(y).

A :class:`Flow` is a set of piecewise cubic polynomials in the wall-normal coordinate y,
for the seven components of :data:`COMPONENTS`, U then D_ij (U the mean fluid
streamwise velocity of eq. 2.9, D the velocity-space diffusion tensor of eqs. 2.4 and 2.6).
Profiles are interpolated by cubic splines in y as in section 3 (not-a-knot ends, the
spline of ``scipy.interpolate.CubicSpline``, computed by :mod:`._spline`); a uniform flow is
one interval with U linear (U = shear_rate (y - ly/2)) and D constant. :meth:`Flow.tables`
gives the ``(knots, coef)`` arrays the numba engine evaluates (layout in
docs/configuration.md and the engine contract).

Every Flow is checked when built: knots strictly increasing and covering [0, ly], values
finite, and D symmetric positive semi-definite everywhere in y: at every knot, on a grid of 16
points per interval, and where each of the seven principal minors of D (polynomials in y on
each interval) is least, which makes the check exact (a symmetric matrix is PSD exactly when
all its principal minors are >= 0). Eigenvalues down to -_PSD_RTOL max|D| count as zero: the
engine's Cholesky factor (``_kicks._chol3_psd``) gives a zero column for a pivot that is not
positive, so the covariance it draws differs from D by less than that there; a more negative
eigenvalue is an error naming the first bad y and the profile row. Values are bounded by
``BOUNDS["magnitude"]`` and a profile file by ``BOUNDS["profile_rows"]`` rows.

Wall units throughout.
"""
from __future__ import annotations

import csv
import os

import numpy as np

from .spline import spline_coefficients
from .tensor import KEYS, from_matrix, to_matrix

__all__ = ["Flow", "COMPONENTS", "as_flow"]

#: Order of the components in the tables.
COMPONENTS = ("U",) + tuple(f"D_{k}" for k in KEYS)
_REQUIRED = ("y", "U", "D_xx", "D_yy", "D_zz", "D_xy")
_OPTIONAL = ("D_xz", "D_yz")
_CHECK_POINTS = 16      # points per interval (after the knot) of the PSD check between knots
_PSD_RTOL = 1e-8        # eigenvalues above -_PSD_RTOL * max|D| count as zero
_NETCDF_EXT = (".nc", ".nc4", ".cdf", ".h5", ".hdf5")
#: Bounds of a flow, each with its reason (docs/configuration.md, "Bounds"; the simulator's
#: parameters take them over).
BOUNDS = {
    "length": 1e9,            # knots and channel widths <= 1e9
    "magnitude": 1e100,       # |D_ij|, |U| (and a simulation's shear_rate ly/2, D_scale factors): products
                              # of three components (the minors of D) stay finite
    "profile_rows": 20_000,   # rows of a profile file: its PSD check takes seconds at the bound
    "profile_line_bytes": 1024,   # bytes of a line of a CSV profile (8 numbers take ~200)
}
#: Bytes of a CSV profile: the rows, a header and as many comment lines, each of at most
#: BOUNDS["profile_line_bytes"] (about 41 MB), checked before the file is read.
PROFILE_BYTES = 2 * (BOUNDS["profile_rows"] + 1) * BOUNDS["profile_line_bytes"]


def _polyval(coef, x):
    """Evaluate ascending-power cubic coefficients (..., 4) at x (...)."""
    return ((coef[..., 3] * x + coef[..., 2]) * x + coef[..., 1]) * x + coef[..., 0]


def _check_increasing(y, source):
    """y strictly increasing, else a ValueError naming the first offending row (1-based)."""
    steps = np.diff(y)
    if np.any(steps <= 0):
        i = int(np.argmax(steps <= 0))
        raise ValueError(f"{source}: y must be strictly increasing, but y = {float(y[i + 1])!r} (row {i + 2}) "
                         f"follows y = {float(y[i])!r}")


class Flow:
    """Mean velocity and diffusion tensor as piecewise cubics in y (validated on construction).

    Parameters
    ----------
    knots : (K,) array
        Strictly increasing, knots[0] <= 0 and knots[-1] >= ly.
    coef : (K - 1, 7, 4) array
        On [knots[i], knots[i+1]] component c is sum_k coef[i, c, k] (y - knots[i])**k,
        components in the order of :data:`COMPONENTS`.
    ly : float
        Channel width (or box height) the flow must cover.
    rows : (K,) int array, optional
        Profile row number of each knot (1 = first data row), used in error messages.

    Use the constructors :meth:`uniform`, :meth:`from_arrays` or :meth:`from_file` (or a
    configuration's ``cfg.flow``) rather than this one.

    Examples
    --------
    >>> f = Flow.uniform(10.0, shear_rate=0.5, D={"xx": 2.0, "yy": 1.0})
    >>> float(f.mean_velocity(7.0)), float(f.diffusion(7.0)[0, 0])
    (1.0, 2.0)
    """

    def __init__(self, knots, coef, ly, rows=None, source="flow"):
        knots = np.array(knots, dtype=np.float64)
        coef = np.array(coef, dtype=np.float64)
        self.ly = float(ly)
        self.source = source
        if knots.ndim != 1 or knots.size < 2:
            raise ValueError(f"{source}: needs at least two y values, got {knots.size}")
        if coef.shape != (knots.size - 1, len(COMPONENTS), 4):
            raise ValueError(f"{source}: coef must have shape {(knots.size - 1, len(COMPONENTS), 4)}, got {coef.shape}")
        if not np.all(np.isfinite(knots)) or not np.all(np.isfinite(coef)):
            raise ValueError(f"{source}: values must be finite")
        if np.max(np.abs(coef[:, :, 0])) > BOUNDS["magnitude"] or np.max(np.abs(knots)) > BOUNDS["length"]:
            raise ValueError(f"{source}: values must lie within 1e100 in size and y within 1e9 "
                             "(docs/configuration.md, Bounds)")
        _check_increasing(knots, source)
        self._knots, self._coef = knots, coef
        self.check_covers(self.ly)
        self.rows = np.arange(1, knots.size + 1) if rows is None else np.asarray(rows)
        knots.flags.writeable = False
        coef.flags.writeable = False
        self._check_psd()

    # ------------------------------------------------------------------ constructors
    @classmethod
    def uniform(cls, ly, shear_rate=0.0, D=None):
        """U = shear_rate (y - ly/2), constant D: a mapping over the components xx, yy, zz, xy,
        xz, yz (missing ones are 0), or a (3, 3) array (its upper triangle is read)."""
        if D is None:
            D = {}
        elif isinstance(D, dict):
            D = dict(D)
        else:
            a = np.asarray(D, dtype=float)
            if a.shape != (3, 3):
                raise ValueError(f"D must be a mapping of components or have shape (3, 3), got {a.shape}")
            D = from_matrix(a)
        unknown = set(D) - set(KEYS)
        if unknown:
            raise ValueError(f"D: unknown components {sorted(unknown)}")
        ly = float(ly)
        coef = np.zeros((1, len(COMPONENTS), 4))
        coef[0, 0, 0] = -shear_rate * 0.5 * ly
        coef[0, 0, 1] = shear_rate
        for c, key in enumerate(KEYS, start=1):
            coef[0, c, 0] = float(D.get(key, 0.0))
        return cls([0.0, ly], coef, ly, source="the uniform D")

    @classmethod
    def from_arrays(cls, y, U, D_xx, D_yy, D_zz, D_xy, D_xz=None, D_yz=None, *, ly, source="profile"):
        """Cubic-spline (not-a-knot) interpolation of tabulated profiles over y."""
        y = np.asarray(y, dtype=np.float64)
        if y.ndim != 1:
            raise ValueError(f"{source}: y must be one-dimensional, got shape {y.shape}")
        cols = [U, D_xx, D_yy, D_zz, D_xy, np.zeros_like(y) if D_xz is None else D_xz,
                np.zeros_like(y) if D_yz is None else D_yz]
        vals = np.empty((y.size, len(COMPONENTS)))
        for c, (name, col) in enumerate(zip(COMPONENTS, cols)):
            col = np.asarray(col, dtype=np.float64)
            if col.shape != y.shape:
                raise ValueError(f"{source}: column {name} has shape {col.shape}, y has {y.shape}")
            bad = ~(np.abs(col) <= BOUNDS["magnitude"])
            if bad.any():
                i = int(np.argmax(bad))
                what = "is not finite" if not np.isfinite(col[i]) else "is larger than 1e100 in size"
                raise ValueError(f"{source}: column {name} {what} at y = {float(y[i])!r} (row {i + 1})")
            vals[:, c] = col
        if y.size < 2:
            raise ValueError(f"{source}: needs at least two y values, got {y.size}")
        if y.size > BOUNDS["profile_rows"]:
            raise ValueError(f"{source}: {y.size} rows, more than {BOUNDS['profile_rows']} "
                             "(docs/configuration.md, Bounds)")
        if not np.all(np.isfinite(y)):
            i = int(np.argmax(~np.isfinite(y)))
            raise ValueError(f"{source}: y is not finite in row {i + 1}")
        _check_increasing(y, source)
        # D at the knots first: the error names the row of the user's data
        _check_psd_at(y, vals[:, 1:], np.arange(1, y.size + 1), source, between=False)
        return cls(y, spline_coefficients(y, vals), ly, source=source)   # (K-1, 7, 4), ascending powers

    @classmethod
    def from_file(cls, path, *, ly):
        """Read a CSV (header y, U, D_xx, D_yy, D_zz, D_xy[, D_xz, D_yz]; '#' comments) or netCDF file."""
        path = os.fspath(path)
        ext = os.path.splitext(path)[1].lower()
        cols = _read_netcdf(path) if ext in _NETCDF_EXT else _read_csv(path)
        return cls.from_arrays(**cols, ly=ly, source=f"profile {os.path.basename(path)!r}")

    def scaled(self, factors):
        """A copy with the fluctuating force rescaled (see ``D_scale`` in SimulationConfig).

        Diagonal factors s_ii scale u'_i by sqrt(s_ii): D_ij -> sqrt(s_ii s_jj) D_ij, which keeps
        D positive semi-definite (D -> S D S, S = diag(sqrt(s))); off-diagonal factors then
        multiply their component directly.
        """
        s = {k: float(v) for k, v in dict(factors).items()}
        diag = {k: s.get(k, 1.0) for k in KEYS[:3]}
        if any(v < 0 for v in diag.values()):
            raise ValueError(f"D_scale: diagonal factors must be >= 0, got {diag}")
        r = {k[0]: np.sqrt(v) for k, v in diag.items()}
        mult = np.ones(len(COMPONENTS))
        for c, key in enumerate(KEYS, start=1):
            mult[c] = r[key[0]] * r[key[1]] * (s.get(key, 1.0) if key[0] != key[1] else 1.0)
        coef = self._coef * mult[None, :, None]
        return Flow(self._knots, coef, self.ly, rows=self.rows, source=f"{self.source} with D_scale")

    # ------------------------------------------------------------------ evaluation
    def check_covers(self, ly):
        """ValueError unless the flow covers the channel [0, ly]."""
        k = self._knots
        if k[0] > 0.0 or k[-1] < ly:
            raise ValueError(f"{self.source}: the profile covers y in [{k[0]:g}, {k[-1]:g}] but must cover the "
                             f"channel [0, ly] = [0, {ly:g}]")

    def same_tables(self, other):
        """Whether ``other`` (a Flow) has exactly these tables, bit for bit."""
        k, c = other.tables()
        return np.array_equal(self._knots, k) and np.array_equal(self._coef, c)

    def tables(self):
        """(knots, coef) for the engine: (K,) and (K - 1, 7, 4) float64, C-contiguous, read-only."""
        return self._knots, self._coef

    def _components(self, y):
        y = np.asarray(y, dtype=np.float64)
        if not np.all(np.isfinite(y)):
            raise ValueError("y must be finite")
        lo, hi = self._knots[0], self._knots[-1]
        if np.any((y < lo) | (y > hi)):
            raise ValueError(f"y must lie in [{lo:g}, {hi:g}], the range of the flow")
        i = np.clip(np.searchsorted(self._knots, y, side="right") - 1, 0, self._knots.size - 2)
        x = y - self._knots[i]
        return _polyval(self._coef[i], x[..., None])  # (..., 7)

    def mean_velocity(self, y):
        """Mean fluid streamwise velocity U(y), same shape as y."""
        return self._components(y)[..., 0]

    def diffusion(self, y):
        """Diffusion tensor D(y) of eq. (2.6), shape y.shape + (3, 3)."""
        return to_matrix(self._components(y)[..., 1:])

    def _check_psd(self):
        k = self._knots
        last = _polyval(self._coef[-1, 1:], k[-1] - k[-2])[None]
        scale = max(float(np.max(np.abs(self._coef[:, 1:, 0]))), float(np.max(np.abs(last))))
        _check_psd_at(k[:-1], self._coef[:, 1:, 0], self.rows[:-1], self.source, between=False, scale=scale)
        _check_psd_at(k[-1:], last, self.rows[-1:], self.source, between=False, scale=scale)
        t = np.arange(1, _CHECK_POINTS + 1) / (_CHECK_POINTS + 1)
        h = np.diff(k)
        x = h[:, None] * t[None, :]                                    # (K-1, P)
        vals = _polyval(self._coef[:, None, 1:, :], x[..., None])       # (K-1, P, 6)
        ys = k[:-1, None] + x
        rows = np.broadcast_to(self.rows[:-1, None], ys.shape)
        _check_psd_at(ys.ravel(), vals.reshape(-1, 6), rows.ravel(), self.source, between=True, scale=scale)
        # the grid can miss a dip between its points: D is PSD on an interval exactly when its
        # seven principal minors are >= 0 there, so D is also checked where each of them is least
        it, t = _minor_extrema(self._coef[:, 1:, :] * h[:, None, None] ** np.arange(4))
        order = np.argsort(k[it] + h[it] * t, kind="stable")
        it, x = it[order], (h[it] * t)[order]
        _check_psd_at(k[it] + x, _polyval(self._coef[it, 1:], x[:, None]), self.rows[it], self.source,
                      between=True, scale=scale)

    def __repr__(self):
        return f"Flow({self.source}, {self._knots.size} knots on [{self._knots[0]:g}, {self._knots[-1]:g}])"


def as_flow(flow, ly=None):
    """A :class:`Flow` from a Flow or from its tables ``(knots, coef)``, checked to cover [0, ly].

    Tables are validated as any Flow is (finite, increasing knots, D positive semi-definite);
    without ``ly`` they must start at y <= 0 and are taken to cover up to their last knot.
    """
    if isinstance(flow, Flow):
        if ly is not None:
            flow.check_covers(ly)
        return flow
    try:
        knots, coef = flow
    except (TypeError, ValueError):
        raise ValueError("flow must be a Flow or its tables (knots, coef)") from None
    knots = np.asarray(knots, dtype=np.float64)
    if ly is None:
        ly = float(knots[-1]) if knots.ndim == 1 and knots.size else 0.0
    return Flow(knots, coef, ly, source="the flow tables")


def _polymul(a, b):
    """Products of polynomials row by row: (M, p) and (M, q) ascending powers -> (M, p + q - 1)."""
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1))
    for j in range(a.shape[1]):
        out[:, j:j + b.shape[1]] += a[:, j:j + 1] * b
    return out


def _polysub(a, b):
    """Differences of polynomials row by row (ascending powers, padded to the longer)."""
    out = np.zeros((a.shape[0], max(a.shape[1], b.shape[1])))
    out[:, :a.shape[1]] += a
    out[:, :b.shape[1]] -= b
    return out


def _roots_in_unit_interval(c):
    """(row, t) of the real roots t in (0, 1) of each polynomial row of c (M, n + 1), ascending
    powers; leading terms below 1e-10 of a row's largest are dropped (on [0, 1] they change
    nothing, but they spoil the companion matrix). Roots with small imaginary parts (near-double
    roots come out so) are kept: a spare point costs nothing."""
    keep = np.abs(c) > 1e-10 * np.max(np.abs(c), axis=1, keepdims=True)
    deg = np.where(keep.any(axis=1), c.shape[1] - 1 - np.argmax(keep[:, ::-1], axis=1), 0)
    rows, ts = [np.empty(0, dtype=np.intp)], [np.empty(0)]
    for n in np.unique(deg[deg > 0]):
        r = np.nonzero(deg == n)[0]
        comp = np.zeros((r.size, n, n))                  # companion matrices of the monic rows
        comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        comp[:, :, -1] = -c[r, :n] / c[r, n:n + 1]
        z = np.linalg.eigvals(comp)
        ok = (np.abs(z.imag) < 1e-3) & (z.real > 0.0) & (z.real < 1.0)
        rows.append(np.broadcast_to(r[:, None], z.shape)[ok])
        ts.append(z.real[ok])
    return np.concatenate(rows), np.concatenate(ts)


def _minor_extrema(c):
    """(interval, t) of the points t in (0, 1) where one of the seven principal minors of D has a
    zero derivative: with the ends, where each minor is least on its interval. ``c`` (M, 6, 4):
    the cubics of the six components of D (order of ``_tensor.KEYS``) in t = x / h of each interval, ascending powers (in t
    the roots are well conditioned whatever h)."""
    xx, yy, zz, xy, xz, yz = np.moveaxis(np.asarray(c), 1, 0)
    mul, sub = _polymul, _polysub
    cof_xx = sub(mul(yy, zz), mul(yz, yz))
    minors = (xx, yy, zz, sub(mul(xx, yy), mul(xy, xy)), sub(mul(xx, zz), mul(xz, xz)), cof_xx,
              sub(sub(mul(xx, cof_xx), mul(xy, sub(mul(xy, zz), mul(yz, xz)))),
                  mul(xz, sub(mul(yy, xz), mul(xy, yz)))))
    found = [_roots_in_unit_interval(m[:, 1:] * np.arange(1, m.shape[1])) for m in minors]   # derivatives
    return np.concatenate([f[0] for f in found]), np.concatenate([f[1] for f in found])


def _check_psd_at(y, d6, rows, source, between, scale=None):
    """Raise ValueError at the first y where D (components (M, 6)) has a negative eigenvalue.

    Eigenvalues above -_PSD_RTOL * scale count as zero (scale: max |D| of the whole profile).
    """
    d6 = np.asarray(d6, dtype=np.float64)
    if d6.size == 0:
        return
    scale = float(np.max(np.abs(d6))) if scale is None else float(scale)
    scale = max(scale, np.finfo(float).tiny)
    w = np.linalg.eigvalsh(to_matrix(d6))[:, 0]
    bad = w < -_PSD_RTOL * scale
    if bad.any():
        i = int(np.argmax(bad))
        if source.startswith("the uniform D"):
            raise ValueError(f"{source} is not positive semi-definite: it has the eigenvalue {w[i]:.6g} < 0")
        where = (f"between rows {rows[i]} and {rows[i] + 1} (the cubic spline leaves the PSD cone there)" if between
                 else f"row {rows[i]}")
        raise ValueError(f"{source}: D is not positive semi-definite at y = {y[i]:.6g} ({where}): it has the "
                         f"eigenvalue {w[i]:.6g} < 0")


def _data_lines(path, name):
    """The lines of a CSV profile that are not blank or '#' comments: header and at most
    BOUNDS["profile_rows"] data rows (UTF-8; a regular file, not a device or a pipe)."""
    if not os.path.isfile(path):
        raise ValueError(f"profile {name}: not a regular file")
    size, line_bytes = os.path.getsize(path), BOUNDS["profile_line_bytes"]
    if size > PROFILE_BYTES:
        raise ValueError(f"profile {name}: {size} bytes, more than the {PROFILE_BYTES} of "
                         f"{BOUNDS['profile_rows']} rows (docs/configuration.md, Bounds)")
    lines = []
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            for number, ln in enumerate(iter(lambda: fh.readline(line_bytes + 1), ""), start=1):
                if len(ln) > line_bytes:
                    raise ValueError(f"profile {name}: line {number} is longer than {line_bytes} characters")
                if ln.strip() and not ln.lstrip().startswith("#"):
                    lines.append(ln)
                    if len(lines) > BOUNDS["profile_rows"] + 1:
                        raise ValueError(f"profile {name}: more than {BOUNDS['profile_rows']} rows "
                                         "(docs/configuration.md, Bounds)")
    except UnicodeDecodeError as err:
        raise ValueError(f"profile {name}: not UTF-8 text (byte {err.start})") from None
    return lines


def _read_csv(path):
    name = repr(os.path.basename(path))
    reader = csv.reader(_data_lines(path, name), skipinitialspace=True)
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise ValueError(f"profile {os.path.basename(path)!r}: the file is empty") from None
    twice = sorted({c for c in header if header.count(c) > 1})
    if twice:
        raise ValueError(f"profile {name}: the columns {twice} appear more than once")
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise ValueError(f"profile {os.path.basename(path)!r}: missing columns {missing} (header: {header})")
    unknown = [c for c in header if c not in _REQUIRED + _OPTIONAL]
    if unknown:
        raise ValueError(f"profile {os.path.basename(path)!r}: unknown columns {unknown}")
    rows = []
    for r, row in enumerate(reader, start=1):
        if len(row) != len(header):
            raise ValueError(f"profile {os.path.basename(path)!r}: row {r} has {len(row)} values, the header {len(header)}")
        try:
            rows.append([float(x) for x in row])
        except ValueError:
            raise ValueError(f"profile {os.path.basename(path)!r}: row {r} is not numeric: {row}") from None
    data = np.array(rows, dtype=np.float64).reshape(-1, len(header))
    return {name: data[:, j] for j, name in enumerate(header)}


def _read_netcdf(path):
    """Columns of a netCDF-4 (HDF5, no links to other files) or netCDF-3 classic profile."""
    import xarray as xr

    from .netcdf import netcdf_engine

    with xr.open_dataset(path, engine=netcdf_engine(path, f"profile {os.path.basename(path)!r}")) as ds:
        missing = [c for c in _REQUIRED if c not in ds.variables]
        if missing:
            raise ValueError(f"profile {os.path.basename(path)!r}: missing variables {missing}")
        big = [c for c in _REQUIRED + _OPTIONAL if c in ds.variables and ds[c].size > BOUNDS["profile_rows"]]
        if big:
            raise ValueError(f"profile {os.path.basename(path)!r}: variable {big[0]} has more than "
                             f"{BOUNDS['profile_rows']} values (docs/configuration.md, Bounds)")
        return {c: np.asarray(ds[c].values, dtype=np.float64).ravel() for c in _REQUIRED + _OPTIONAL if c in ds.variables}
