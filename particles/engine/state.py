"""The particle state of the engine and its netCDF file (docs/particles.md, section 4).

A :class:`State` holds positions, velocities, the step counter (the counter of the random
numbers) and the Lees-Edwards offset: with the same :class:`~ffs.particles.engine.params.EngineParams`
and :class:`~ffs.flow.profiles.Flow` it resumes a run exactly. :meth:`State.save` writes it,
optionally with the parameters and the flow's tables, to one netCDF-4 file;
:func:`read_state_file` reads all three back.

Wall units throughout.

Examples
--------
>>> import numpy as np, tempfile, os
>>> s = State(np.zeros((2, 3)), np.ones((2, 3)), step=5)
>>> path = s.save(os.path.join(tempfile.mkdtemp(), "s.nc"))
>>> State.load(path).step
5
"""
import dataclasses
import json
import math
import os
from dataclasses import dataclass

import numpy as np

from ffs.particles._files import ncgroup as _ncgroup
from ffs.particles._files.integrity import check_self_contained
from ffs.particles._files.ncgroup import Group
from ffs.particles._files.io import atomic_write, package_version
from ffs.particles import convert
from ffs.particles.errors import EngineError
from ffs.flow.profiles import COMPONENTS, as_flow
from .params import EngineParams

__all__ = ["State", "read_state_file", "STATE_FORMAT"]

STATE_FORMAT = "ffs.State/1"


def _frozen_array(a, name, n=None):
    arr = np.array(a, dtype=np.float64, copy=True, order="C")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"{name} must have {n} rows like pos, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    arr.setflags(write=False)
    return arr


def _check_params(params):
    if not isinstance(params, EngineParams):
        raise ValueError(f"params must be an EngineParams, got {type(params).__name__}")
    return params


@dataclass(frozen=True, slots=True)
class State:
    """Everything needed to resume a run exactly (with the same EngineParams and Flow).

    :meth:`save` / :meth:`load` write it to and read it from a netCDF file, bit for bit
    (docs/particles.md, section 4).

    Parameters
    ----------
    pos : (N, 3) float64, read-only
        x in [0, lx), z in [0, lz); y in [d/2, ly - d/2] (walls) or [0, ly).
    vel : (N, 3) float64, read-only
        Full particle velocity (mean plus fluctuation).
    step : int
        Time steps done so far: the counter of the random numbers.
    le_offset : float
        Lees-Edwards x shift of the image above, in [0, lx).
    """
    pos: np.ndarray
    vel: np.ndarray
    step: int = 0
    le_offset: float = 0.0

    def __post_init__(self):
        pos = _frozen_array(self.pos, "pos")
        object.__setattr__(self, "pos", pos)
        object.__setattr__(self, "vel", _frozen_array(self.vel, "vel", pos.shape[0]))
        object.__setattr__(self, "step", convert.integer("step", self.step, lo=0))
        object.__setattr__(self, "le_offset", convert.real("le_offset", self.le_offset, lo=0.0))

    @property
    def n(self):
        return self.pos.shape[0]

    def check_fits(self, params, where="state", positions=True):
        """ValueError naming ``where`` unless the state fits the box of ``params``
        (:class:`~ffs.particles.engine.params.EngineParams`): the Lees-Edwards offset in
        [0, lx) and, with ``positions``, every centre in the box (y in [d/2, ly - d/2] between walls)."""
        if self.le_offset >= params.lx:
            raise ValueError(f"{where}: le_offset = {self.le_offset} must lie in [0, lx = {params.lx})")
        if not positions:
            return self
        walls = params.y_boundary == "walls"
        lo, hi = (0.5 * params.diameter, params.ly - 0.5 * params.diameter) if walls else (0.0, params.ly)
        for k, (name, a, b, closed) in enumerate((("x", 0.0, params.lx, False), ("y", lo, hi, walls),
                                                  ("z", 0.0, params.lz, False))):
            v = self.pos[:, k]
            inside = (v >= a) & ((v <= b) if closed else (v < b))
            if not inside.all():
                i = int(np.argmin(inside))
                raise ValueError(f"{where}: particle {i} has {name} = {float(v[i])!r}, outside "
                                 f"[{a}, {b}{']' if closed else ')'} of this box")
        return self

    @classmethod
    def _handed_over(cls, pos, vel, step, le_offset):
        """A State around arrays the engine made and gives up (no copy; still checked finite:
        a sum is finite only if every element is, or the full test decides)."""
        for name, arr in (("pos", pos), ("vel", vel)):
            with np.errstate(over="ignore", invalid="ignore"):
                total = arr.sum()
            if not math.isfinite(total) and not np.isfinite(arr).all():
                raise EngineError(f"the engine produced a {name} that is not finite")
            arr.setflags(write=False)
        state = object.__new__(cls)
        for name, value in (("pos", pos), ("vel", vel), ("step", int(step)), ("le_offset", float(le_offset))):
            object.__setattr__(state, name, value)
        return state

    def __reduce__(self):  # unpickled through the constructor: arrays read-only again
        return (State, (self.pos, self.vel, self.step, self.le_offset))

    # ------------------------------------------------------------------ files
    def to_group(self, params=None, flow=None):
        """The state as a :class:`~ffs.particles._files.ncgroup.Group` (the layout of :meth:`save`)."""
        g = Group({"format": STATE_FORMAT, "ffs_version": package_version("ffs")})
        g.add("pos", ("particle", "component"), np.array(self.pos), {"long_name": "particle position"}, fill=False)
        g.add("vel", ("particle", "component"), np.array(self.vel), {"long_name": "particle velocity"}, fill=False)
        g.add("step", (), np.int64(self.step), {"long_name": "time steps done (counter of the random numbers)"})
        g.add("le_offset", (), np.float64(self.le_offset),
              {"long_name": "Lees-Edwards x shift of the image above"}, fill=False)
        if params is not None:
            _check_params(params)
            self.check_fits(params, positions=False)
            g.attrs["params_json"] = json.dumps(dataclasses.asdict(params))
        if flow is not None:
            knots, coef = as_flow(flow, params.ly if params is not None else None).tables()
            g.add("table_knots", "knot", knots, {"long_name": "flow table knots (y)"}, fill=False)
            g.add("table_coef", ("interval", "table_field", "power"), coef,
                  {"long_name": f"flow table coefficients [{', '.join(COMPONENTS)}]"}, fill=False)
        return g

    def to_dataset(self, params=None, flow=None):
        """The state as an xarray.Dataset (the layout of :meth:`save`)."""
        return self.to_group(params, flow).to_xarray()

    def save(self, path, params=None, flow=None):
        """Write the state to one netCDF-4 file, atomically; returns the path.

        pos and vel are stored as float64 (bit-exact), with step, le_offset and the ffs
        version. Give ``params`` (EngineParams) and ``flow`` (a Flow or its tables) to store
        what else a bit-exact continuation needs; :func:`read_state_file` returns all three.
        """
        g = self.to_group(params, flow)
        return atomic_write(path, lambda tmp: _ncgroup.write(tmp, {"": g}))

    @classmethod
    def from_dataset(cls, ds, source="the dataset"):
        """A State from a Dataset of :meth:`to_dataset`'s layout; ValueError naming the variable
        and ``source`` when something is missing or wrong."""
        return _read_state(ds, source)[0]

    @classmethod
    def load(cls, path, params=None, flow=None, group=None):
        """Read a state written by :meth:`save` (or the group ``final_state`` of a result file).

        With ``params`` / ``flow``, those stored in the file (if any) must agree with them
        (``threads`` excepted: it changes no number); otherwise a ValueError names the field.
        """
        state, saved, saved_flow = read_state_file(path, group=group)
        where = repr(os.fspath(path))
        if params is not None:
            _check_params(params)
            state.check_fits(params, where, positions=False)
            if saved is not None:
                for f in dataclasses.fields(EngineParams):
                    a, b = getattr(saved, f.name), getattr(params, f.name)
                    if f.name != "threads" and a != b:
                        raise ValueError(f"{where}: the state was made with {f.name} = {a!r}, not {b!r}: "
                                         "it would not continue the same run")
        if flow is not None and saved_flow is not None and not saved_flow.same_tables(as_flow(flow)):
            raise ValueError(f"{where}: table_knots / table_coef differ from the flow given: "
                             "it would not continue the same run")
        return state


def _read_arrays(ds, bad):
    """pos, vel, step and le_offset of a state Dataset, checked."""
    for name in ("pos", "vel", "step", "le_offset"):
        if name not in ds.variables:
            raise bad(name, "is missing")
    arrays = {}
    for name in ("pos", "vel"):
        v = ds[name]
        if v.dtype != np.float64:
            raise bad(name, f"must be float64 (a bit-exact state), got {v.dtype}")
        if v.ndim != 2 or v.shape[1] != 3:
            raise bad(name, f"must have shape (N, 3), got {v.shape}")
        arrays[name] = v.values
        if not np.all(np.isfinite(arrays[name])):
            raise bad(name, "holds values that are not finite")
    if arrays["vel"].shape != arrays["pos"].shape:
        raise bad("vel", f"must have the shape of pos {arrays['pos'].shape}, got {arrays['vel'].shape}")
    step, off = ds["step"], ds["le_offset"]
    if step.ndim != 0 or not np.issubdtype(step.dtype, np.integer) or int(step.values) < 0:
        raise bad("step", f"must be an integer scalar >= 0, got {step.values!r} ({step.dtype})")
    if off.ndim != 0 or off.dtype != np.float64 or not (math.isfinite(float(off.values)) and float(off.values) >= 0):
        raise bad("le_offset", f"must be a finite float64 scalar >= 0, got {off.values!r} ({off.dtype})")
    return State(arrays["pos"], arrays["vel"], int(step.values), float(off.values))


def _read_state(ds, source):
    def bad(name, reason):
        return ValueError(f"{source}: variable {name!r} {reason}")

    fmt = ds.attrs.get("format")
    if fmt != STATE_FORMAT:
        raise ValueError(f"{source} is not an ffs particle state (format {fmt!r}, expected {STATE_FORMAT!r})")
    state = _read_arrays(ds, bad)
    params = None
    if "params_json" in ds.attrs:
        try:
            params = EngineParams(**json.loads(ds.attrs["params_json"]))
        except (TypeError, ValueError) as err:
            raise ValueError(f"{source}: attribute 'params_json' is not valid EngineParams: {err}") from None
        state.check_fits(params, source, positions=False)
    flow = None
    if "table_knots" in ds.variables or "table_coef" in ds.variables:
        for name in ("table_knots", "table_coef"):
            if name not in ds.variables:
                raise bad(name, "is missing (the other table variable is there)")
        try:
            flow = as_flow((ds["table_knots"].values, ds["table_coef"].values),
                           params.ly if params is not None else None)
        except ValueError as err:
            raise ValueError(f"{source}: variables 'table_knots' / 'table_coef': {err}") from None
    return state, params, flow


def read_state_file(path, group=None):
    """(state, params, flow) from a file of :meth:`State.save`; params and flow (a
    :class:`~ffs.flow.profiles.Flow`) are None when the file does not hold them. ``group``:
    the netCDF group (e.g. "final_state" of a :class:`~ffs.particles.SimulationResult` file)."""
    import xarray as xr

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no particle state file {path!r}")
    where = repr(path) if group is None else f"{path!r} (group {group!r})"
    check_self_contained(path, where)   # no link to another file is followed
    try:
        with xr.open_dataset(path, engine="h5netcdf", group=group) as ds:
            ds = ds.load()
    except (OSError, ValueError, KeyError) as err:
        raise ValueError(f"{where} is not a readable netCDF-4 particle state: {err}") from None
    return _read_state(ds, where)

