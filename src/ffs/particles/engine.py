"""Engine of the fluctuating-force simulator: parameters, state, initial state, time steps.

Each time step dt (docs/particles.md):

1. kick: every velocity gets the drag toward U(y) and the fluctuating force of
   eq. (2.6), integrated over dt with U and D frozen at the start-of-step position
   ("exact" Ornstein-Uhlenbeck step, or "euler" = eqs. 2.10-2.11), see ``_kicks``;
2. flight: all particles move ballistically for dt with exact, time-ordered
   hard-sphere and wall collisions (``_collisions``), then the periodic / Lees-Edwards
   maps bring them back into the box.

Random numbers are Philox4x32-10 keyed on (seed, particle, step) (``_rng``), so a run
does not depend on the thread count and ``advance(advance(s, k), k) == advance(s, 2k)``
bit for bit.

Wall units throughout: lengths nu/u*, times nu/u*^2, velocities u*.

Examples
--------
>>> import numpy as np
>>> p = EngineParams(lx=50.0, ly=20.0, lz=50.0, diameter=1.0, tau_v=10.0, dt=0.5)
>>> tables = uniform_tables(p.ly, 0.0, np.diag([1e-3, 1e-3, 1e-3]))
>>> s0 = initial_state(p, tables, 100)
>>> s1, counts = advance(s0, p, tables, 10)
>>> s1.step, bool(min_gap_over_d(s1, p) >= 1.0)
(10, True)
"""
import dataclasses
import json
import math
import os
import threading
import time
from dataclasses import dataclass

import numba
import numpy as np

from ._cells import _min_dist_brute, _min_dist_cells, _place_random
from ._flowkernel import _eval_flow_many, make_lut
from ._kicks import _chol3_psd, scheme_constants
from ._rng import STREAM_VELOCITY, _gauss_block
from ._stepper import (GROWN, SORT_EVERY, SORT_MIN, WINDOW_STEPS, _run_steps_parallel, _run_steps_serial,
                       new_workspace)
from ._records import Kick, Stepping, make_box
from ._tuning import WindowTuner

Y_BOUNDARIES = {"walls": 0, "periodic": 1, "lees-edwards": 2}
SCHEMES = ("exact", "euler")

__all__ = ["EngineParams", "State", "Stepper", "initial_state", "advance", "min_gap_over_d",
           "evaluate_flow", "uniform_tables", "load_checkpoint"]


def _positive(value, name):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def _unit_interval(value, name):
    v = float(value)
    if not (0.0 <= v <= 1.0):
        raise ValueError(f"{name} must lie in [0, 1], got {value!r}")
    return v


@dataclass(frozen=True, slots=True)
class EngineParams:
    """Numerical and physical parameters of the engine (validated on construction).

    Parameters
    ----------
    lx, ly, lz : float
        Box lengths (x streamwise periodic, y wall-normal, z spanwise periodic).
    diameter : float
        Particle diameter d; walls are met at y = d/2 and ly - d/2.
    tau_v : float
        Viscous relaxation time of eq. (2.9).
    dt : float
        Time step.
    y_boundary : {"walls", "periodic", "lees-edwards"}
    shear_rate : float
        Lees-Edwards only: the image above (y + ly) moves faster by shear_rate*ly.
    collisions : bool
        Hard-sphere particle-particle collisions on/off (walls always act).
    restitution, wall_restitution : float in [0, 1]
    scheme : {"exact", "euler"}
        Kick: exact OU step for frozen U, D, or eq. (2.10) with the force of eq. (2.11).
    seed : int in [0, 2**64)
    threads : int >= 1
        prange threads for the kicks, the end-of-step pass, the containment flags of
        the flight and the window build's box pass and pair scan (results do not depend
        on it; the first call with more than one thread compiles the parallel kernels,
        about 25 s).
    """
    lx: float
    ly: float
    lz: float
    diameter: float
    tau_v: float
    dt: float
    y_boundary: str = "walls"
    shear_rate: float = 0.0
    collisions: bool = True
    restitution: float = 1.0
    wall_restitution: float = 1.0
    scheme: str = "exact"
    seed: int = 0
    threads: int = 1

    def __post_init__(self):
        for name in ("lx", "ly", "lz", "diameter", "tau_v", "dt"):
            object.__setattr__(self, name, _positive(getattr(self, name), name))
        if self.y_boundary not in Y_BOUNDARIES:
            raise ValueError(f"y_boundary must be one of {sorted(Y_BOUNDARIES)}, got {self.y_boundary!r}")
        if self.y_boundary == "walls" and not self.diameter < self.ly:
            raise ValueError(f"diameter must be < ly between walls, got diameter={self.diameter}, ly={self.ly}")
        g = float(self.shear_rate)
        if not math.isfinite(g):
            raise ValueError(f"shear_rate must be finite, got {self.shear_rate!r}")
        if g != 0.0 and self.y_boundary != "lees-edwards":
            raise ValueError("shear_rate applies to y_boundary='lees-edwards' only "
                             f"(got shear_rate={g} with y_boundary={self.y_boundary!r})")
        object.__setattr__(self, "shear_rate", g)
        if not isinstance(self.collisions, (bool, np.bool_)):
            raise ValueError(f"collisions must be a bool, got {self.collisions!r}")
        object.__setattr__(self, "collisions", bool(self.collisions))
        object.__setattr__(self, "restitution", _unit_interval(self.restitution, "restitution"))
        object.__setattr__(self, "wall_restitution",
                           _unit_interval(self.wall_restitution, "wall_restitution"))
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.scheme == "euler" and not self.dt < 2.0 * self.tau_v:
            raise ValueError(f"dt must be < 2 tau_v for scheme='euler' (unstable otherwise), got dt={self.dt}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or not 0 <= int(self.seed) < 2 ** 64:
            raise ValueError(f"seed must be an integer in [0, 2**64), got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        if isinstance(self.threads, bool) or not isinstance(self.threads, (int, np.integer)) \
                or int(self.threads) < 1:
            raise ValueError(f"threads must be an integer >= 1, got {self.threads!r}")
        object.__setattr__(self, "threads", int(self.threads))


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


@dataclass(frozen=True, slots=True)
class State:
    """Everything needed to resume a run exactly (with the same EngineParams and tables).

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
        if isinstance(self.step, bool) or not isinstance(self.step, (int, np.integer)) or self.step < 0:
            raise ValueError(f"step must be an integer >= 0, got {self.step!r}")
        object.__setattr__(self, "step", int(self.step))
        off = float(self.le_offset)
        if not math.isfinite(off) or off < 0:
            raise ValueError(f"le_offset must be finite and >= 0, got {self.le_offset!r}")
        object.__setattr__(self, "le_offset", off)

    @property
    def n(self):
        return self.pos.shape[0]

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
    def to_dataset(self, params=None, tables=None):
        """The state as an xarray.Dataset (the layout of :meth:`save`)."""
        import xarray as xr

        from .results import _version

        ds = xr.Dataset({
            "pos": (("particle", "component"), np.array(self.pos), {"long_name": "particle position"}),
            "vel": (("particle", "component"), np.array(self.vel), {"long_name": "particle velocity"}),
            "step": ((), np.int64(self.step), {"long_name": "time steps done (counter of the random numbers)"}),
            "le_offset": ((), np.float64(self.le_offset), {"long_name": "Lees-Edwards x shift of the image above"}),
        })
        ds.attrs = {"format": STATE_FORMAT, "ffs_version": _version("ffs")}
        if params is not None:
            if not isinstance(params, EngineParams):
                raise ValueError(f"params must be an EngineParams, got {type(params).__name__}")
            if self.le_offset >= params.lx:
                raise ValueError(f"le_offset must lie in [0, lx = {params.lx}), got {self.le_offset}")
            ds.attrs["params_json"] = json.dumps(dataclasses.asdict(params))
        if tables is not None:
            knots, coef = _check_tables(tables, params.ly if params is not None else None)
            ds["table_knots"] = (("knot",), knots, {"long_name": "flow table knots (y)"})
            ds["table_coef"] = (("interval", "table_field", "power"), coef,
                                {"long_name": "flow table coefficients [U, D_xx, D_yy, D_zz, D_xy, D_xz, D_yz]"})
        for name in ds.variables:
            ds[name].encoding["_FillValue"] = None
        return ds

    def save(self, path, params=None, tables=None):
        """Write the state to one netCDF-4 file (h5netcdf), atomically; returns the path.

        pos and vel are stored as float64 (bit-exact), with step, le_offset and the ffs
        version. Give ``params`` (EngineParams) and ``tables`` (the flow tables) to store what
        else a bit-exact continuation needs; :func:`load_checkpoint` returns all three.
        """
        from .results import _atomic

        ds = self.to_dataset(params, tables)
        return _atomic(path, lambda tmp: ds.to_netcdf(tmp, mode="w", engine="h5netcdf"))

    @classmethod
    def from_dataset(cls, ds, source="the dataset"):
        """A State from a Dataset of :meth:`to_dataset`'s layout; ValueError naming the variable
        and ``source`` when something is missing or wrong."""
        return _read_checkpoint(ds, source)[0]

    @classmethod
    def load(cls, path, params=None, tables=None, group=None):
        """Read a state written by :meth:`save` (or the group ``final_state`` of a result file).

        With ``params`` / ``tables``, those stored in the file (if any) must agree with them
        (``threads`` excepted: it changes no number); otherwise a ValueError names the field.
        """
        state, saved, saved_tables = load_checkpoint(path, group=group)
        where = repr(os.fspath(path))
        if params is not None:
            if not isinstance(params, EngineParams):
                raise ValueError(f"params must be an EngineParams, got {type(params).__name__}")
            if state.le_offset >= params.lx:
                raise ValueError(f"{where}: le_offset = {state.le_offset} must lie in [0, lx = {params.lx})")
            if saved is not None:
                for f in dataclasses.fields(EngineParams):
                    a, b = getattr(saved, f.name), getattr(params, f.name)
                    if f.name != "threads" and a != b:
                        raise ValueError(f"{where}: the state was made with {f.name} = {a!r}, not {b!r}: "
                                         "it would not continue the same run")
        if tables is not None and saved_tables is not None:
            knots, coef = _check_tables(tables, None)
            if not (np.array_equal(knots, saved_tables[0]) and np.array_equal(coef, saved_tables[1])):
                raise ValueError(f"{where}: table_knots / table_coef differ from the tables given: "
                                 "it would not continue the same run")
        return state


STATE_FORMAT = "ffs.State/1"


def _read_checkpoint(ds, source):
    def bad(name, reason):
        return ValueError(f"{source}: variable {name!r} {reason}")

    fmt = ds.attrs.get("format")
    if fmt != STATE_FORMAT:
        raise ValueError(f"{source} is not an ffs particle state (format {fmt!r}, expected {STATE_FORMAT!r})")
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
    state = State(arrays["pos"], arrays["vel"], int(step.values), float(off.values))

    params = None
    if "params_json" in ds.attrs:
        try:
            params = EngineParams(**json.loads(ds.attrs["params_json"]))
        except (TypeError, ValueError) as err:
            raise ValueError(f"{source}: attribute 'params_json' is not valid EngineParams: {err}") from None
        if state.le_offset >= params.lx:
            raise bad("le_offset", f"must lie in [0, lx = {params.lx}), got {state.le_offset}")
    tables = None
    if "table_knots" in ds.variables or "table_coef" in ds.variables:
        for name in ("table_knots", "table_coef"):
            if name not in ds.variables:
                raise bad(name, "is missing (the other table variable is there)")
        try:
            tables = _check_tables((ds["table_knots"].values, ds["table_coef"].values),
                                   params.ly if params is not None else None)
        except ValueError as err:
            raise ValueError(f"{source}: variables 'table_knots' / 'table_coef': {err}") from None
    return state, params, tables


def load_checkpoint(path, group=None):
    """(state, params, tables) from a file of :meth:`State.save`; params and tables are None
    when the file does not hold them. ``group``: the netCDF group (e.g. "final_state" of a
    :class:`~particles.SimulationResult` file)."""
    import xarray as xr

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"no particle state file {path!r}")
    where = repr(path) if group is None else f"{path!r} (group {group!r})"
    try:
        with xr.open_dataset(path, engine="h5netcdf", group=group) as ds:
            ds = ds.load()
    except (OSError, ValueError, KeyError) as err:
        raise ValueError(f"{where} is not a readable netCDF-4 particle state: {err}") from None
    return _read_checkpoint(ds, where)


def _check_tables(tables, ly):
    try:
        knots, coef = tables
    except (TypeError, ValueError):
        raise ValueError("tables must be a tuple (knots, coef)") from None
    knots = np.ascontiguousarray(knots, dtype=np.float64)
    coef = np.ascontiguousarray(coef, dtype=np.float64)
    if knots.ndim != 1 or knots.size < 2:
        raise ValueError(f"tables knots must be a 1-d array of >= 2 values, got shape {knots.shape}")
    if not np.all(np.diff(knots) > 0):
        raise ValueError("tables knots must be strictly increasing")
    if coef.shape != (knots.size - 1, 7, 4):
        raise ValueError(f"tables coef must have shape {(knots.size - 1, 7, 4)}, got {coef.shape}")
    if not (np.all(np.isfinite(knots)) and np.all(np.isfinite(coef))):
        raise ValueError("tables must be finite")
    if ly is not None and not (knots[0] <= 0.0 and knots[-1] >= ly):
        raise ValueError(f"tables must cover the channel [0, {ly}], knots span [{knots[0]}, {knots[-1]}]")
    return knots, coef


def uniform_tables(ly, shear_rate, D):
    """Tables of a uniform flow: U = shear_rate (y - ly/2), constant D (3x3 PSD)."""
    D = np.asarray(D, dtype=float)
    if D.shape != (3, 3):
        raise ValueError(f"D must have shape (3, 3), got {D.shape}")
    knots = np.array([0.0, float(ly)])
    coef = np.zeros((1, 7, 4))
    coef[0, 0, 0] = -0.5 * shear_rate * ly
    coef[0, 0, 1] = shear_rate
    coef[0, 1:, 0] = [D[0, 0], D[1, 1], D[2, 2], D[0, 1], D[0, 2], D[1, 2]]
    return knots, coef


def evaluate_flow(tables, y):
    """Mean velocity U (M,) and diffusion tensor D (M, 3, 3) of the tables at positions y."""
    knots, coef = _check_tables(tables, None)
    y = np.ascontiguousarray(np.atleast_1d(np.asarray(y, dtype=np.float64)).ravel())
    if not np.all(np.isfinite(y)):
        raise ValueError("y must be finite")
    v = _eval_flow_many(knots, coef, *make_lut(knots), y)
    D = np.empty((y.size, 3, 3))
    for (i, j), c in zip([(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)], range(1, 7)):
        D[:, i, j] = D[:, j, i] = v[:, c]
    return v[:, 0].copy(), D


def initial_state(params, tables, n):
    """Random non-overlapping positions, velocity U(y) e_x + N(0, tau_v D(y)).

    Raises ValueError naming 'n' / 'volume_fraction' when random sequential addition
    cannot place the spheres (2000 trials per sphere).
    """
    if not isinstance(params, EngineParams):
        raise ValueError("params must be an EngineParams")
    knots, coef = _check_tables(tables, params.ly)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    n = int(n)
    d = params.diameter
    ybc = Y_BOUNDARIES[params.y_boundary]
    phi = n * math.pi * d ** 3 / 6.0 / (params.lx * params.ly * params.lz)
    if phi > 0.35:  # beyond what random sequential addition reaches in practice (jams at ~0.38)
        raise ValueError(f"n = {n} gives volume_fraction = {phi:.3g}: too dense for random placement (max 0.35)")
    pos, placed = _place_random(n, params.lx, params.ly, params.lz, d, ybc, params.seed, 2000)
    if placed < n:
        raise ValueError(f"n = {n} (volume_fraction = {phi:.3g}) cannot be placed without overlap: "
                         f"only {placed} spheres fitted")
    vals = _eval_flow_many(knots, coef, *make_lut(knots), pos[:, 1].copy())
    z = _gauss_block(params.seed, np.arange(n, dtype=np.int64), 0, STREAM_VELOCITY)
    vel = np.empty((n, 3))
    sq = math.sqrt(params.tau_v)
    for i in range(n):
        l00, l10, l11, l20, l21, l22 = _chol3_psd(*vals[i, 1:])
        vel[i, 0] = vals[i, 0] + sq * l00 * z[i, 0]
        vel[i, 1] = sq * (l10 * z[i, 0] + l11 * z[i, 1])
        vel[i, 2] = sq * (l20 * z[i, 0] + l21 * z[i, 1] + l22 * z[i, 2])
    return State(pos, vel, 0, 0.0)


class EngineError(RuntimeError):
    """The dynamics could not continue (inelastic collapse, box too small for the speeds)."""


_STATUS = {
    1: "too many collisions within one time step (inelastic collapse?): raise the restitution "
       "less, or reduce dt",
    2: "the box is too small for the velocities: a sphere could reach its own periodic image "
       "within one step; reduce dt or enlarge the box",
    3: "internal error in the collision engine",
}


class Stepper:
    """:func:`advance` for many calls with the same parameters, keeping what can be kept.

    It validates the parameters and tables once, keeps the work arrays of the collision
    engine (about 610 B per particle, 660 with threads) between calls, so that fresh
    memory is not paged in on every call (2 ms for 8000 particles, 2-3 time steps of run
    13), and times the steps to choose the length of the collision window
    (``_tuning.WindowTuner``). The results are those of :func:`advance`, bit for bit:
    none of this changes a number. Calls from
    several threads wait for one another (the work arrays are shared): for parallel runs
    use one Stepper per run.

    Parameters
    ----------
    params : EngineParams
    tables : (knots, coef)
        Flow tables (see ``_flowkernel``) covering [0, ly].
    max_events_per_step : int, optional
        Cap on the collisions processed within one step (default 100 N + 10000); past
        it an EngineError reports a probable inelastic collapse.

    Examples
    --------
    >>> import numpy as np
    >>> p = EngineParams(lx=50.0, ly=20.0, lz=50.0, diameter=1.0, tau_v=10.0, dt=0.5)
    >>> tables = uniform_tables(p.ly, 0.0, np.diag([1e-3, 1e-3, 1e-3]))
    >>> stepper = Stepper(p, tables)
    >>> s = initial_state(p, tables, 100)
    >>> for _ in range(3):
    ...     s, counts = stepper.advance(s, 5)
    >>> bool(np.array_equal(s.pos, advance(initial_state(p, tables, 100), p, tables, 15)[0].pos))
    True
    """

    CHUNK_PARTICLE_STEPS = 200_000   # per timed call of the step loop (a measurement of the
    CHUNK_MIN_STEPS = 10             # tuner): ~20 ms, the call itself costs ~20 us

    def __init__(self, params, tables, max_events_per_step=None):
        if not isinstance(params, EngineParams):
            raise ValueError("params must be an EngineParams")
        knots, coef = _check_tables(tables, params.ly)
        if max_events_per_step is not None and (
                isinstance(max_events_per_step, bool) or not isinstance(max_events_per_step, (int, np.integer))
                or max_events_per_step < 1):
            raise ValueError(f"max_events_per_step must be an integer >= 1, got {max_events_per_step!r}")
        self._params = params
        self._lock = threading.Lock()      # one call at a time: the work arrays are shared
        self._max_events = max_events_per_step
        self._tables = (knots, coef) + make_lut(knots)
        self._scheme = scheme_constants(params.scheme, params.dt, params.tau_v)
        self._ws = None
        self._last = None          # the state the last call returned
        self.tuner = WindowTuner(WINDOW_STEPS)

    @property
    def params(self):
        """The EngineParams this Stepper was made for."""
        return self._params

    def _workspace(self, n):
        p = self._params
        sort_every = SORT_EVERY if n >= SORT_MIN else 0
        if self._ws is None or self._ws[0] != n:
            self._ws = (n, sort_every, new_workspace(n, p.collisions, p.lx, p.ly, p.lz, sort_every))
        return self._ws[1:]

    def advance(self, state, nsteps):
        """Advance ``state`` by ``nsteps`` time steps of length params.dt.

        Returns
        -------
        state : State
            The new state (inputs are not modified).
        counts : (2,) int64
            [particle_particle, particle_wall] collisions during these steps.
        """
        p = self._params
        if not isinstance(state, State):
            raise ValueError("state must be a State")
        if isinstance(nsteps, bool) or not isinstance(nsteps, (int, np.integer)) or nsteps < 0:
            raise ValueError(f"nsteps must be an integer >= 0, got {nsteps!r}")
        if state.le_offset >= p.lx:
            raise ValueError(f"state.le_offset must lie in [0, lx), got {state.le_offset}")
        with self._lock:
            return self._advance(state, int(nsteps))

    def _advance(self, state, nsteps):
        p = self._params
        n = state.n
        max_events = 100 * n + 10000 if self._max_events is None else int(self._max_events)
        pos = np.array(state.pos, dtype=np.float64, order="C")
        vel = np.array(state.vel, dtype=np.float64, order="C")
        counts = np.zeros(2, dtype=np.int64)
        sort_every, ws = self._workspace(n)
        run = _run_steps_serial
        if p.threads > 1:
            numba.set_num_threads(min(p.threads, numba.config.NUMBA_NUM_THREADS))
            run = _run_steps_parallel
        tune = p.collisions and n > 1
        kick = Kick(*self._tables, *self._scheme, p.seed)
        box = make_box(p.lx, p.ly, p.lz, p.diameter, Y_BOUNDARIES[p.y_boundary], p.shear_rate)
        step, offset, left = state.step, state.le_offset, nsteps
        resume = state is self._last     # the collision window of the last call goes on
        self._last = None                # re-armed only by a call that completes
        while True:
            k = min(left, max(self.CHUNK_MIN_STEPS, -(-self.CHUNK_PARTICLE_STEPS // n))) if tune else left
            window = self.tuner.next_k()
            t0 = time.perf_counter()
            stepping = Stepping(p.dt, p.collisions, p.restitution, p.wall_restitution, max_events, sort_every,
                                window)
            status, offset, grown = run(pos, vel, kick, box, stepping, step, k, offset, resume, counts, ws)
            if status != 0:
                self._ws = None      # the work arrays may be left in any state
                raise EngineError(_STATUS.get(status, f"engine status {status}"))
            ws = ws._replace(**dict(zip(GROWN, grown)))
            self._ws = (n, sort_every, ws)
            resume = True
            if tune and k > 0:
                self.tuner.record(window, (time.perf_counter() - t0) / (n * k))
            step += k
            left -= k
            if left == 0:
                break
        if p.y_boundary != "lees-edwards":
            offset = 0.0
        self._last = State._handed_over(pos, vel, step, offset)
        return self._last, counts


def advance(state, params, tables, nsteps, max_events_per_step=None):
    """Advance ``state`` by ``nsteps`` time steps of length params.dt.

    Parameters
    ----------
    state : State
    params : EngineParams
    tables : (knots, coef)
        Flow tables (see ``_flowkernel``) covering [0, ly].
    nsteps : int >= 0
    max_events_per_step : int, optional
        Cap on the collisions processed within one step (default 100 N + 10000); past
        it an EngineError reports a probable inelastic collapse.

    Returns
    -------
    state : State
        The new state (inputs are not modified).
    counts : (2,) int64
        [particle_particle, particle_wall] collisions during these steps.

    Notes
    -----
    Pure: the same inputs give bit-identical outputs, whatever ``params.threads``. For
    many calls with the same parameters, :class:`Stepper` avoids the set-up of each.
    """
    if not isinstance(state, State):
        raise ValueError("state must be a State")
    return Stepper(params, tables, max_events_per_step).advance(state, nsteps)


def min_gap_over_d(state, params):
    """Smallest centre distance over all pairs (periodic and Lees-Edwards images) divided by d."""
    pos = np.ascontiguousarray(state.pos)
    n = pos.shape[0]
    if n < 2:
        return math.inf
    ybc = Y_BOUNDARIES[params.y_boundary]
    off = state.le_offset if ybc == 2 else 0.0
    if n <= 2000:
        r = _min_dist_brute(pos, params.lx, params.ly, params.lz, ybc, off)
    else:
        vol = params.lx * params.ly * params.lz
        c = max(params.diameter, (vol / n) ** (1.0 / 3.0))
        while True:
            r = _min_dist_cells(pos, params.lx, params.ly, params.lz, ybc, off, c)
            if r <= c:
                break
            if not np.isfinite(r) and 3 * c > min(params.lx, params.lz):
                r = _min_dist_brute(pos, params.lx, params.ly, params.lz, ybc, off)
                break
            c *= 2.0
    return r / params.diameter
