"""The time steps of the engine: placement, :func:`advance` and :class:`Stepper`.

Each time step dt (docs/particles.md):

1. kick: every velocity gets the drag toward U(y) and the fluctuating force of
   eq. (2.6), integrated over dt with U and D frozen at the start-of-step position
   ("exact" Ornstein-Uhlenbeck step, or "euler" = eqs. 2.10-2.11);
2. flight: all particles move ballistically for dt with exact, time-ordered
   hard-sphere and wall collisions, then the periodic / Lees-Edwards maps bring them
   back into the box.

Random numbers are Philox4x32-10 keyed on (seed, particle, step) (:mod:`ffs.particles.engine.rng`),
so a run does not depend on the thread count and
``advance(advance(s, k), k) == advance(s, 2k)`` bit for bit.

Wall units throughout: lengths nu/u*, times nu/u*^2, velocities u*.

Examples
--------
>>> import numpy as np
>>> p = EngineParams(lx=50.0, ly=20.0, lz=50.0, diameter=1.0, tau_v=10.0, dt=0.5)
>>> flow = Flow.uniform(p.ly, 0.0, {"xx": 1e-3, "yy": 1e-3, "zz": 1e-3})
>>> s0 = initial_state(p, flow, 100)
>>> s1, counts = advance(s0, p, flow, 10)
>>> s1.step, bool(min_gap_over_d(s1, p) >= 1.0)
(10, True)
"""
import math
import threading
import time
from typing import NamedTuple

import numba
import numpy as np

from ffs.flow.profiles import Flow, as_flow  # Flow: the examples above
from ffs.particles import convert
from ffs.particles._kernels.cells import _min_dist_brute, _min_dist_cells, _place_random
from ffs.particles._kernels.flowkernel import make_lut
from ffs.particles._kernels.kicks import (_initial_velocities, _kick_steps_parallel, _kick_steps_serial, kick_words,
                                          scheme_constants)
from ffs.particles._kernels.records import LEES_EDWARDS, Kick, Stepping, Workspace, make_box
from ffs.particles._kernels.stepper import (GROWN, SORT_EVERY, SORT_MIN, WINDOW_STEPS, _run_steps_parallel,
                                            _run_steps_serial, new_workspace, workspace_nbytes)
from ffs.particles._kernels.tuning import WindowTuner
from ffs.particles.errors import EngineError

from . import compiling  # noqa: F401  (its listener says when the kernels compile)
from .params import Y_BOUNDARIES, EngineParams, check_placement
from .state import State

__all__ = ["Stepper", "initial_state", "advance", "min_gap_over_d", "kick_steps"]


def _threaded(threads):
    """Whether a call with ``threads`` runs the parallel binding; if so, numba's thread count
    is set for it (at most what numba was started with)."""
    if threads > 1:
        numba.config.reload_config()   # the environment's NUMBA_NUM_THREADS, before the threads start
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    return threads > 1


def initial_state(params, flow, n):
    """Random non-overlapping positions, velocity U(y) e_x + N(0, tau_v D(y)).

    Parameters
    ----------
    params : EngineParams
    flow : Flow or (knots, coef)
        Covering [0, ly].
    n : int >= 1

    Raises ValueError naming 'n' / 'volume_fraction' when the spheres are too many for
    random sequential addition (:func:`ffs.particles.engine.params.check_placement`) or cannot be
    placed (2000 trials per sphere).
    """
    if not isinstance(params, EngineParams):
        raise ValueError("params must be an EngineParams")
    knots, coef = as_flow(flow, params.ly).tables()
    n = convert.count("n", n)
    d = params.diameter
    check_placement(n, d, params.lx, params.ly, params.lz, params.y_boundary)
    pos, placed = _place_random(n, params.lx, params.ly, params.lz, d, Y_BOUNDARIES[params.y_boundary],
                                params.seed, 2000)
    if placed < n:
        phi = n * math.pi * d ** 3 / 6.0 / (params.lx * params.ly * params.lz)
        raise ValueError(f"n = {n} (volume_fraction = {phi:.3g}) cannot be placed without overlap: "
                         f"only {placed} spheres fitted")
    vel = _initial_velocities(pos, knots, coef, *make_lut(knots), math.sqrt(params.tau_v), params.seed)
    return State(pos, vel, 0, 0.0)


_STATUS = {
    1: "too many collisions within one time step (inelastic collapse?): raise the restitution "
       "less, or reduce dt",
    2: "the box is too small for the velocities: a sphere could reach its own periodic image "
       "within one step; reduce dt or enlarge the box",
    3: "internal error in the collision engine",
}


class _Work(NamedTuple):
    """The work arrays of a Stepper: for ``n`` particles, rows sorted every ``sort_every`` steps
    (0: never), the :class:`~ffs.particles._kernels.records.Workspace` ``ws``."""
    n: int
    sort_every: int
    ws: Workspace


class Stepper:
    """:func:`advance` for many calls with the same parameters, keeping what can be kept.

    It validates the parameters and tables once, keeps the work arrays of the collision
    engine (at most 300 B per particle, tested; :attr:`work_nbytes`, measured by
    benchmarks/report.py) between calls, so that fresh memory is not paged in on every call
    (as much as a few time steps of run 13), and times the steps to choose the length of the
    collision window (``_tuning.WindowTuner``). The results are those of :func:`advance`, bit for bit:
    none of this changes a number. Calls from
    several threads wait for one another (the work arrays are shared): for parallel runs
    use one Stepper per run.

    Parameters
    ----------
    params : EngineParams
    flow : Flow or (knots, coef)
        The flow (mean velocity and D_ij(y)), or its tables, covering [0, ly].
    max_events_per_step : int, optional
        Cap on the collisions processed within one step (default 100 N + 10000); past
        it an EngineError reports a probable inelastic collapse.

    Examples
    --------
    >>> import numpy as np
    >>> p = EngineParams(lx=50.0, ly=20.0, lz=50.0, diameter=1.0, tau_v=10.0, dt=0.5)
    >>> flow = Flow.uniform(p.ly, 0.0, {"xx": 1e-3, "yy": 1e-3, "zz": 1e-3})
    >>> stepper = Stepper(p, flow)
    >>> s = initial_state(p, flow, 100)
    >>> for _ in range(3):
    ...     s, counts = stepper.advance(s, 5)
    >>> bool(np.array_equal(s.pos, advance(initial_state(p, flow, 100), p, flow, 15)[0].pos))
    True
    """

    CHUNK_PARTICLE_STEPS = 200_000   # per timed call of the step loop (a measurement of the
    CHUNK_MIN_STEPS = 10             # tuner), long against the call's own cost
    FREE_CHUNK_PARTICLE_STEPS = 2_000_000   # per call without collisions, when advance has a stop

    def __init__(self, params, flow, max_events_per_step=None):
        if not isinstance(params, EngineParams):
            raise ValueError("params must be an EngineParams")
        self._flow = as_flow(flow, params.ly)
        knots, coef = self._flow.tables()
        if max_events_per_step is not None:
            max_events_per_step = convert.count("max_events_per_step", max_events_per_step)
        self._params = params
        self._lock = threading.Lock()      # one call at a time: the work arrays are shared
        self._max_events = max_events_per_step
        self._tables = (knots, coef) + make_lut(knots)
        self._scheme = scheme_constants(params.scheme, params.dt, params.tau_v)
        self._kick_words = kick_words(params.threads)
        self._work = None          # the _Work of the last call's particle count
        self._last = None          # the state the last call returned
        self.tuner = WindowTuner(WINDOW_STEPS)

    @property
    def params(self):
        """The EngineParams this Stepper was made for."""
        return self._params

    @property
    def flow(self):
        """The Flow this Stepper was made for."""
        return self._flow

    @property
    def work_nbytes(self):
        """Bytes of the work arrays this Stepper holds (0 before its first call); the State
        a call returns (pos and vel, 48 B per particle) comes on top."""
        return 0 if self._work is None else workspace_nbytes(self._work.ws) + self._kick_words.nbytes

    def _workspace(self, n):
        p = self._params
        if self._work is None or self._work.n != n:
            sort_every = SORT_EVERY if n >= SORT_MIN else 0
            self._work = _Work(n, sort_every, new_workspace(n, p.collisions, p.lx, p.ly, p.lz, sort_every,
                                                            p.threads > 1))
        return self._work.sort_every, self._work.ws

    def advance(self, state, nsteps, stop=None):
        """Advance ``state`` by ``nsteps`` time steps of length params.dt.

        ``stop``, a callable, is called between the calls of the compiled step loop (about
        every CHUNK_PARTICLE_STEPS particle steps, FREE_CHUNK_PARTICLE_STEPS without
        collisions): an exception it raises ends the call, ``state`` left as it was (a run
        stopped by a signal, :mod:`ffs.particles.run.interrupt`).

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
        nsteps = convert.integer("nsteps", nsteps, lo=0)
        state.check_fits(p, positions=False)
        with self._lock:
            return self._advance(state, nsteps, stop)

    def _advance(self, state, nsteps, stop=None):
        p = self._params
        n = state.n
        max_events = 100 * n + 10000 if self._max_events is None else self._max_events
        pos = np.array(state.pos, dtype=np.float64, order="C")
        vel = np.array(state.vel, dtype=np.float64, order="C")
        counts = np.zeros(2, dtype=np.int64)
        sort_every, ws = self._workspace(n)
        run = _run_steps_parallel if _threaded(p.threads) else _run_steps_serial
        tune = p.collisions and n > 1
        kick = Kick(*self._tables, *self._scheme, p.seed, self._kick_words)
        box = make_box(p.lx, p.ly, p.lz, p.diameter, Y_BOUNDARIES[p.y_boundary], p.shear_rate)
        step, offset, left = state.step, state.le_offset, nsteps
        resume = state is self._last     # the collision window of the last call goes on
        self._last = None                # re-armed only by a call that completes
        first = True                     # rows in State order; the chunks between keep the sorted order
        while True:
            if tune:
                k = min(left, max(self.CHUNK_MIN_STEPS, -(-self.CHUNK_PARTICLE_STEPS // n)))
            else:
                k = left if stop is None else min(left, max(self.CHUNK_MIN_STEPS, -(-self.FREE_CHUNK_PARTICLE_STEPS // n)))
            window = self.tuner.next_k()
            t0 = time.perf_counter()
            stepping = Stepping(p.dt, p.collisions, p.restitution, p.wall_restitution, max_events, sort_every,
                                window)
            status, offset, grown = run(pos, vel, kick, box, stepping, step, k, offset, resume=resume,
                                        in_state_order=first, to_state_order=k == left, counts=counts, ws=ws)
            if status != 0:
                self._work = None    # the work arrays may be left in any state
                raise EngineError(_STATUS.get(status, f"engine status {status}"))
            ws = ws._replace(**dict(zip(GROWN, grown)))
            self._work = _Work(n, sort_every, ws)
            resume = True
            first = False
            if tune and k > 0:
                self.tuner.record(window, (time.perf_counter() - t0) / (n * k))
            step += k
            left -= k
            if left == 0:
                break
            if stop is not None:
                stop()
        if p.y_boundary != "lees-edwards":
            offset = 0.0
        self._last = State._handed_over(pos, vel, step, offset)
        return self._last, counts


def advance(state, params, flow, nsteps, max_events_per_step=None):
    """Advance ``state`` by ``nsteps`` time steps of length params.dt.

    Parameters
    ----------
    state : State
    params : EngineParams
    flow : Flow or (knots, coef)
        The flow, or its tables, covering [0, ly].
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
    return Stepper(params, flow, max_events_per_step).advance(state, nsteps)


def kick_steps(pos, vel, params, flow, nsteps, step0=0):
    """The kicks of ``nsteps`` time steps alone, positions frozen, in place on ``vel``.

    The bare loop of the velocity updates (drag and fluctuating force, the scheme and
    random numbers of the engine, compiled as the engine's kick pass is): the reference
    throughput of the engine's kicks. Uses ``params.threads`` threads.

    Parameters
    ----------
    pos, vel : (N, 3) float64 arrays, C-contiguous; ``vel`` writable
    params : EngineParams
    flow : Flow or (knots, coef)
    nsteps, step0 : int
        Steps to do and the step counter of the first.

    Examples
    --------
    >>> p = EngineParams(lx=50.0, ly=20.0, lz=50.0, diameter=1.0, tau_v=10.0, dt=0.5)
    >>> flow = Flow.uniform(p.ly, 0.0, {"xx": 1e-3})   # no force in y and z: pure decay there
    >>> s = initial_state(p, Flow.uniform(p.ly, 0.0, np.eye(3) * 1e-3), 10)
    >>> pos, vel = np.array(s.pos), np.array(s.vel)
    >>> kick_steps(pos, vel, p, flow, 5)
    >>> bool(np.allclose(vel[:, 1:], s.vel[:, 1:] * math.exp(-5 * 0.5 / 10.0), rtol=1e-12, atol=0.0))
    True
    """
    if not isinstance(params, EngineParams):
        raise ValueError("params must be an EngineParams")
    for name, a in (("pos", pos), ("vel", vel)):
        if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.ndim == 2 and a.shape[1] == 3
                and a.flags.c_contiguous):
            raise ValueError(f"{name} must be a C-contiguous float64 array of shape (N, 3)")
    if vel.shape != pos.shape or not vel.flags.writeable:
        raise ValueError("vel must be writable and have the shape of pos")
    knots, coef = as_flow(flow, params.ly).tables()
    lut, inv = make_lut(knots)
    c_decay, c_noise = scheme_constants(params.scheme, params.dt, params.tau_v)
    kick = _kick_steps_parallel if _threaded(params.threads) else _kick_steps_serial
    kick(pos, vel, knots, coef, lut, inv, c_decay, c_noise, params.seed, convert.integer("step0", step0, lo=0),
         convert.integer("nsteps", nsteps, lo=0), np.arange(pos.shape[0]), kick_words(params.threads))


def min_gap_over_d(state, params):
    """Smallest centre distance over all pairs (periodic and Lees-Edwards images) divided by d."""
    pos = np.ascontiguousarray(state.pos)
    n = pos.shape[0]
    if n < 2:
        return math.inf
    ybc = Y_BOUNDARIES[params.y_boundary]
    off = state.le_offset if ybc == LEES_EDWARDS else 0.0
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
