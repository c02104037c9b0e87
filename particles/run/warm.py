"""Fill numba's on-disk cache with the engine's kernels, so that the first run pays no compile,
and compile a cold cache in parallel.

:func:`compile_in_parallel` compiles, in a pool of processes, the kernels that a run calls
(:func:`ffs.particles.run.cache.compile_kernels`, ``ffs compile``, runs it and then two tiny
simulations that load them).

:func:`warm_if_cold`, called by every ``simulate``, does the same parallel compile when the
step loop of the run's binding is not in the cache (one read of its cache index); with a warm
cache it does nothing else.

The parallel compile. numba compiles a kernel's callees as it types the kernel, and looks each
one up in its cache first; so a callee compiled beforehand in another process, with the
argument types the caller gives it, is loaded, not compiled again. The step loop takes most
of a cold compile, so the units below are the loop's direct callees (the flight, the window
build, the passes), with the kernels that a run calls from Python (placement, initial
velocities, the sampling, the overlap check); each unit compiles its kernels with
``Dispatcher.compile`` for the types of the arguments of a tiny run, without running them.
The units are shared out between the main process and ``workers - 1`` spawned processes,
balanced by their compile times (``COST``, CPU seconds from benchmarks/cold_start.py); the
step loops themselves come last, once their callees are in the cache. A unit that fails only
leaves its kernels to be compiled where they are first called.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import sys
import time

import numpy as np
from numba import typeof
from numba.core import event

__all__ = ["warm_if_cold", "compile_in_parallel", "default_workers"]

#: Processes of the parallel compile (the main one included); 0 or 1: none, the kernels are
#: compiled where they are called.
WORKERS_ENV = "FFS_COMPILE_WORKERS"

#: Compile CPU seconds of each unit (with its callees), for the share-out; by threads > 1.
COST = {False: {"flight": 17.0, "window": 8.0, "kick": 5.0, "passes": 4.0, "velocities": 2.5, "placement": 2.5,
                "sampling": 0.3, "gap": 0.4, "loop": 8.0},
        True: {"window": 8.0, "kick": 5.0, "passes": 4.0, "loop": 8.0}}
#: The units compiled in the second round: the step loops, once their callees are in the cache,
#: and beside them the kernels that only Python calls.
LATE = ("loop", "velocities", "placement", "sampling", "gap")


class _Count(event.Listener):
    """Counts the kernels of ffs.particles that numba compiles (not those it loads from its cache)."""

    def __init__(self):
        self.compiled = 0

    def on_start(self, ev):
        disp = ev.data.get("dispatcher")
        module = getattr(getattr(disp, "py_func", None), "__module__", None) or ""
        self.compiled += module.startswith("ffs.particles")

    def on_end(self, ev):
        pass


def _tiny_config(threads):
    from .config import SimulationConfig

    return SimulationConfig(lx=12.0, ly=6.0, lz=12.0, n=24, diameter=1.0, tau_v=1.0, dt=0.1, warmup=0.5,
                            sample=0.5, sample_every=2, D={"xx": 1e-2, "yy": 1e-2, "zz": 1e-2}, threads=int(threads))


def _sig(*args):
    return tuple(typeof(a) for a in args)


class _Run:
    """The arguments of the step loop and of its callees for a tiny run on ``threads``, built
    as Stepper._advance and the loop build them (records of _kernels.records)."""

    def __init__(self, threads):
        from ffs.particles._kernels import records as rec
        from ffs.particles._kernels.records import make_box
        from ffs.particles.engine import params as engine_params
        from ffs.particles.engine import stepping

        cfg = _tiny_config(threads)
        p = cfg.engine_params
        self.threaded = stepping._threaded(p.threads)
        st = stepping.Stepper(p, cfg.flow)
        n = cfg.n_particles
        self.n, self.params, self.flow = n, p, st.flow
        self.pos, self.vel = np.zeros((n, 3)), np.zeros((n, 3))
        self.counts = np.zeros(2, dtype=np.int64)
        self.sort_every, ws = st._workspace(n)
        self.ws = ws
        self.kick = rec.Kick(*st._tables, *st._scheme, p.seed, st._kick_words)
        self.box = make_box(p.lx, p.ly, p.lz, p.diameter, engine_params.Y_BOUNDARIES[p.y_boundary], p.shear_rate)
        self.run = rec.Stepping(p.dt, p.collisions, p.restitution, p.wall_restitution, 100 * n + 10000,
                                self.sort_every, st.tuner.next_k())
        self.rows = rec.Rows(ws.ids, self.pos, self.vel, ws.tref, ws.cnt)
        self.win = rec.Window(ws.wbox, ws.nw, ws.outside)
        self.flags = rec.Flags(ws.escaped, ws.wflag, ws.esc, ws.wcand)
        self.lat = rec.Lattice(ws.cstart, ws.ent, ws.ek, ws.grid)
        self.ovf = rec.Overflow(ws.head, ws.nodes, ws.orng, ws.touched, ws.touched_count, ws.ovf_flag, ws.ovf_list,
                                ws.ovf_meta)
        self.store = rec.Events(ws.ev, ws.evt, ws.ht, ws.hi, ws.ev_meta)
        self.pairs = rec.Pairs(ws.pairs, ws.window[0], ws.adj_start, ws.adj)
        self.step = np.int64(0)
        self.f = 0.0
        self.yes = np.bool_(True)

    @property
    def passes(self):
        from ffs.particles._kernels import parallel, serial

        return parallel if self.threaded else serial


def _unit_flight(r):
    from ffs.particles._kernels.flight import _flight_window

    run = r.run
    _flight_window.compile(_sig(r.rows, r.win, r.pairs, r.flags, r.lat, r.ovf, r.store, r.box, run.dt, r.f,
                                run.e_pair, run.e_wall, run.max_events, r.yes, r.yes))


def _unit_window(r):
    r.passes.build_window.compile(_sig(r.rows, r.win, r.pairs, r.lat, r.ws.klo, r.ws.khi, r.ws.ebox,
                                       r.run.window_steps, r.run.dt, r.box))


def _unit_kick(r):
    r.passes.kick_pass.compile(_sig(r.ws.ids, r.pos, r.vel, r.kick, r.step))


def _unit_passes(r):
    from ffs.particles._kernels.stepper import _permute_rows, _sort_in_space

    ps, ws, run = r.passes, r.ws, r.run
    ps.flag_pass.compile(_sig(r.pos, r.vel, r.win, r.flags, run.dt, r.box, r.yes))
    ps.finish_pass.compile(_sig(ws.ids, r.pos, r.vel, ws.tref, r.win, run.dt, r.box, r.f, r.yes, r.kick, r.step))
    ps.free_pass.compile(_sig(r.pos, r.vel, run.dt, r.box, run.e_wall, r.f, ws.wall_hits))
    if not r.threaded:
        _sort_in_space.compile(_sig(ws.ids, r.pos, r.vel, ws.sort_cells, r.step, r.step, r.step, r.f, r.f, r.f,
                                    ws.wbox, ws.ent))
        _permute_rows.compile(_sig(ws.ids, r.pos, r.vel, ws.wbox, r.yes))


def _unit_placement(r):
    from ffs.particles._kernels.cells import _place_random

    p = r.params
    _place_random.compile(_sig(r.n, p.lx, p.ly, p.lz, p.diameter, 0, p.seed, 2000))


def _unit_velocities(r):
    from ffs.particles._kernels.kicks import _initial_velocities

    k = r.kick
    _initial_velocities.compile(_sig(r.pos, k.knots, k.coef, k.lut, k.inv, r.f, r.params.seed))


def _unit_sampling(r):
    from ffs.particles._kernels.sampling import _bin_moments

    from .sampling import _snapshot

    pos, vel = _snapshot(r.pos, r.vel)      # read-only, as the sampling gives them
    _bin_moments.compile(_sig(pos, vel, r.f, r.f, r.pos, r.counts, np.zeros((2, 4)), np.zeros((2, 10))))


def _unit_gap(r):
    from ffs.particles._kernels.cells import _min_dist_brute

    from .sampling import _snapshot

    p = r.params
    pos, _ = _snapshot(r.pos, r.vel)        # a State's positions are read-only
    _min_dist_brute.compile(_sig(pos, p.lx, p.ly, p.lz, 0, r.f))


def _unit_loop(r):
    from ffs.particles._kernels.stepper import _run_steps_parallel, _run_steps_serial

    loop = _run_steps_parallel if r.threaded else _run_steps_serial
    loop.compile(_sig(r.pos, r.vel, r.kick, r.box, r.run, r.step, r.step, r.f, r.yes, r.yes, r.yes, r.counts, r.ws))


UNITS = {name[len("_unit_"):]: fn for name, fn in globals().items() if name.startswith("_unit_")}


def _run_units(units, quiet=True):
    """Compile the units [(name, threads)] here; returns (kernels compiled, names of failed units)."""
    from ffs.particles.engine import compiling

    if quiet:
        compiling.NOTICE.said = True      # the main process says it
    count, failed, runs = _Count(), [], {}
    with event.install_listener("numba:compile", count):
        for name, threads in units:
            try:
                r = runs.get(threads > 1) or runs.setdefault(threads > 1, _Run(threads))
                UNITS[name](r)
            except Exception:       # noqa: BLE001  (its kernels compile where they are first called)
                failed.append(name)
    return count.compiled, failed


def default_workers():
    """Processes of the parallel compile: FFS_COMPILE_WORKERS, else the CPUs this process may use."""
    env = os.environ.get(WORKERS_ENV, "").strip()
    if env:
        return max(int(env), 1)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _share(units, workers):
    """The units in ``workers`` groups of about equal cost, the costliest first (longest processing time)."""
    groups = [[0.0, []] for _ in range(workers)]
    for u in sorted(units, key=lambda u: -COST[u[1] > 1][u[0]]):
        g = min(groups, key=lambda g: g[0])
        g[0] += COST[u[1] > 1][u[0]]
        g[1].append(u)
    return [g[1] for g in groups if g[1]]


def _child():
    """A spawned process of the parallel compile: the units of argv, its result on stdout."""
    import sys

    units = [(name, int(t)) for name, t in (a.split(":") for a in sys.argv[1:])]
    compiled, failed = _run_units(units)
    print(json.dumps([compiled, failed]))


def _start(group):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    cmd = [sys.executable, "-c", "from ffs.particles.run.warm import _child; _child()"]
    return subprocess.Popen(cmd + [f"{name}:{t}" for name, t in group], env=env, stdout=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, text=True)


def _result(proc):
    out, _ = proc.communicate()
    try:
        compiled, failed = json.loads(out.strip().splitlines()[-1])
        return compiled, failed
    except (ValueError, IndexError):       # a failed process: its kernels compile where called
        return 0, ["process"]


def compile_in_parallel(threads=(1,), workers=None, check=None):
    """Compile the kernels of runs on each thread count of ``threads`` into numba's cache, in
    ``workers`` processes (default :func:`default_workers`; the main one is one of them):
    first the step loop's callees and the kernels a run calls from Python, then the step
    loops. The other processes are fresh interpreters (``python -c``), which import ffs and
    not the caller's main module. ``check``: called while the main process waits (may raise
    to stop; the processes are then ended). Returns {"compiled": kernels compiled,
    "failed": units that failed, "workers": processes}."""
    workers = default_workers() if workers is None else max(int(workers), 1)
    kinds = sorted({int(k) > 1 for k in threads})
    units = [(name, 2 if t else 1) for t in kinds for name in COST[t]]
    first = [u for u in units if u[0] not in LATE]
    late = [u for u in units if u[0] in LATE]
    compiled, failed, procs = 0, [], []
    if workers <= 1:
        compiled, failed = _run_units(first + late, quiet=False)
        return {"compiled": compiled, "failed": failed, "workers": 1}
    try:
        for wave in (_share(first, workers), _share(late, workers)):
            procs = [_start(g) for g in wave[1:]]
            c, f = _run_units(wave[0], quiet=False)
            compiled, failed = compiled + c, failed + f
            while check is not None and any(p.poll() is None for p in procs):
                check()
                time.sleep(0.1)
            for p in procs:
                c, f = _result(p)
                compiled, failed = compiled + c, failed + f
            procs = []
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    return {"compiled": compiled, "failed": failed, "workers": workers}


def _loop_cached(threaded):
    """Whether the step loop of the binding is in numba's cache for this source and CPU (the
    index of its cache entries, read without loading them)."""
    from ffs.particles._kernels.stepper import _run_steps_parallel, _run_steps_serial

    loop = _run_steps_parallel if threaded else _run_steps_serial
    try:
        index = loop._cache._cache_file._load_index()
        magic = loop.targetctx.codegen().magic_tuple()
    except Exception:       # noqa: BLE001  (no cache: nothing to warm)
        return True
    return any(isinstance(key, tuple) and len(key) > 1 and key[1] == magic for key in index)


def warm_if_cold(threads=1, check=None):
    """Compile the kernels of a run on ``threads`` in parallel (:func:`compile_in_parallel`)
    when its step loop is not in numba's cache and FFS_COMPILE_WORKERS allows more than one
    process; returns its result, or None (warm cache, or no parallel compile)."""
    threaded = int(threads) > 1
    if _loop_cached(threaded) or default_workers() <= 1 or multiprocessing.current_process().daemon:
        return None
    return compile_in_parallel((threads,), check=check)
