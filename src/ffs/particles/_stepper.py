"""The time-step loop: kick (eq. 2.9 over dt), then free flight with collisions.

The per-particle passes (kick; kick + flight without pair collisions; the end-of-step
move) are loops over ``prange``. Each source is compiled twice: serial with cache=True,
and parallel=True (not cached, see STYLE.md). The step loop itself is one source too:
the parallel variant is the same code object bound to the parallel passes (and to a pass
that computes the flight's containment flags, which the serial flight computes itself).
Each iteration writes only its own particle and its random numbers depend only on (seed,
particle, step), so both variants give bit-identical results.

Rows are reordered in space every ``sort_every`` steps (0: never; the engine uses
SORT_EVERY when N >= SORT_MIN) (better use of the
caches for large N); the random numbers stay keyed on the State index, collisions are
computed with the smaller index first and equal event times are ordered by index, so the
results do not depend on the row order (restarts stay bit-exact). Rows are put back in
State order before returning.

Status codes returned: 0 ok, 1 too many events in a step (inelastic collapse?),
2 box too small for the velocities (a particle could meet its own image).
"""
import types

import numpy as np
from numba import njit, prange

from ._cells import MAX_CELLS_PER_PARTICLE, _grid_dims
from ._collisions import WALLS, _finish_xyz, _fly_alone
from ._jit import no_refcount
from ._kicks import _kick_one
from ._window import _build_window, _build_window_parallel, _flag_pass_src, _flight_window, _no_flags


SORT_MIN = 20000
SORT_EVERY = 16
WINDOW_STEPS = 2    # steps served by one collision lattice and pair list (_window.py) at first


def _kick_pass_src(ids, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step):
    for i in prange(pos.shape[0]):
        _kick_one(i, ids[i], pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step)


def _free_pass_src(ids, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step, dt, lx, ly, lz,
                   ylo, yhi, ybc, e_wall, jump, offset_end, wall_hits):
    """Kick and flight of particles that do not collide with each other (walls only)."""
    for i in prange(pos.shape[0]):
        _kick_one(i, ids[i], pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step)
        wall_hits[i] += _fly_alone(i, pos, vel, dt, ylo, yhi, ybc, e_wall)
        pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0] = _finish_xyz(
            pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], lx, ly, lz, ylo, yhi, ybc, jump, offset_end)


def _finish_pass_src(ids, pos, vel, tref, nw, outside, dt, lx, ly, lz, ylo, yhi, ybc, jump,
                     offset_end, kick_next, knots, coef, lut, inv, c_decay, c_noise, seed, step_next):
    """Move every particle from its last event time to the end of the step and map it into
    the box, counting its periodic wraps in x and z (``nw``) for the collision window; a
    particle that crosses a y boundary leaves its window for good (``outside``). With
    ``kick_next`` also apply the kick of step ``step_next``."""
    for i in prange(pos.shape[0]):
        h = dt - tref[i]
        tref[i] = 0.0       # the flight of the next step starts at its beginning
        x = pos[i, 0] + vel[i, 0] * h
        y = pos[i, 1] + vel[i, 1] * h
        z = pos[i, 2] + vel[i, 2] * h
        xm, ym, zm, vxm = _finish_xyz(x, y, z, vel[i, 0], lx, ly, lz, ylo, yhi, ybc, jump, offset_end)
        pos[i, 0] = xm
        pos[i, 1] = ym
        pos[i, 2] = zm
        vel[i, 0] = vxm
        if ybc != WALLS and ym != y:
            outside[i] = True
        if xm != x:
            nw[i, 0] += int(np.round((x - xm) / lx))
        if zm != z:
            nw[i, 1] += int(np.round((z - zm) / lz))
        if kick_next:
            _kick_one(i, ids[i], pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step_next)


@njit(cache=True)
def _sort_in_space(ids, pos, vel, cstart, nx, ny, nz, lx, ly, lz):
    """Reorder the rows (pos, vel, ids) by cell of a lattice of about one particle per cell,
    so that particles close in space are close in memory (counting sort, stable)."""
    n = pos.shape[0]
    ncell = nx * ny * nz
    key = np.empty(n, dtype=np.int64)
    for c in range(ncell + 1):
        cstart[c] = 0
    fx = nx / lx
    fy = ny / ly
    fz = nz / lz
    for i in range(n):
        ix = min(max(int(pos[i, 0] * fx), 0), nx - 1)
        iy = min(max(int(pos[i, 1] * fy), 0), ny - 1)
        iz = min(max(int(pos[i, 2] * fz), 0), nz - 1)
        key[i] = (ix * ny + iy) * nz + iz
        cstart[key[i] + 1] += 1
    for c in range(ncell):
        cstart[c + 1] += cstart[c]
    order = np.empty(n, dtype=np.int64)
    for i in range(n):
        order[cstart[key[i]]] = i
        cstart[key[i]] += 1
    p2 = pos[order]
    v2 = vel[order]
    i2 = ids[order]
    pos[:] = p2
    vel[:] = v2
    ids[:] = i2


@njit(cache=True)
def _unsort(ids, pos, vel):
    """Rows back into the order of the particle ids."""
    p2 = pos.copy()
    v2 = vel.copy()
    for i in range(pos.shape[0]):
        pos[ids[i]] = p2[i]
        vel[ids[i]] = v2[i]
    for i in range(pos.shape[0]):
        ids[i] = i


_kick_pass = no_refcount(_kick_pass_src)
_flag_pass = _no_flags      # the serial flight computes its containment flags itself
_free_pass = no_refcount(_free_pass_src)
_finish_pass = no_refcount(_finish_pass_src)


# the work arrays of the step loop, in the order _run_steps_src unpacks them; the last
# GROWN are enlarged by the loop when full (returned, and put back by the caller)
WORKSPACE = ("ids", "wall_hits", "tref", "cnt", "klo", "khi", "cstart", "ent", "ek", "ovf_flag",
             "ovf_list", "wbox", "ebox", "nw", "outside", "escaped", "wflag", "esc", "wcand", "adj_start",
             "grid", "window", "head", "nodes", "orng", "touched", "touched_count", "sort_cells", "sort_dims",
             "pairs", "adj", "ev", "evt", "ht", "hi")
GROWN = 6


def new_workspace(n, collisions, lx, ly, lz, sort_every):
    """The work arrays of the step loop for n particles (about 610 B per particle with
    collisions; 660 allocated, ``ebox`` and ``wflag`` only touched with threads), a list
    in the order of WORKSPACE.

    They are kept between calls (engine.Stepper): fresh memory costs page faults on every
    call, 2 ms for 8000 particles, as much as 2-3 time steps. Between calls they satisfy
    what the flight expects on entry (tref 0, ``head`` -1 except the cells in ``touched``,
    no overflow state, ids = 0..n-1), and ``window`` holds (pairs listed, steps left) of the
    collision window; a call that fails may leave them in any state and the workspace must
    then be dropped.
    """
    m = n if collisions and n > 1 else 1
    ncell = max(64, MAX_CELLS_PER_PARTICLE * m) + 1
    nev = 2 * m + 64
    i8 = np.int64
    i4 = np.int32       # indices of particles, cells, nodes, pairs and events; wraps
    nx = ny = nz = 1
    if sort_every > 0 and n > 1:
        side = (lx * ly * lz / n) ** (1.0 / 3.0)
        nx, ny, nz = _grid_dims(lx, ly, lz, side, side, side, n)
    ws = dict(ids=np.arange(n), wall_hits=np.zeros(n, i8), tref=np.zeros(m), cnt=np.zeros(m, i8),
              klo=np.zeros((m, 3), i4), khi=np.zeros((m, 3), i4), cstart=np.zeros(ncell, i4),
              ent=np.zeros(m, i4), ek=np.zeros((m, 4), i4),
              ovf_flag=np.zeros(m, np.bool_), ovf_list=np.zeros(m, i4), wbox=np.zeros((m, 6)),
              ebox=np.zeros((m, 6)),
              nw=np.zeros((m, 2), i4), outside=np.zeros(m, np.bool_), escaped=np.zeros(m, np.bool_),
              wflag=np.zeros(m, np.bool_),
              esc=np.zeros(m, i4), wcand=np.zeros(m, i4), adj_start=np.zeros(m + 1, i4), grid=np.zeros(9),
              window=np.zeros(2, i8), head=-np.ones(ncell, i4), nodes=np.zeros((8 * m + 64, 4), i4),
              orng=np.zeros((m, 6), i4), touched=np.zeros(ncell, i4), touched_count=np.zeros(1, i8),
              sort_cells=np.zeros(nx * ny * nz + 1, i8), sort_dims=np.array([nx, ny, nz], i8),
              pairs=np.zeros((2 * m + 16, 4), i4), adj=np.zeros((4 * m + 32, 3), i4),
              ev=np.zeros((nev, 8), i8), evt=np.zeros(nev), ht=np.zeros(nev), hi=np.zeros(nev, i4))
    ws["orng"][:, 1] = -1      # overflow cell ranges: none (upper < lower)
    return [ws[k] for k in WORKSPACE]


def _run_steps_src(pos, vel, knots, coef, lut, inv, lx, ly, lz, diameter, dt, c_decay, c_noise,
                   ybc, shear_rate, collisions, e_pair, e_wall, seed, step0, nsteps,
                   le_offset, max_events, sort_every, window_steps, resume, counts, ws):
    """Returns (status, Lees-Edwards offset, and the grown arrays of ``ws``).

    With ``resume`` the collision window of the last call goes on (pos and vel must be
    where that call left them; ``window`` keeps its pairs and steps left)."""
    (ids, wall_hits, tref, cnt, klo, khi, cstart, ent, ek, ovf_flag, ovf_list, wbox, ebox, nw, outside,
     escaped, wflag, esc, wcand, adj_start, grid, window, head, nodes, orng, touched, touched_count,
     sort_cells, sort_dims, pairs, adj, ev, evt, ht, hi) = ws
    n = pos.shape[0]
    ylo = 0.5 * diameter
    yhi = ly - 0.5 * diameter
    jump = shear_rate * ly
    offset = le_offset
    events = collisions and n > 1
    npairs = window[0] if resume else 0
    window_left = window[1] if resume else 0
    for i in range(n):
        wall_hits[i] = 0
    sorting = sort_every > 0 and n > 1
    nx = sort_dims[0]; ny = sort_dims[1]; nz = sort_dims[2]
    kicked = False      # the kick of this step was done by the last step's finish pass
    for s in range(nsteps):
        step = step0 + s
        offset_end = offset + jump * dt
        if sorting and step % sort_every == 0:
            _sort_in_space(ids, pos, vel, sort_cells, nx, ny, nz, lx, ly, lz)
            window_left = 0     # the rows moved: a new window
        if events:
            if not kicked:
                _kick_pass(ids, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step)
            fresh = window_left == 0     # the window starts at this step
            if fresh:
                status, window_left, pairs, npairs, adj = _build_window(
                    ids, pos, vel, klo, khi, wbox, ebox, nw, outside, cstart, ent, ek, pairs, adj_start, adj,
                    grid, window_steps, dt, lx, ly, lz, diameter, ybc)
                if status != 0:
                    if sorting:
                        _unsort(ids, pos, vel)
                    return status, offset, pairs, adj, ev, evt, ht, hi
            flagged = _flag_pass(pos, vel, wbox, nw, outside, escaped, wflag, dt, lx, ly, lz, diameter, ybc,
                                 fresh)
            status, npp, nwall, ev, evt, ht, hi = _flight_window(
                ids, pos, vel, tref, cnt, wbox, nw, outside, escaped, wflag, esc, wcand, cstart, ent, ek, head,
                nodes, orng, touched, touched_count, ovf_flag, ovf_list, pairs, npairs, adj_start, adj, grid,
                ev, evt, ht, hi, dt, lx, ly, lz, diameter, ybc, jump, offset, e_pair, e_wall, max_events, fresh,
                flagged)
            window_left -= 1
            if status != 0:
                if sorting:
                    _unsort(ids, pos, vel)
                return status, offset, pairs, adj, ev, evt, ht, hi
            counts[0] += npp
            counts[1] += nwall
            kicked = s + 1 < nsteps and not (sorting and (step + 1) % sort_every == 0)
            _finish_pass(ids, pos, vel, tref, nw, outside, dt, lx, ly, lz, ylo, yhi, ybc, jump,
                         offset_end, kicked, knots, coef, lut, inv, c_decay, c_noise, seed, step + 1)
        else:
            _free_pass(ids, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step, dt, lx, ly, lz,
                       ylo, yhi, ybc, e_wall, jump, offset_end, wall_hits)
        offset = offset_end - np.floor(offset_end / lx) * lx
        if offset >= lx:
            offset = 0.0
    for i in range(n):
        counts[1] += wall_hits[i]
    window[0] = npairs
    window[1] = window_left
    if sorting:
        _unsort(ids, pos, vel)
        window[1] = 0       # the window's rows were those of the sorted order
    return 0, offset, pairs, adj, ev, evt, ht, hi


_run_steps_serial = njit(cache=True)(_run_steps_src)

# the same step loop bound to the parallel passes
_parallel_globals = dict(globals())
_parallel_globals.update(_build_window=_build_window_parallel,
                         _flag_pass=no_refcount(_flag_pass_src, parallel=True),
                         _kick_pass=no_refcount(_kick_pass_src, parallel=True),
                         _free_pass=no_refcount(_free_pass_src, parallel=True),
                         _finish_pass=no_refcount(_finish_pass_src, parallel=True))
_run_steps_parallel = njit(types.FunctionType(_run_steps_src.__code__, _parallel_globals,
                                              "_run_steps_parallel"))
