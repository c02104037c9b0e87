"""The groups of ffs's netCDF files, held and written without xarray.

A run builds its profiles, histograms, final state and flow tables as :class:`Group`: named
variables (dims, values, attributes), which of them are coordinates, and the group's own
attributes. :func:`write` writes groups with netCDF4 in the layout of xarray's
``Dataset.to_netcdf`` (engine netcdf4, format NETCDF4): a float variable gets ``_FillValue``
NaN unless its ``fill`` is False, text is stored as variable-length strings, each data
variable names the non-dimension coordinates whose dimensions it has in its ``coordinates``
attribute and the group names the rest in its own. :meth:`Group.to_xarray` and
:meth:`Group.from_xarray` convert; ``tests/particles/test_ncgroup.py`` checks that both writers
give the same payload checksum (:mod:`._integrity`).

Why not xarray: its first Variable imports ``dask.array`` (with scipy.fft and scipy.special)
to test whether the data are dask's, and its ``to_netcdf`` imports ``dask.distributed`` to
look for a dask scheduler; with xarray and pandas themselves, a large part of a short run's
warm overhead (measured by benchmarks/cold_start.py; docs/performance.md, "Cold start").
"""
from __future__ import annotations

import dataclasses
import numbers

import numpy as np

__all__ = ["Var", "Group", "write"]


@dataclasses.dataclass
class Var:
    """One variable: its dimension names, values and attributes. ``fill`` False writes a float
    variable without ``_FillValue`` (xarray's ``encoding["_FillValue"] = None``)."""
    dims: tuple
    values: np.ndarray
    attrs: dict
    fill: bool = True


class Group:
    """Variables, the names of those that are coordinates, and attributes: one netCDF group,
    or one xarray.Dataset. ``group[name]`` is a :class:`Var` (``.values``, ``.attrs``)."""

    def __init__(self, attrs=None):
        self.variables: dict[str, Var] = {}
        self.coords: list[str] = []
        self.attrs = dict(attrs or {})

    def add(self, name, dims, values, attrs=None, coord=False, fill=True):
        """Add (or replace) a variable; ``dims`` a tuple of names, one per axis of ``values``."""
        values = np.asarray(values)
        dims = (dims,) if isinstance(dims, str) else tuple(dims)
        if values.ndim != len(dims):
            raise ValueError(f"variable {name!r}: {len(dims)} dimension names {dims} for an array of "
                             f"{values.ndim} dimensions")
        for dim, size in zip(dims, values.shape):
            other = self.sizes.get(dim, size)
            if other != size:
                raise ValueError(f"variable {name!r}: dimension {dim!r} has size {size} here and {other} "
                                 f"in the group")
        self.variables[name] = Var(dims, values, dict(attrs or {}), bool(fill))
        if coord and name not in self.coords:
            self.coords.append(name)
        return self

    def __getitem__(self, name):
        return self.variables[name]

    def __contains__(self, name):
        return name in self.variables

    @property
    def sizes(self):
        """{dimension: size} over all variables."""
        out = {}
        for v in self.variables.values():
            out.update(zip(v.dims, v.values.shape))
        return out

    def copy(self):
        """A new group of the same arrays, with attribute dicts of its own."""
        out = Group(self.attrs)
        for name, v in self.variables.items():
            out.add(name, v.dims, v.values, v.attrs, coord=name in self.coords, fill=v.fill)
        return out

    def merge(self, other):
        """A new group with the variables, coordinates and attributes of both (``other``'s
        attributes win); ValueError when both hold a variable of one name."""
        both = sorted(set(self.variables) & set(other.variables))
        if both:
            raise ValueError(f"both groups hold the variables {both}")
        out = self.copy()
        out.attrs.update(other.attrs)
        for name, v in other.variables.items():
            out.add(name, v.dims, v.values, v.attrs, coord=name in other.coords, fill=v.fill)
        return out

    def to_xarray(self):
        """The group as an xarray.Dataset (``fill`` False as ``encoding["_FillValue"] = None``)."""
        import xarray as xr

        def var(name):
            v = self.variables[name]
            return xr.Variable(v.dims, v.values, dict(v.attrs))

        ds = xr.Dataset({n: var(n) for n in self.variables if n not in self.coords},
                        coords={n: var(n) for n in self.coords}, attrs=dict(self.attrs))
        for name, v in self.variables.items():
            if not v.fill:
                ds[name].encoding["_FillValue"] = None
        return ds

    @classmethod
    def from_xarray(cls, ds):
        """The variables, coordinates and attributes of an xarray.Dataset (of its encodings, an
        ``_FillValue`` of None only)."""
        g = cls(ds.attrs)
        for name, v in ds.variables.items():
            nofill = "_FillValue" in v.encoding and v.encoding["_FillValue"] is None
            g.add(str(name), v.dims, v.values, v.attrs, coord=name in ds.coords, fill=not nofill)
        return g

    @classmethod
    def of(cls, data):
        """``data`` itself when it is a Group, else :meth:`from_xarray` of it."""
        return data if isinstance(data, cls) else cls.from_xarray(data)


def _coordinates(group):
    """({data variable: its "coordinates" text}, the group's "coordinates" text or None): as
    xarray's CF encoding, the non-dimension coordinates whose dimensions a data variable has
    go to that variable, those of no variable to the group."""
    aux = [c for c in group.coords if group[c].dims != (c,)]
    per_var, written = {}, set()
    for name, v in group.variables.items():
        if name in aux or name in v.dims:
            continue
        if "coordinates" in v.attrs:
            names = str(v.attrs["coordinates"]).split()
        else:
            names = sorted(c for c in aux if set(group[c].dims) <= set(v.dims))
            if names:
                per_var[name] = " ".join(names)
        written.update(names)
    rest = sorted(set(aux) - written)
    return per_var, (" ".join(rest) if rest else None)


def _set_attr(target, key, value, where):
    if isinstance(value, (list, tuple)) and value and all(isinstance(x, str) for x in value):
        target.setncattr_string(key, list(value))
        return
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (str, bytes, numbers.Number, np.ndarray,
                                                                        list, tuple)):
        raise TypeError(f"{where}: attribute {key!r} is a {type(value).__name__}; netCDF attributes are "
                        f"text, numbers or arrays of numbers")
    target.setncattr(key, value)


def _inherited(target):
    """{dimension: size} of the groups above ``target``, the nearest first."""
    out, up = {}, target.parent
    while up is not None:
        for dim, d in up.dimensions.items():
            out.setdefault(dim, len(d))
        up = up.parent
    return out


def _write_group(target, group, where):
    inherited = _inherited(target)
    for dim, size in group.sizes.items():
        if inherited.get(dim) != size:   # one of a group above of the same size is used (as xarray)
            target.createDimension(dim, size)
    per_var, global_coords = _coordinates(group)
    for key, value in group.attrs.items():
        _set_attr(target, key, value, where)
    if global_coords is not None:
        target.setncattr("coordinates", global_coords)
    for name, v in group.variables.items():
        values = v.values
        if values.dtype.kind in "fiu":
            dtype, fill = values.dtype, (np.nan if values.dtype.kind == "f" and v.fill else None)
        elif values.dtype.kind == "U" or (values.dtype.kind == "O" and all(isinstance(x, str) for x in values.flat)):
            dtype, fill, values = str, None, values.astype(object)
        else:
            raise TypeError(f"{where}, variable {name!r} has dtype {values.dtype}; written are floats, "
                            f"integers and text")
        nc = target.createVariable(name, dtype, v.dims, fill_value=fill)
        nc.set_auto_maskandscale(False)
        for key, value in v.attrs.items():
            _set_attr(nc, key, value, f"{where}, variable {name!r}")
        if name in per_var:
            nc.setncattr("coordinates", per_var[name])
        if values.ndim == 0:
            nc.assignValue(values[()])
        else:
            nc[...] = values


def write(path, groups):
    """Write ``groups`` ({name: Group}, "" for the root, in that order) to a new netCDF-4 file."""
    import netCDF4

    with netCDF4.Dataset(path, "w", format="NETCDF4") as nc:
        for name, group in groups.items():
            _write_group(nc if name == "" else nc.createGroup(name), group,
                         f"group {name!r}" if name else "the root group")
