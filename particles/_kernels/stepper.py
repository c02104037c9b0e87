"""The time-step loop: kick (eq. 2.9 over dt), then free flight with collisions.

The loop is made by :func:`make_step_loop` from a module of passes: _serial (every pass
serial) or _parallel (the per-particle passes and the window build over ``prange``); both
loops are cached. The passes write only their own particles and their random numbers
depend only on (seed, particle, step), so both variants give bit-identical results.

Rows are reordered in space every ``sort_every`` steps (0: never; the engine uses
SORT_EVERY when N >= SORT_MIN) (better use of the caches for large N); the random
numbers stay keyed on the State index, collisions are computed with the smaller index
first and equal event times are ordered by index, so the results do not depend on the
row order (restarts stay bit-exact). The loop takes rows in State order or, between the
chunks of one Stepper.advance, in the order of the last sort; ``ids`` keeps that order
from call to call, so that a call starts from the last sort's order (a gather) instead
of sorting rows in State order again, which costs several times as much
(docs/performance.md, "Row order between calls").

Status codes returned: 0 ok, 1 too many events in a step (inelastic collapse?),
2 box too small for the velocities (a particle could meet its own image).
"""
import numpy as np
from numba import njit

from . import parallel as _parallel
from . import serial as _serial
from .cells import MAX_CELLS_PER_PARTICLE, _grid_dims
from .flight import META_SIZE, _flight_window
from .jit import threaded_copy
from .records import (Events, Flags, Grown, Lattice, Overflow, Pairs, Rows, Window, Workspace,
                       WORKSPACE)  # noqa: F401  (WORKSPACE: the names of the work arrays)

SORT_MIN = 20000
SORT_EVERY = 16
WINDOW_STEPS = 2    # steps served by one collision lattice and pair list (_window.py) at first
GROWN = Grown._fields   # the work arrays that the step loop enlarges and returns


@njit(cache=True, inline="always")
def _cell_key(pos, i, fx, fy, fz, nx, ny, nz):
    """The cell of row i in the sort lattice (nx, ny, nz cells; fx, fy, fz cells per length)."""
    ix = min(max(int(pos[i, 0] * fx), 0), nx - 1)
    iy = min(max(int(pos[i, 1] * fy), 0), ny - 1)
    iz = min(max(int(pos[i, 2] * fz), 0), nz - 1)
    return (ix * ny + iy) * nz + iz


@njit(cache=True)
def _sort_in_space(ids, pos, vel, cstart, nx, ny, nz, lx, ly, lz, rows, row_ids):
    """Reorder the rows (pos, vel, ids) by cell of a lattice of about one particle per cell,
    so that particles close in space are close in memory (counting sort, stable). ``rows``
    (n, 6) and ``row_ids`` (n,) are scratch: the window's boxes and entries, which the next
    window build writes anew (fresh memory would cost a page fault per 4 KB, docs/performance.md
    "Row order between calls"); the cell of a row is computed twice, not kept, for the same
    reason."""
    n = pos.shape[0]
    ncell = nx * ny * nz
    for c in range(ncell + 1):
        cstart[c] = 0
    fx = nx / lx
    fy = ny / ly
    fz = nz / lz
    for i in range(n):
        cstart[_cell_key(pos, i, fx, fy, fz, nx, ny, nz) + 1] += 1
    for c in range(ncell):
        cstart[c + 1] += cstart[c]
    for i in range(n):      # row i to the next place of its cell: in cell order, stable
        k = _cell_key(pos, i, fx, fy, fz, nx, ny, nz)
        d = cstart[k]
        cstart[k] += 1
        for c in range(3):  # element by element, not rows[d, :3] = pos[i]: see _permute_rows
            rows[d, c] = pos[i, c]
            rows[d, 3 + c] = vel[i, c]
        row_ids[d] = ids[i]
    for i in range(n):
        for c in range(3):
            pos[i, c] = rows[i, c]
            vel[i, c] = rows[i, 3 + c]
        ids[i] = row_ids[i]


@njit(cache=True)
def _permute_rows(ids, pos, vel, rows, to_state_order):
    """Rows (pos, vel) from the order ``ids`` gives into the order of the particle ids
    (``to_state_order``), or back; ``ids`` keeps the order it gives; ``rows`` (n, 6) is
    scratch (the window's boxes, as in _sort_in_space). One kernel for both: each costs a
    compile. Copies are loops: numba's array assignment compiles a shape check with its
    error message, seconds of a cold start (benchmarks/cold_start.py)."""
    for i in range(pos.shape[0]):
        for c in range(3):
            rows[i, c] = pos[i, c]
            rows[i, 3 + c] = vel[i, c]
    if to_state_order:
        for i in range(pos.shape[0]):
            for c in range(3):
                pos[ids[i], c] = rows[i, c]
                vel[ids[i], c] = rows[i, 3 + c]
    else:
        for i in range(pos.shape[0]):
            for c in range(3):
                pos[i, c] = rows[ids[i], c]
                vel[i, c] = rows[ids[i], 3 + c]


def new_workspace(n, collisions, lx, ly, lz, sort_every, threaded=False):
    """The work arrays of the step loop for n particles, an _records.Workspace: about 267 B
    per particle with collisions on one thread, 292 with threads (``ebox`` and ``wflag``
    have one row otherwise; with threads ``klo`` and ``khi``, which only the box pass and
    the lattice fill use, are views of the memory of ``ebox``, which is written after
    them). ``wall_hits`` has n rows only without collisions between particles, the only
    case that uses it. The event store starts at n / 8 events, the pair list at n / 4
    pairs and its adjacency at n / 2 rows; the step loop doubles them when full and returns
    them (a cut flight goes on where it stood: the same bits). The overflow nodes (and the
    cells they touch) are 2 n: a particle that finds them full joins the linear overflow
    list (_collisions._requery), which finds the same partners. The sort and the gathers
    of the rows (_sort_in_space, _permute_rows) use ``wbox`` and ``ent`` as scratch, dead
    then (a window starts after them), so these have n rows whenever rows are sorted.

    They are kept between calls (engine.Stepper): fresh memory costs page faults on every
    call, as much as a few time steps at run 13's size. Between calls they satisfy
    what the flight expects on entry (tref 0, ``head`` -1 except the cells in ``touched``,
    no overflow state), ``ids`` is a permutation of 0..n-1 (the rows' order after the last
    sort once ``sorted_once[0]`` is 1) and ``window`` holds (pairs listed, steps left) of
    the collision window; a call that fails may leave them in any state and the workspace must
    then be dropped.
    """
    m = n if collisions and n > 1 else 1
    ms = n if (collisions or sort_every > 0) and n > 1 else 1     # wbox and ent: the sort's scratch too
    ncell = max(64, MAX_CELLS_PER_PARTICLE * m) + 1
    nev = m // 8 + 64
    mt = m if threaded else 1     # rows of the arrays that only the threaded binding reads
    i8 = np.int64
    i4 = np.int32       # indices of particles, cells, nodes, pairs and events; wraps
    nx = ny = nz = 1
    if sort_every > 0 and n > 1:
        side = (lx * ly * lz / n) ** (1.0 / 3.0)
        nx, ny, nz = _grid_dims(lx, ly, lz, side, side, side, n, 1, 1)
    ebox = np.zeros((mt, 6))
    if threaded and m > 1:
        cells = ebox.reshape(-1).view(i4)       # 12 int32 per row: klo, khi, then unused
        klo, khi = cells[:3 * m].reshape(m, 3), cells[3 * m:6 * m].reshape(m, 3)
    else:
        klo, khi = np.zeros((m, 3), i4), np.zeros((m, 3), i4)
    ws = Workspace(
        ids=np.arange(n), wall_hits=np.zeros(n if m == 1 else 1, i8), tref=np.zeros(m), cnt=np.zeros(m, i8),
        klo=klo, khi=khi, cstart=np.zeros(ncell, i4), ent=np.zeros(ms, i4),
        ek=np.zeros((m, 4), i4), ovf_flag=np.zeros(m, np.bool_), ovf_list=np.zeros(m, i4), ovf_meta=np.zeros(3, i8),
        wbox=np.zeros((ms, 6)), ebox=ebox, nw=np.zeros((m, 2), i4), outside=np.zeros(m, np.bool_),
        escaped=np.zeros(m, np.bool_), wflag=np.zeros(mt, np.bool_), esc=np.zeros(m, i4), wcand=np.zeros(m, i4),
        adj_start=np.zeros(m + 1, i4), grid=np.zeros(9), window=np.zeros(2, i8), head=-np.ones(ncell, i4),
        nodes=np.zeros((2 * m + 64, 4), i4), orng=np.zeros((m, 6), i4), touched=np.zeros(2 * m + 64, i4),
        touched_count=np.zeros(1, i8), sort_cells=np.zeros(nx * ny * nz + 1, i8),
        sort_dims=np.array([nx, ny, nz], i8), sorted_once=np.zeros(1, i8), ev_meta=np.zeros(META_SIZE, i8),
        pairs=np.zeros((m // 4 + 16, 4), i4),
        adj=np.zeros((m // 2 + 32, 3), i4), ev=np.zeros((nev, 8), i8), evt=np.zeros(nev), ht=np.zeros(nev),
        hi=np.zeros(nev, i4))
    ws.orng[:, 1] = -1      # overflow cell ranges: none (upper < lower)
    return ws


def workspace_nbytes(ws):
    """Bytes of memory behind the arrays of the Workspace ``ws`` (views counted once)."""
    owners = {id(a.base if a.base is not None else a): a.base if a.base is not None else a for a in ws}
    return sum(a.nbytes for a in owners.values())


@njit(cache=True, inline="always")
def _records_of(pos, vel, ws):
    """The Rows (pos, vel and the rows of ``ws``), Window, Flags, Lattice, Overflow and
    Events of the Workspace ``ws`` (inlined: as a kernel of its own, LLVM spent long
    over the 40 fields of the Workspace; benchmarks/cold_start.py)."""
    return (Rows(ws.ids, pos, vel, ws.tref, ws.cnt), Window(ws.wbox, ws.nw, ws.outside),
            Flags(ws.escaped, ws.wflag, ws.esc, ws.wcand), Lattice(ws.cstart, ws.ent, ws.ek, ws.grid),
            Overflow(ws.head, ws.nodes, ws.orng, ws.touched, ws.touched_count, ws.ovf_flag, ws.ovf_list,
                     ws.ovf_meta),
            Events(ws.ev, ws.evt, ws.ht, ws.hi, ws.ev_meta))


def make_step_loop(passes):
    """The step loop bound to the passes of ``passes`` (the module _serial or _parallel:
    ``passes.kick_pass``, ``passes.build_window``, ``passes.flag_pass``,
    ``passes.finish_pass`` and ``passes.free_pass`` are what runs), to be compiled by the
    caller.

    The loop takes (pos, vel, kick, box, run, step0, nsteps, le_offset, resume,
    in_state_order, to_state_order, counts, ws): the rows to advance in place, an
    _records.Kick, Box and Stepping, the first step and the number of steps, the
    Lees-Edwards offset at the start, whether the collision window of the last call goes
    on (pos and vel must be where that call left them; ``ws.window`` keeps its pairs and
    steps left), whether the rows come in State order (else in the order ``ws.ids`` gives,
    as the last call left them) and whether they go back to it at the end, the collision
    counters (added to) and the Workspace. It returns (status, Lees-Edwards offset, the
    arrays of _records.Grown as a plain tuple: boxing a namedtuple for the caller runs Python
    code (numba unpickles its class) whose failure, e.g. a KeyboardInterrupt raised there by a
    signal, numba does not check, and the process crashes). ``passes.flag_pass`` returns a constant; the flight gets
    ``np.bool_`` of it, since a literal bool would compile the flight once per binding.

    The factories take a module, not the pass kernels themselves: numba caches a closure
    under a hash of what it closes over, and a module pickles by its name, the same in
    every process, where a compiled kernel pickles with an id drawn anew in each (its
    closure would never be found in the cache).
    """
    def run_steps(pos, vel, kick, box, run, step0, nsteps, le_offset, resume, in_state_order, to_state_order,
                  counts, ws):
        n, dt, ids = pos.shape[0], run.dt, ws.ids
        rows, win, flags, lat, ovf, store = _records_of(pos, vel, ws)
        window = ws.window
        pairs = Pairs(ws.pairs, window[0] if resume else 0, ws.adj_start, ws.adj)
        window_left = window[1] if resume else 0
        wall_hits = ws.wall_hits
        wall_hits[:] = 0
        events = run.collisions and n > 1
        sort_every = run.sort_every
        sorting = sort_every > 0 and n > 1
        if sorting and in_state_order and ws.sorted_once[0]:
            _permute_rows(ids, pos, vel, ws.wbox, np.bool_(False))     # the order of the last sort: nearly sorted still
        offset, kicked = le_offset, False      # kicked: the last step's finish pass did this step's kick
        for s in range(nsteps):
            step = step0 + s
            offset_end = offset + box.jump * dt
            if sorting and (step % sort_every == 0 or not ws.sorted_once[0]):
                _sort_in_space(ids, pos, vel, ws.sort_cells, ws.sort_dims[0], ws.sort_dims[1], ws.sort_dims[2],
                               box.lx, box.ly, box.lz, ws.wbox, ws.ent)
                ws.sorted_once[0] = 1
                window_left = 0     # the rows moved: a new window
            if events:
                if not kicked:
                    passes.kick_pass(ids, pos, vel, kick, step)
                fresh = window_left == 0     # the window starts at this step
                status = 0
                if fresh:
                    status, window_left, pairs = passes.build_window(rows, win, pairs, lat, ws.klo, ws.khi, ws.ebox,
                                                                     run.window_steps, dt, box)
                if status == 0:
                    flagged = passes.flag_pass(pos, vel, win, flags, dt, box, fresh)
                    status, npp, nwall, store = _flight_window(rows, win, pairs, flags, lat, ovf, store, box, dt,
                                                               offset, run.e_pair, run.e_wall, run.max_events,
                                                               fresh, np.bool_(flagged))
                    window_left -= 1
                if status != 0:
                    if sorting:
                        _permute_rows(ids, pos, vel, ws.wbox, np.bool_(True))
                    return status, offset, (pairs.pairs, pairs.adj, store.ev, store.evt, store.ht, store.hi)
                counts[0] += npp
                counts[1] += nwall
                kicked = s + 1 < nsteps and not (sorting and (step + 1) % sort_every == 0)
                passes.finish_pass(ids, pos, vel, ws.tref, win, dt, box, offset_end, kicked, kick, step + 1)
            else:
                passes.kick_pass(ids, pos, vel, kick, step)
                passes.free_pass(pos, vel, dt, box, run.e_wall, offset_end, wall_hits)
            offset = offset_end - np.floor(offset_end / box.lx) * box.lx
            if offset >= box.lx:
                offset = 0.0
        for i in range(wall_hits.shape[0]):
            counts[1] += wall_hits[i]
        window[0] = pairs.npairs
        window[1] = window_left
        if sorting and to_state_order:
            _permute_rows(ids, pos, vel, ws.wbox, np.bool_(True))
            window[1] = 0       # the window's rows were those of the sorted order
        return 0, offset, (pairs.pairs, pairs.adj, store.ev, store.evt, store.ht, store.hi)
    return run_steps


_run_steps_serial = njit(cache=True)(make_step_loop(_serial))
_run_steps_parallel = njit(cache=True)(threaded_copy(make_step_loop(_parallel)))   # an index file of its own
