"""CF-1.10 attributes of the profile and histogram variables: units, long_name, standard_name, bounds.

One table for every producer of these variables (``ffs.particles`` results, ``ffs.kinetic.solve_channel``).
Units convention: every quantity is in wall units (length nu/u*, time nu/u*^2, velocity u*),
so as a CF (UDUNITS) unit each one is the dimensionless ``"1"``; the attribute
``wall_units`` gives its dimension in wall units (``"nu/u*"``, ``"u*^2"``, ...). A
``standard_name`` is set only where the CF table has one (``number_of_observations``).
docs/configuration.md lists every variable. Works on any Dataset-like object (``variables``,
``ds[name].attrs``); imports no xarray.
"""
from __future__ import annotations

import re

__all__ = ["CONVENTIONS", "attrs_for", "decorate"]

CONVENTIONS = "CF-1.10"

_LENGTH, _TIME, _VEL, _VEL2 = "nu/u*", "nu/u*^2", "u*", "u*^2"

#: exact variable name -> (long_name, wall_units, standard_name or None)
_FIXED = {
    "y": ("wall-normal coordinate, bin centre", _LENGTH, None),
    "y_edge": ("wall-normal coordinate, bin edges", _LENGTH, None),
    "y_bounds": ("wall-normal bin bounds", _LENGTH, None),
    "time": ("time since the start of sampling, block centre", _TIME, None),
    "time_bounds": ("time block bounds", _TIME, None),
    "counts": ("particle samples per bin, all snapshots", "1", "number_of_observations"),
    "concentration": ("particles per unit y, integrating to N over the channel", "u*/nu", None),
    "density": ("number density over its mean N / (lx ly lz)", "1", None),
    "fluid_U": ("mean fluid velocity U(y)", _VEL, None),
    "core_mean_vx": ("mean streamwise particle velocity in the core", _VEL, None),
    "collisions_pp": ("particle-particle collisions in the time block", "1", "number_of_observations"),
    "collisions_pw": ("particle-wall collisions in the time block", "1", "number_of_observations"),
    "concentration_wall_lower": ("particles per unit y in the bin at the lower wall", "u*/nu", None),
    "concentration_wall_upper": ("particles per unit y in the bin at the upper wall", "u*/nu", None),
    "seed": ("random seed of the run", "1", None),
    "tau_v": ("particle viscous relaxation time", _TIME, None),
    "n_particles": ("number of particles N", "1", None),
    "diameter": ("particle diameter d", _LENGTH, None),
    "volume_fraction": ("particle volume fraction phi", "1", None),
    "outside": ("core samples outside the histogram range", "1", "number_of_observations"),
    "reference_a": ("reference profile a of a + b (y - y_ref)", _VEL, None),
    "reference_b": ("reference profile slope b of a + b (y - y_ref)", "u*^2/nu", None),
    "reference_y": ("reference height y_ref", _LENGTH, None),
    "core_samples": ("particle samples in the core", "1", "number_of_observations"),
    "y_point": ("wall-normal coordinate, finite-volume cell centre", _LENGTH, None),
    "point_density": ("number density over its mean N / (lx ly lz), at y_point", "1", None),
}
#: label coordinates (text): a long_name only
_LABELS = {"variable": "histogram variable", "component": "velocity component"}
_COMPONENT = {"x": "streamwise", "y": "wall-normal", "z": "spanwise", "r": "cross-stream radial"}


def _pattern(name):
    """(long_name, wall_units, standard_name) of the families: moment_ij, core_moment_ij,
    point_moment_ij, mean_vi, point_mean_vi, fluid_D_ij, pdf_vi, counts_vi, vi, vi_edge."""
    m = re.fullmatch(r"(core_)?moment_([xyz])([xyz])", name)
    if m:
        where = "in the core, time block" if m.group(1) else "about the local mean, per bin"
        return f"<v'_{m.group(2)} v'_{m.group(3)}> {where}", _VEL2, None
    m = re.fullmatch(r"point_moment_([xyz])([xyz])", name)
    if m:
        return f"<v'_{m.group(1)} v'_{m.group(2)}> about the local mean, at y_point", _VEL2, None
    m = re.fullmatch(r"(point_)?mean_v([xyz])", name)
    if m:
        return f"mean {_COMPONENT[m.group(2)]} particle velocity{', at y_point' if m.group(1) else ''}", _VEL, None
    m = re.fullmatch(r"fluid_D_([xyz])([xyz])", name)
    if m:
        return f"diffusion tensor D_{m.group(1)}{m.group(2)}(y) of the flow", "u*^4/nu", None
    m = re.fullmatch(r"pdf_v([xyzr])(_2d)?", name)
    if m:
        per = "per unit area of (w_y, w_z)" if m.group(2) else "per unit velocity"
        unit = "1/u*^2" if m.group(2) else "1/u*"
        return f"probability density of the {_COMPONENT[m.group(1)]} velocity fluctuation, {per}", unit, None
    m = re.fullmatch(r"counts_v([xyzr])", name)
    if m:
        return f"core samples per {_COMPONENT[m.group(1)]} velocity bin", "1", "number_of_observations"
    m = re.fullmatch(r"v([xyzr])(_edge)?", name)
    if m:
        return (f"{_COMPONENT[m.group(1)]} velocity fluctuation, bin {'edges' if m.group(2) else 'centre'}",
                _VEL, None)
    return None


def attrs_for(name):
    """The CF attributes of variable ``name``, or {} for a name without an entry."""
    if name in _LABELS:
        return {"long_name": _LABELS[name]}
    entry = _FIXED.get(name) or _pattern(name)
    if entry is None:
        return {}
    long_name, wall, standard = entry
    if name.endswith("_bounds"):  # CF 7.1: bounds take the units of their coordinate
        return {"long_name": long_name}
    out = {"long_name": long_name, "units": "1", "wall_units": wall}
    if standard:
        out["standard_name"] = standard
    return out


def decorate(ds):
    """Set the CF attributes on every variable of ``ds`` that has an entry (in place; returns ds)."""
    for name in list(ds.variables):
        extra = attrs_for(name)
        if extra:
            ds[name].attrs.update(extra)
    for coord, bounds in (("y", "y_bounds"), ("time", "time_bounds")):
        if coord in ds.variables and bounds in ds.variables:
            ds[coord].attrs["bounds"] = bounds
    return ds
