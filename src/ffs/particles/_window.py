"""Collision search over windows of k steps: one lattice and one pair list serve k steps.

At the start of a window every particle gets a *window box*: the region its path can
reach in the next k steps if its velocity stays within a skin of its present one,
inflated by d/2 and folded at the walls (a wall bounce keeps the path inside the folded
box). The boxes go into a lattice (one entry per particle, at the cell of the box's lower
corner; cells are at least as wide as every box, so a box spans at most 2 cells per axis)
and a half-shell scan of the lattice lists the pairs whose window boxes overlap, with
their periodic image.

Each step of the window then starts from that list: a particle whose step box (its path
over the step, inflated and folded as above) lies inside its window box is *contained*;
two contained particles can only meet if their window boxes overlap, i.e. if they are a
listed pair. Every other particle (its kick or a collision of an earlier step took it out
of the skin, it crossed a y boundary, or its box was too wide for the cells) is *escaped*
for this step: it is entered as overflow nodes with its step box and looked up in the
lattice like a particle after a collision (_collisions._requery), which finds every
particle whose window box meets its step box. The events of the step are then processed
exactly as before, so the results do not depend on k or on where a window starts; only
the cost does. After a collision, a particle whose remaining path still lies inside its
window box is predicted only against its listed partners and the overflow nodes
(_collisions._requery_inside): every particle off its window box has nodes. Positions stay mapped into the box; ``nw`` counts the periodic wraps of
each particle in x and z since the window began, which turns the images of the window's
start into those of the present positions.

Wall units. fastmath is off: the prediction relies on inf and exact comparisons.
"""
import types

import numpy as np
from numba import get_num_threads, njit, prange

from ._cells import _grid_dims
from ._collisions import (WALLS, _contained, _fold, _in_window, _query, _requery, _requery_inside,
                          _wall_time)
from ._events import (FULL, QUEUED, STORED, _collide, _floor_div, _grow_f, _grow_i2, _heap_pop, _key,
                      _pair_time_t, _push_room, _rel, _wrapk)
from ._jit import no_refcount

SKIN = 0.05      # velocity skin of the window boxes, a fraction of max |v| per axis
RMS_BOUND = 5.0  # cells fit speeds up to this many rms speeds per axis
NO_WALL_EVENT = -1   # a y-boundary code for _requery that queues no wall event
OUTSIDE_BIT = 8      # in an entry's widths (bits 0-2: 2 cells in x, y, z): outside the window


@njit(cache=True)
def _build_window(ids, pos, vel, klo, khi, wbox, ebox, nw, outside, cstart, ent, ek, pairs, adj_start, adj,
                  grid, ksteps, dt, lx, ly, lz, diameter, ybc):
    """Lattice and pair list of a window of up to ``ksteps`` steps.

    Returns (status, steps of the window, pairs, number of pairs, adj); status 2 when even a
    window of one step does not fit the box (a particle could meet its own image).
    ``grid`` receives (nx, ny, nz, 1/cx, 1/cy, 1/cz, y0, lowest and highest y of the window
    boxes).
    """
    n = pos.shape[0]
    smax = 0 if ybc == WALLS else 1
    ylo = 0.5 * diameter
    yhi = ly - 0.5 * diameter
    infl = 0.5 * diameter * (1.0 + 1e-9)
    # speed bounds per axis: the largest |v|, but at most RMS_BOUND root-mean-square speeds
    # (a few fast particles would otherwise coarsen the cells for all; they stay outside)
    vm0 = 0.0; vm1 = 0.0; vm2 = 0.0
    s0 = 0.0; s1 = 0.0; s2 = 0.0
    for i in range(n):
        vm0 = max(vm0, abs(vel[i, 0])); vm1 = max(vm1, abs(vel[i, 1])); vm2 = max(vm2, abs(vel[i, 2]))
        s0 += vel[i, 0] * vel[i, 0]; s1 += vel[i, 1] * vel[i, 1]; s2 += vel[i, 2] * vel[i, 2]
    # a step longer than half a period would let a particle meet its own image
    if (lx < 2.0 * (vm0 * dt + 2.0 * infl) or lz < 2.0 * (vm2 * dt + 2.0 * infl)
            or (smax == 1 and ly < 2.0 * (vm1 * dt + 2.0 * infl))):
        return 2, 0, pairs, 0, adj
    vm0 = min(vm0, RMS_BOUND * np.sqrt(s0 / n))
    vm1 = min(vm1, RMS_BOUND * np.sqrt(s1 / n))
    vm2 = min(vm2, RMS_BOUND * np.sqrt(s2 / n))
    d0 = SKIN * vm0; d1 = SKIN * vm1; d2_ = SKIN * vm2
    nx = ny = nz = 1
    cx = cy = cz = y0 = 0.0
    k = ksteps
    while True:
        T = k * dt
        e0 = ((vm0 + d0) * T + 2.0 * infl) * (1.0 + 1e-12)
        e1 = ((vm1 + d1) * T + 2.0 * infl) * (1.0 + 1e-12)
        e2 = ((vm2 + d2_) * T + 2.0 * infl) * (1.0 + 1e-12)
        y0 = (ylo if smax == 0 else 0.0) - e1
        ly_grid = (yhi if smax == 0 else ly) + e1 - y0
        nx, ny, nz = _grid_dims(lx, ly_grid, lz, e0, e1, e2, cstart.shape[0] - 1)
        if nx >= 2 and nz >= 2 and (smax == 0 or ly >= 2.0 * e1):
            break
        if k == 1:
            return 2, 0, pairs, 0, adj
        k = max(1, k // 2)
    cx = nx / lx          # inverse cell sizes
    cy = ny / ly_grid
    cz = nz / lz
    grid[0] = nx; grid[1] = ny; grid[2] = nz; grid[3] = cx; grid[4] = cy; grid[5] = cz; grid[6] = y0
    T = k * dt
    ncell = nx * ny * nz
    for c in range(ncell + 1):
        cstart[c] = 0
    _box_pass(pos, vel, klo, khi, wbox, nw, outside, nx, ny, nz, cx, cy, cz, y0, d0, d1, d2_, T, infl,
              ylo, yhi, smax)
    ybox_lo = np.inf
    ybox_hi = -np.inf
    for i in range(n):
        ybox_lo = min(ybox_lo, wbox[i, 2])
        ybox_hi = max(ybox_hi, wbox[i, 3])
        cstart[(_wrapk(klo[i, 0], nx) * ny + klo[i, 1]) * nz + _wrapk(klo[i, 2], nz) + 1] += 1
    for c in range(ncell):
        cstart[c + 1] += cstart[c]
    grid[7] = ybox_lo
    grid[8] = ybox_hi
    # fill (descending i, so a cell lists its entries in ascending order) with each entry's
    # lower corner and widths (bit 0, 1, 2: 2 cells in x, y, z; OUTSIDE_BIT); the serial
    # scan reads its window box through ``ent`` (a copy in cell order costs more than it
    # saves), the parallel one from a copy (_copy_entry_boxes)
    for i in range(n - 1, -1, -1):
        c = (_wrapk(klo[i, 0], nx) * ny + klo[i, 1]) * nz + _wrapk(klo[i, 2], nz)
        cstart[c + 1] -= 1
        p = cstart[c + 1]
        ent[p] = i
        ek[p, 0] = klo[i, 0]
        ek[p, 1] = klo[i, 1]
        ek[p, 2] = klo[i, 2]
        ek[p, 3] = ((khi[i, 0] - klo[i, 0]) | ((khi[i, 1] - klo[i, 1]) << 1) | ((khi[i, 2] - klo[i, 2]) << 2)
                    | (OUTSIDE_BIT if outside[i] else 0))
    for c in range(ncell):
        cstart[c] = cstart[c + 1]
    cstart[ncell] = n
    # --- pairs, in chunks of the entries (one per thread in the parallel binding), each
    # into its own rows of ``pairs``, then packed in chunk order: the list does not depend
    # on the number of chunks
    nchunk = _scan_chunks()
    counts = np.zeros(nchunk, dtype=np.int64)
    by_entry = _copy_entry_boxes(n, ent, wbox, ebox)
    boxes = ebox if by_entry else wbox
    while True:
        _scan_pairs(n, ids, ent, ek, boxes, by_entry, cstart, pairs, counts, nx, ny, nz, lx, lz)
        cap = pairs.shape[0] // nchunk
        if counts.max() < cap:
            break
        pairs = np.empty((2 * nchunk * (counts.max() + 1), 4), dtype=pairs.dtype)
    npairs = counts[0]
    for j in range(1, nchunk):
        for r in range(j * cap, j * cap + counts[j]):
            for c in range(4):
                pairs[npairs, c] = pairs[r, c]
            npairs += 1
    # the list per particle (both directions: partner, image at the window's start)
    for i in range(n + 1):
        adj_start[i] = 0
    for q in range(npairs):
        adj_start[pairs[q, 0] + 1] += 1
        adj_start[pairs[q, 1] + 1] += 1
    for i in range(n):
        adj_start[i + 1] += adj_start[i]
    if adj.shape[0] < 2 * npairs:
        adj = np.empty((4 * npairs, 3), dtype=adj.dtype)
    for q in range(npairs - 1, -1, -1):
        a = pairs[q, 0]
        b = pairs[q, 1]
        adj_start[a + 1] -= 1
        r = adj_start[a + 1]
        adj[r, 0] = b; adj[r, 1] = pairs[q, 2]; adj[r, 2] = pairs[q, 3]
        adj_start[b + 1] -= 1
        r = adj_start[b + 1]
        adj[r, 0] = a; adj[r, 1] = -pairs[q, 2]; adj[r, 2] = -pairs[q, 3]
    for i in range(n):
        adj_start[i] = adj_start[i + 1]
    adj_start[n] = 2 * npairs
    return 0, k, pairs, npairs, adj


def _box_pass_src(pos, vel, klo, khi, wbox, nw, outside, nx, ny, nz, cx, cy, cz, y0, d0, d1, d2_, T, infl,
                  ylo, yhi, smax):
    """Window box of every particle, its lower and upper cells, and whether it is outside
    the window (wider than a cell or off the lattice); resets the wraps.

    The window boxes hold the step boxes of the window's first step as _contained computes
    them (h = dt <= T, skins >= 0), in floating point too: rounding keeps order, so
    x + min(0, (vx - d0) T) <= min(x, x + vx dt), and _fold widens with its input. The
    flight relies on it (``fresh``); tested."""
    for i in prange(pos.shape[0]):
        nw[i, 0] = 0
        nw[i, 1] = 0
        x = pos[i, 0]; y = pos[i, 1]; z = pos[i, 2]
        vx = vel[i, 0]; vy = vel[i, 1]; vz = vel[i, 2]
        xa = x + min(0.0, (vx - d0) * T) - infl
        xb = x + max(0.0, (vx + d0) * T) + infl
        ya = y + min(0.0, (vy - d1) * T)
        yb = y + max(0.0, (vy + d1) * T)
        if smax == 0:
            ya, yb = _fold(ya, yb, ylo, yhi)
        ya -= infl
        yb += infl
        za = z + min(0.0, (vz - d2_) * T) - infl
        zb = z + max(0.0, (vz + d2_) * T) + infl
        wbox[i, 0] = xa; wbox[i, 1] = xb; wbox[i, 2] = ya; wbox[i, 3] = yb; wbox[i, 4] = za; wbox[i, 5] = zb
        kx0 = _floor_div(xa, cx); kx1 = _floor_div(xb, cx)
        ky0 = max(_floor_div(ya - y0, cy), 0); ky1 = min(_floor_div(yb - y0, cy), ny - 1)
        kz0 = _floor_div(za, cz); kz1 = _floor_div(zb, cz)
        out = (kx1 - kx0 > 1 or ky1 - ky0 > 1 or kz1 - kz0 > 1
               or kx0 < -1 or kx0 >= nx or kz0 < -1 or kz0 >= nz)
        if out:
            # wider than a cell (faster than the bounds) or out of the lattice: outside the
            # window; its entry (one cell) only gives spare predictions
            kx0 = min(max(kx0, -1), nx - 1)
            kz0 = min(max(kz0, -1), nz - 1)
            kx1 = kx0; ky1 = ky0; kz1 = kz0
        outside[i] = out
        klo[i, 0] = kx0; klo[i, 1] = ky0; klo[i, 2] = kz0
        khi[i, 0] = kx1; khi[i, 1] = ky1; khi[i, 2] = kz1


@njit(cache=True, inline="always")
def _scan_entry(q, need, mz, kx, ip, xa, xb, ya, yb, za, zb, ids, ent, ek, boxes, by_entry, pairs, r, lx, lz):
    """Entry q against p's window box [xa, xb] x [ya, yb] x [za, zb] (p's cell kx in x;
    q's widths must hold ``need``; z image mz; q's box is row q of ``boxes`` if
    ``by_entry``, else row ent[q]): the pair, smaller id first (_canonical), is written
    into row r whatever the outcome; returns whether it counts."""
    iq = ent[q]
    bq = q if by_entry else iq
    dx = kx - ek[q, 0]
    mx = (dx > 0) - (dx < 0)        # kx - kq is -nx, 0 or nx (nx >= 2)
    sx = mx * lx
    sz = mz * lz
    hit = (((ek[q, 3] & (need | OUTSIDE_BIT)) == need) & (xa <= boxes[bq, 1] + sx) & (boxes[bq, 0] + sx <= xb)
           & (ya <= boxes[bq, 3]) & (boxes[bq, 2] <= yb) & (za <= boxes[bq, 5] + sz) & (boxes[bq, 4] + sz <= zb))
    swap = ids[ip] > ids[iq]        # _canonical written with selects: its branches cost 2.5 ns per build
    pairs[r, 0] = iq if swap else ip
    pairs[r, 1] = ip if swap else iq
    pairs[r, 2] = -mx if swap else mx
    pairs[r, 3] = -mz if swap else mz
    return hit


def _scan_pairs_src(n, ids, ent, ek, boxes, by_entry, cstart, pairs, counts, nx, ny, nz, lx, lz):
    """The pairs of overlapping window boxes, with their image, of the n entries of each of
    ``counts.shape[0]`` chunks into its own rows of ``pairs`` (as many rows each); the
    number found in ``counts`` (all of them are written when it is below the rows). The
    window box of entry q is row q of ``boxes`` if ``by_entry``, else row ent[q].

    Boxes overlap only if their lower corners are neighbour cells; each (pair, image) once:
    the same cell (later entries) or a half shell of offsets, where o = +1 needs the box in
    front to span 2 cells and o = -1 the one behind. The cells of a column (ox, oy) that do
    not wrap in z are adjacent, so their entries are read as one range (then q's z image is
    1 exactly when its lower corner is -1, in cell nz - 1, and q lies in the cell below p's
    when its corner is kz - 1 >= 0). Branch-free where the outcome is unpredictable: the
    tests of an entry are combined, and the pair is written before it is known to count
    (into the next row, which a later pair overwrites)."""
    nchunk = counts.shape[0]
    rows = pairs.shape[0] // nchunk
    for j in prange(nchunk):
        base = j * rows
        last = rows - 1
        found = 0
        for p in range(j * n // nchunk, (j + 1) * n // nchunk):
            wi = ek[p, 3]
            if wi & OUTSIDE_BIT:
                continue
            kix = ek[p, 0]; kiy = ek[p, 1]; kiz = ek[p, 2]
            ip = ent[p]
            # p's window box in locals (numba reloads array elements after every store)
            bp = p if by_entry else ip
            xa = boxes[bp, 0]; xb = boxes[bp, 1]; ya = boxes[bp, 2]; yb = boxes[bp, 3]; za = boxes[bp, 4]
            zb = boxes[bp, 5]
            ozhi = 1 if wi & 4 else 0
            for ox in range(2):
                if ox == 1 and not (wi & 1):
                    continue
                kx = kix + ox
                cxn = _wrapk(kx, nx)
                for oy in range(-1 if ox == 1 else 0, 2 if wi & 2 else 1):
                    ky = kiy + oy
                    if ky < 0 or ky >= ny:
                        continue
                    needy = 2 if oy < 0 else 0
                    ozlo = -1 if ox == 1 or oy == 1 else 0
                    col = (cxn * ny + ky) * nz
                    if kiz + ozlo >= 0 and kiz + ozhi < nz:
                        q0 = p + 1 if (ox == 0 and oy == 0) else cstart[col + kiz + ozlo]
                        for q in range(q0, cstart[col + kiz + ozhi + 1]):
                            kq = ek[q, 2]
                            below = kq == kiz - 1 and kq >= 0       # q's cell is kiz - 1
                            found += _scan_entry(q, needy | (4 if below else 0), 1 if kq < 0 else 0, kx, ip,
                                                 xa, xb, ya, yb, za, zb, ids, ent, ek, boxes, by_entry, pairs,
                                                 base + min(found, last), lx, lz)
                        continue
                    for oz in range(ozlo, ozhi + 1):    # the column wraps in z: cell by cell
                        kz = kiz + oz
                        q0 = p + 1 if (ox == 0 and oy == 0 and oz == 0) else cstart[col + _wrapk(kz, nz)]
                        for q in range(q0, cstart[col + _wrapk(kz, nz) + 1]):
                            dz = kz - ek[q, 2]
                            found += _scan_entry(q, needy | (4 if oz < 0 else 0), (dz > 0) - (dz < 0), kx, ip,
                                                 xa, xb, ya, yb, za, zb, ids, ent, ek, boxes, by_entry, pairs,
                                                 base + min(found, last), lx, lz)
        counts[j] = found


def _one_chunk():
    return 1


def _chunk_per_thread():
    return 4 * get_num_threads()


@njit(cache=True)
def _boxes_by_particle(n, ent, wbox, ebox):
    """The serial scan reads the window boxes through the entries (returns False)."""
    return False


def _copy_entry_boxes_src(n, ent, wbox, ebox):
    """The window boxes in the lattice's entry order, for the parallel scan (returns True):
    each of its chunks then reads rows of its own instead of rows all over ``wbox``, which
    the box pass wrote on all threads: on the 2-core machine of docs/performance.md a row
    written on one core costs about 20 ns to read on the other at random."""
    for p in prange(n):
        i = ent[p]
        for c in range(6):
            ebox[p, c] = wbox[i, c]
    return True


_box_pass = no_refcount(_box_pass_src)
_scan_pairs = no_refcount(_scan_pairs_src)
_scan_chunks = njit(cache=True)(_one_chunk)
_copy_entry_boxes = _boxes_by_particle


@njit(cache=True, inline="always")
def _step_flags(i, pos, vel, wbox, nw, outside, dt, lx, ly, lz, ylo, yhi, smax, infl, fresh):
    """(may i meet a wall in this step, is i contained): the wall test is conservative by a
    band 1e-9 ly wide around the walls; in a fresh window the step box lies in the window
    box by construction, in floating point too (_box_pass; tested)."""
    band = 1e-9 * ly
    y = pos[i, 1]
    vy = vel[i, 1]
    wc = smax == 0 and (min(y, y + vy * dt) <= ylo + band or max(y, y + vy * dt) >= yhi - band)
    inside = not outside[i] and (fresh or _contained(
        pos[i, 0] + nw[i, 0] * lx, y, pos[i, 2] + nw[i, 1] * lz, vel[i, 0], vy, vel[i, 2], wbox[i, 0],
        wbox[i, 1], wbox[i, 2], wbox[i, 3], wbox[i, 4], wbox[i, 5], dt, ylo, yhi, smax, infl))
    return wc, inside


@njit(cache=True)
def _no_flags(pos, vel, wbox, nw, outside, escaped, wflag, dt, lx, ly, lz, diameter, ybc, fresh):
    """The serial flight computes the flags itself (returns False)."""
    return False


def _flag_pass_src(pos, vel, wbox, nw, outside, escaped, wflag, dt, lx, ly, lz, diameter, ybc, fresh):
    """_step_flags of every particle into (wflag, escaped), for the parallel binding
    (returns True): each thread tests the rows it moved in the end-of-step pass, and the
    flight only lists the flags (on two threads the flight, whose containment loop read
    rows the other core wrote, was a fifth of the step)."""
    smax = 0 if ybc == WALLS else 1
    ylo = 0.5 * diameter
    yhi = ly - 0.5 * diameter
    infl = 0.5 * diameter * (1.0 + 1e-9)
    for i in prange(pos.shape[0]):
        wc, inside = _step_flags(i, pos, vel, wbox, nw, outside, dt, lx, ly, lz, ylo, yhi, smax, infl, fresh)
        wflag[i] = wc
        escaped[i] = not inside
    return True


@njit(cache=True)
def _flight_window(ids, pos, vel, tref, cnt, wbox, nw, outside, escaped, wflag, esc, wcand, cstart, ent, ek,
                   head, nodes, orng, touched, touched_count, ovf_flag, ovf_list, pairs, npairs, adj_start, adj,
                   grid, ev, evt, ht, hi, dt, lx, ly, lz, diameter, ybc, jump, offset0, e_pair, e_wall,
                   max_events, fresh, flagged):
    """Ballistic flight of all particles over dt with exact, time-ordered collisions, within
    a window built by :func:`_build_window`; ``fresh``: the window was built at this step,
    from these positions and velocities (every particle not outside it is then contained);
    ``flagged``: ``escaped`` and ``wflag`` already hold :func:`_step_flags` of every
    particle (the parallel binding's _flag_pass).

    On entry tref is 0 (the end-of-step pass resets it) and no particle has overflow
    nodes (``orng`` empty, ``ovf_flag`` off: this function resets them before returning).
    On return every particle i sits at pos[i] at time tref[i] with velocity vel[i]
    (the caller moves it on to dt). Returns (status, pair collisions, wall collisions,
    ev, evt, ht, hi): status 0 ok, 1 event cap reached.

    The work is done by :func:`_flight_core`, which allocates nothing (no reference
    counting, see _jit.no_refcount); it returns when the event store (ev, evt, ht, hi,
    of any length on entry) is full, and is called again on arrays twice as long.
    """
    meta = np.zeros(META_SIZE, dtype=np.int64)
    meta_ovf = np.zeros(3, dtype=np.int64)   # linear overflow list, nodes, touched cells
    while True:
        status = _flight_core(ids, pos, vel, tref, cnt, wbox, nw, outside, escaped, wflag, esc, wcand, cstart,
                              ent, ek, head, nodes, orng, touched, touched_count, ovf_flag, ovf_list, pairs,
                              npairs, adj_start, adj, grid, ev, evt, ht, hi, meta, meta_ovf, dt, lx, ly, lz,
                              diameter, ybc, jump, offset0, e_pair, e_wall, max_events, fresh, flagged)
        if status != NEED_ROOM:
            break
        ev = _grow_i2(ev)
        evt = _grow_f(evt)
        ht = _grow_f(ht)
        hi = _grow_f(hi)
        meta[FULL] = 0
    if status != 0:
        return status, meta[NPP], meta[NWALL], ev, evt, ht, hi
    # the overflow state back to empty, only for the particles that have some
    for q in range(meta_ovf[0]):
        ovf_flag[ovf_list[q]] = False
    for q in range(meta_ovf[1]):
        orng[nodes[q, 0], 0] = 0
        orng[nodes[q, 0], 1] = -1
    return 0, meta[NPP], meta[NWALL], ev, evt, ht, hi


# where _flight_core stands, in ``meta`` after the event store's counters (_events):
# its phase, the next item of the phase, the number of escaped particles and of those with
# y images, the collision counts, the events processed, and the particles (a, b) whose
# look-ups after the last event must be redone (-1: none)
PHASE, NEXT, NESC, NCAND, NPP, NWALL, NPROC, PEND_A, PEND_B = range(3, 12)
META_SIZE = 12
NEED_ROOM = 3           # a status of _flight_core: the event store is full
START, ESCAPED, IMAGES, EVENTS = range(4)


@no_refcount
def _flight_core(ids, pos, vel, tref, cnt, wbox, nw, outside, escaped, wflag, esc, wcand, cstart, ent, ek,
                 head, nodes, orng, touched, touched_count, ovf_flag, ovf_list, pairs, npairs, adj_start, adj,
                 grid, ev, evt, ht, hi, meta, meta_ovf, dt, lx, ly, lz, diameter, ybc, jump, offset0, e_pair,
                 e_wall, max_events, fresh, flagged):
    """The flight of :func:`_flight_window` in phases (START, ESCAPED, IMAGES, EVENTS).

    Returns 0 when done, 1 when the event cap is reached, NEED_ROOM when the event store
    is full: an event was dropped (_push_room). The call after the arrays are enlarged
    starts the phase START again, or repeats the look-up that was cut (the events it had
    queued are then queued twice, which is harmless) and goes on.
    """
    n = pos.shape[0]
    ylo = 0.5 * diameter
    yhi = ly - 0.5 * diameter
    d2 = diameter * diameter
    infl = 0.5 * diameter * (1.0 + 1e-9)
    smax = 0 if ybc == WALLS else 1
    if meta[PHASE] == START:
        for k in range(touched_count[0]):        # heads of the overflow nodes of the last step
            head[touched[k]] = -1
        touched_count[0] = 0
        # --- containment and wall candidates (_step_flags), listed; the wall events after the
        # loop: the pushes inside it cost more
        nesc = 0
        nwc = 0
        # two loops, not one pass of flags for both bindings: a flag pass before the serial
        # flight made it slower (docs/performance.md, session 5)
        if flagged:
            for i in range(n):
                if wflag[i]:
                    wcand[nwc] = i
                    nwc += 1
                if escaped[i]:
                    esc[nesc] = i
                    nesc += 1
        else:
            for i in range(n):
                wc, inside = _step_flags(i, pos, vel, wbox, nw, outside, dt, lx, ly, lz, ylo, yhi, smax, infl,
                                         fresh)
                if wc:
                    wcand[nwc] = i
                    nwc += 1
                escaped[i] = not inside
                if not inside:
                    esc[nesc] = i
                    nesc += 1
        for q in range(nwc):
            i = wcand[q]
            tw = _wall_time(pos[i, 1], vel[i, 1], ylo, yhi)
            if tw <= dt:
                _push_room(ev, evt, ht, hi, meta, tw, i, -1, 0, 0, 0, cnt[i], 0, _key(ids, i, -1))
        # --- listed pairs of contained particles
        for q in range(npairs):
            a = pairs[q, 0]
            b = pairs[q, 1]
            if escaped[a] or escaped[b]:
                continue
            mx = pairs[q, 2] - nw[a, 0] + nw[b, 0]
            mz = pairs[q, 3] - nw[a, 1] + nw[b, 1]
            t = _pair_time_t(_rel(a, b, 0, mx, mz, 0.0, pos, vel, tref, lx, ly, lz, jump, offset0), d2)
            if t <= dt:
                _push_room(ev, evt, ht, hi, meta, t, a, b, 0, mx, mz, cnt[a], cnt[b], _key(ids, a, b))
        if meta[FULL]:          # this phase changes nothing else: it starts again
            meta[STORED] = 0
            meta[QUEUED] = 0
            return NEED_ROOM
        meta[NESC] = nesc
        meta[NEXT] = 0
        meta[PEND_A] = -1
        meta[PHASE] = ESCAPED
    if meta[PHASE] == ESCAPED:
        # --- escaped particles: looked up like a particle after a collision at t = 0 (the
        # first _requery enters it as overflow nodes; its wall event is already queued)
        for e in range(meta[NEXT], meta[NESC]):
            _requery(esc[e], 0.0, smax, ids, pos, vel, tref, cnt, wbox, outside, cstart, ent, ek, nw, head,
                     nodes, orng, touched, grid, ovf_flag, ovf_list, meta_ovf, dt, lx, ly, lz, ylo, yhi,
                     NO_WALL_EVENT, infl, jump, offset0, d2, ev, evt, ht, hi, meta)
            touched_count[0] = meta_ovf[2]
            if meta[FULL]:
                meta[NEXT] = e
                return NEED_ROOM
        # images of contained i across y: they can only meet the window boxes (those of the
        # contained particles) if their paths reach into [grid[7], grid[8]]; escaped
        # partners look i up themselves. The candidates are listed after the escaped ones
        # in ``esc``.
        ncand = meta[NESC]
        if smax == 1:
            for i in range(n):
                if not escaped[i]:
                    y = pos[i, 1]
                    y1 = y + vel[i, 1] * dt
                    if min(y, y1) - infl + ly <= grid[8] or max(y, y1) + infl - ly >= grid[7]:
                        esc[ncand] = i
                        ncand += 1
        meta[NCAND] = ncand
        meta[NEXT] = meta[NESC]
        meta[PHASE] = IMAGES
    if meta[PHASE] == IMAGES:
        for e in range(meta[NEXT], meta[NCAND]):
            i = esc[e]
            y = pos[i, 1]
            y1 = y + vel[i, 1] * dt
            for s in (-1, 1):
                if (s == 1 and min(y, y1) - infl + ly <= grid[8]) or (s == -1 and max(y, y1) + infl - ly >= grid[7]):
                    _query(i, s, 0.0, i + 1, ids, pos, vel, tref, cnt, cstart, ent, ek, nw, head, nodes, grid,
                           dt, lx, ly, lz, infl, jump, offset0, d2, ev, evt, ht, hi, meta)
            if meta[FULL]:
                meta[NEXT] = e
                return NEED_ROOM
        meta[PHASE] = EVENTS
    # --- events in time order
    if meta[PEND_A] >= 0:
        # the look-ups after the last event, cut short by a full store (tref is its time)
        for c in (meta[PEND_A], meta[PEND_B]):
            if c < 0:
                break
            _repredict(c, tref[c], smax, ids, pos, vel, tref, cnt, wbox, nw, outside, cstart, ent, ek,
                       head, nodes, orng, touched, touched_count, grid, ovf_flag, ovf_list, meta_ovf,
                       adj_start, adj, dt, lx, ly, lz, ylo, yhi, ybc, infl, jump, offset0, d2,
                       ev, evt, ht, hi, meta)
            if meta[FULL]:
                if c != meta[PEND_A]:
                    meta[PEND_A] = c
                    meta[PEND_B] = -1
                return NEED_ROOM
        meta[PEND_A] = -1
    npp = meta[NPP]
    nwl = meta[NWALL]
    nproc = meta[NPROC]
    status = 0
    while meta[QUEUED] > 0:
        t = ht[0]
        k = int(hi[0])
        _heap_pop(ht, hi, ev, meta[QUEUED])
        meta[QUEUED] -= 1
        a = ev[k, 0]
        b = ev[k, 1]
        if cnt[a] != ev[k, 5] or (b >= 0 and cnt[b] != ev[k, 6]):
            continue
        nproc += 1
        if nproc > max_events:
            status = 1
            break
        ha = t - tref[a]
        pos[a, 0] += vel[a, 0] * ha
        pos[a, 1] += vel[a, 1] * ha
        pos[a, 2] += vel[a, 2] * ha
        tref[a] = t
        if b < 0:
            pos[a, 1] = ylo if vel[a, 1] < 0.0 else yhi
            vel[a, 1] = -e_wall * vel[a, 1]
            cnt[a] += 1
            nwl += 1
        else:
            hb = t - tref[b]
            pos[b, 0] += vel[b, 0] * hb
            pos[b, 1] += vel[b, 1] * hb
            pos[b, 2] += vel[b, 2] * hb
            tref[b] = t
            rx, ry, rz, wx, wy, wz = _rel(a, b, ev[k, 2], ev[k, 3], ev[k, 4], t, pos, vel, tref,
                                          lx, ly, lz, jump, offset0)
            fx, fy, fz = _collide(vel[a, 0], vel[b, 0], rx, ry, rz, wx, wy, wz, e_pair)
            if fx == 0.0 and fy == 0.0 and fz == 0.0:
                continue
            vel[a, 0] -= fx; vel[a, 1] -= fy; vel[a, 2] -= fz
            vel[b, 0] += fx; vel[b, 1] += fy; vel[b, 2] += fz
            cnt[a] += 1
            cnt[b] += 1
            npp += 1
        for c in (a, b):
            if c < 0:
                break
            _repredict(c, t, smax, ids, pos, vel, tref, cnt, wbox, nw, outside, cstart, ent, ek, head, nodes,
                       orng, touched, touched_count, grid, ovf_flag, ovf_list, meta_ovf, adj_start, adj, dt,
                       lx, ly, lz, ylo, yhi, ybc, infl, jump, offset0, d2, ev, evt, ht, hi, meta)
            if meta[FULL]:
                meta[PEND_A] = c
                meta[PEND_B] = b if c == a else -1
                status = NEED_ROOM
                break
        if status == NEED_ROOM:
            break
    meta[NPP] = npp
    meta[NWALL] = nwl
    meta[NPROC] = nproc
    return status


@no_refcount
def _repredict(c, t, smax, ids, pos, vel, tref, cnt, wbox, nw, outside, cstart, ent, ek, head, nodes, orng,
               touched, touched_count, grid, ovf_flag, ovf_list, meta_ovf, adj_start, adj, dt, lx, ly, lz, ylo,
               yhi, ybc, infl, jump, offset0, d2, ev, evt, ht, hi, meta):
    """The predictions for particle c after its velocity changed at time t: from its listed
    partners and the overflow nodes when the rest of its path lies in its window box
    (walls), else from the lattice (_requery)."""
    if smax == 0 and _in_window(c, t, pos, vel, wbox, nw, outside, dt, lx, lz, ylo, yhi, smax, infl):
        _requery_inside(c, t, ids, pos, vel, tref, cnt, adj_start, adj, nw, head, nodes, grid, ovf_list,
                        meta_ovf, dt, lx, ly, lz, ylo, yhi, infl, jump, offset0, d2, ev, evt, ht, hi, meta)
    else:
        _requery(c, t, smax, ids, pos, vel, tref, cnt, wbox, outside, cstart, ent, ek, nw, head, nodes, orng,
                 touched, grid, ovf_flag, ovf_list, meta_ovf, dt, lx, ly, lz, ylo, yhi, ybc, infl, jump,
                 offset0, d2, ev, evt, ht, hi, meta)
        touched_count[0] = meta_ovf[2]


# the window build bound to the parallel box pass and scan (the step loop's parallel binding)
_build_window_parallel = njit(types.FunctionType(
    _build_window.py_func.__code__,
    dict(globals(), _box_pass=no_refcount(_box_pass_src, parallel=True),
         _scan_pairs=no_refcount(_scan_pairs_src, parallel=True), _scan_chunks=njit(_chunk_per_thread),
         _copy_entry_boxes=no_refcount(_copy_entry_boxes_src, parallel=True)),
    "_build_window_parallel"))
