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
particle whose window box meets its step box. Every contact of the step is thus
predicted, and the events are processed in time order, so the results do not depend on k
or on where a window starts; only the cost does. After a collision, a particle whose
remaining path still lies inside its window box is predicted only against its listed
partners and the overflow nodes (_collisions._requery_inside): every particle off its
window box has nodes. Positions stay mapped into the box; ``nw`` counts the periodic
wraps of each particle in x and z since the window began, which turns the images of the
window's start into those of the present positions.

This module builds the window (:func:`make_build_window`); the flight of its steps is
_flight.py.

Wall units. fastmath is off: the prediction relies on inf and exact comparisons.
"""
import numpy as np
from numba import njit, prange
from numba.np.ufunc.parallel import _iget_num_threads

from .cells import _grid_dims
from .collisions import _fold
from .events import _floor_div, _wrapk
from .jit import llvm_inlined, no_refcount
from .records import (GRID_INV_CX, GRID_INV_CY, GRID_INV_CZ, GRID_NX, GRID_NY, GRID_NZ, GRID_Y0, GRID_YBOX_HI,
                      GRID_YBOX_LO, Pairs)

SKIN = 0.05      # velocity skin of the window boxes, a fraction of max |v| per axis
RMS_BOUND = 5.0  # cells fit speeds up to this many rms speeds per axis
OUTSIDE_BIT = 8      # in an entry's widths (bits 0-2: 2 cells in x, y, z): outside the window


def make_build_window(passes):
    """The window build bound to the passes of ``passes`` (the module _serial or _parallel:
    ``passes.box_pass``, ``passes.copy_entry_boxes``, ``passes.scan_pairs`` and
    ``passes.scan_chunks`` are what runs), to be compiled by the caller.

    The build (rows: an _records.Rows, win: Window, pairs: Pairs, lat: Lattice; klo, khi,
    ebox: work arrays of _records.Workspace) makes the lattice and pair list of a window
    of up to ``ksteps`` steps. It returns (status, steps of the window, the Pairs, grown
    if full); status 2 when even a window of one step does not fit the box (a particle
    could meet its own image). ``lat.grid`` receives (nx, ny, nz, 1/cx, 1/cy, 1/cz, y0,
    lowest and highest y of the window boxes).
    """
    def build_window(rows, win, pairs, lat, klo, khi, ebox, ksteps, dt, box):
        status, k, nx, ny, nz, d0, d1, d2_ = _window_length(rows.vel, lat, ksteps, dt, box)
        if status != 0:
            return status, 0, Pairs(pairs.pairs, 0, pairs.adj_start, pairs.adj)
        passes.box_pass(rows.pos, rows.vel, win, klo, khi, lat.grid, nx, ny, nz, d0, d1, d2_, k * dt, box)
        _fill_lattice(rows.pos.shape[0], klo, khi, win, lat, nx, ny, nz)
        # --- pairs, in chunks of the entries (one per thread in the parallel binding), each
        # into its own rows of ``pairs``, then packed in chunk order: the list does not
        # depend on the number of chunks
        n = rows.pos.shape[0]
        nchunk = passes.scan_chunks()
        counts = np.zeros(nchunk, dtype=np.int64)
        by_entry = passes.copy_entry_boxes(n, lat.ent, win.wbox, ebox)
        boxes = ebox if by_entry else win.wbox
        store = pairs.pairs
        while True:
            passes.scan_pairs(n, rows.ids, lat.ent, lat.ek, boxes, by_entry, lat.cstart, store, counts, nx, ny, nz,
                              box.lx, box.lz)
            cap = store.shape[0] // nchunk
            most = 0        # counts.max() compiles numpy's reduction (a second of a cold start)
            for j in range(nchunk):
                most = max(most, counts[j])
            if most < cap:
                break
            store = np.empty((2 * nchunk * (most + 1), 4), dtype=store.dtype)
        npairs = _pack_pairs(store, counts, cap)
        adj = pairs.adj
        if adj.shape[0] < 2 * npairs:
            adj = np.empty((4 * npairs, 3), dtype=adj.dtype)
        _adjacency(store, npairs, pairs.adj_start, adj, n)
        return 0, k, Pairs(store, npairs, pairs.adj_start, adj)
    return build_window


@njit(cache=True)
def _window_length(vel, lat, ksteps, dt, box):
    """(status, steps k <= ksteps of the window, cells nx, ny, nz, velocity skins d0, d1, d2)
    of a window whose boxes fit the cells; the cell sizes and y0 go to ``lat.grid``.
    Status 2 when even a window of one step does not fit the box."""
    n = vel.shape[0]
    smax = box.smax
    lx = box.lx; ly = box.ly; lz = box.lz
    infl = box.infl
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
        return 2, 0, 1, 1, 1, 0.0, 0.0, 0.0
    vm0 = min(vm0, RMS_BOUND * np.sqrt(s0 / n))
    vm1 = min(vm1, RMS_BOUND * np.sqrt(s1 / n))
    vm2 = min(vm2, RMS_BOUND * np.sqrt(s2 / n))
    d0 = SKIN * vm0; d1 = SKIN * vm1; d2_ = SKIN * vm2
    nx = ny = nz = 1
    y0 = ly_grid = 0.0
    k = ksteps
    while True:
        T = k * dt
        e0 = ((vm0 + d0) * T + 2.0 * infl) * (1.0 + 1e-12)
        e1 = ((vm1 + d1) * T + 2.0 * infl) * (1.0 + 1e-12)
        e2 = ((vm2 + d2_) * T + 2.0 * infl) * (1.0 + 1e-12)
        y0 = (box.ylo if smax == 0 else 0.0) - e1
        ly_grid = (box.yhi if smax == 0 else ly) + e1 - y0
        nx, ny, nz = _grid_dims(lx, ly_grid, lz, e0, e1, e2, lat.cstart.shape[0] - 1, np.int64(2), np.int64(2))
        if nx >= 2 and nz >= 2 and (smax == 0 or ly >= 2.0 * e1):
            break
        if k == 1:
            return 2, 0, 1, 1, 1, 0.0, 0.0, 0.0
        k = max(1, k // 2)
    grid = lat.grid
    grid[GRID_NX] = nx; grid[GRID_NY] = ny; grid[GRID_NZ] = nz
    grid[GRID_INV_CX] = nx / lx; grid[GRID_INV_CY] = ny / ly_grid; grid[GRID_INV_CZ] = nz / lz  # inverse cell sizes
    grid[GRID_Y0] = y0
    return 0, k, nx, ny, nz, d0, d1, d2_


def _box_pass_src(pos, vel, win, klo, khi, grid, nx, ny, nz, d0, d1, d2_, T, box):
    """Window box of every particle, its lower and upper cells, and whether it is outside
    the window (wider than a cell or off the lattice); resets the wraps.

    The window boxes hold the step boxes of the window's first step as _contained computes
    them (h = dt <= T, skins >= 0), in floating point too: rounding keeps order, so
    x + min(0, (vx - d0) T) <= min(x, x + vx dt), and _fold widens with its input. The
    flight relies on it (``fresh``); tested. The records' arrays are read into locals
    before the ``prange`` loop (parfors lose the writes made through a record's field)."""
    wbox = win.wbox; nw = win.nw; outside = win.outside
    inv_cx = grid[GRID_INV_CX]; inv_cy = grid[GRID_INV_CY]; inv_cz = grid[GRID_INV_CZ]; y0 = grid[GRID_Y0]
    infl = box.infl; ylo = box.ylo; yhi = box.yhi; smax = box.smax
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
        kx0 = _floor_div(xa, inv_cx); kx1 = _floor_div(xb, inv_cx)
        ky0 = max(_floor_div(ya - y0, inv_cy), 0); ky1 = min(_floor_div(yb - y0, inv_cy), ny - 1)
        kz0 = _floor_div(za, inv_cz); kz1 = _floor_div(zb, inv_cz)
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


@no_refcount
def _fill_lattice(n, klo, khi, win, lat, nx, ny, nz):
    """The lattice of the n window boxes (a counting sort by the cell of the lower corner),
    and the lowest and highest y of the boxes into grid[GRID_YBOX_LO], grid[GRID_YBOX_HI]."""
    cstart = lat.cstart; ent = lat.ent; ek = lat.ek
    wbox = win.wbox; outside = win.outside
    ncell = nx * ny * nz
    for c in range(ncell + 1):
        cstart[c] = 0
    ybox_lo = np.inf
    ybox_hi = -np.inf
    for i in range(n):
        ybox_lo = min(ybox_lo, wbox[i, 2])
        ybox_hi = max(ybox_hi, wbox[i, 3])
        cstart[(_wrapk(klo[i, 0], nx) * ny + klo[i, 1]) * nz + _wrapk(klo[i, 2], nz) + 1] += 1
    for c in range(ncell):
        cstart[c + 1] += cstart[c]
    lat.grid[GRID_YBOX_LO] = ybox_lo
    lat.grid[GRID_YBOX_HI] = ybox_hi
    # fill (descending i, so a cell lists its entries in ascending order) with each entry's
    # lower corner and widths (bit 0, 1, 2: 2 cells in x, y, z; OUTSIDE_BIT); the serial
    # scan reads its window box through ``ent`` (a copy in cell order costs more than it
    # saves), the parallel one from a copy (_copy_entry_boxes_src)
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


@no_refcount
def _pack_pairs(pairs, counts, cap):
    """The pairs of the chunks (counts[j] rows from row j * cap) packed in chunk order;
    returns their number."""
    npairs = counts[0]
    for j in range(1, counts.shape[0]):
        for r in range(j * cap, j * cap + counts[j]):
            for c in range(4):
                pairs[npairs, c] = pairs[r, c]
            npairs += 1
    return npairs


@no_refcount
def _adjacency(pairs, npairs, adj_start, adj, n):
    """The pair list per particle, both directions (partner, image at the window's start),
    into adj_start and adj (which must hold 2 npairs rows)."""
    for i in range(n + 1):
        adj_start[i] = 0
    for q in range(npairs):
        adj_start[pairs[q, 0] + 1] += 1
        adj_start[pairs[q, 1] + 1] += 1
    for i in range(n):
        adj_start[i + 1] += adj_start[i]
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


@llvm_inlined
def _scan_entry(q, need, mz, kx, ip, pbox, ids, ent, ek, boxes, by_entry, pairs, r, lx, lz):
    """Entry q against p's window box ``pbox`` = (xa, xb, ya, yb, za, zb) (p's cell kx in x;
    q's widths must hold ``need``; z image mz; q's box is row q of ``boxes`` if
    ``by_entry``, else row ent[q]): the pair, smaller id first (_canonical), is written
    into row r whatever the outcome; returns whether it counts."""
    xa, xb, ya, yb, za, zb = pbox
    iq = ent[q]
    bq = q if by_entry else iq
    dx = kx - ek[q, 0]
    mx = (dx > 0) - (dx < 0)        # kx - kq is -nx, 0 or nx (nx >= 2)
    sx = mx * lx
    sz = mz * lz
    hit = (((ek[q, 3] & (need | OUTSIDE_BIT)) == need) & (xa <= boxes[bq, 1] + sx) & (boxes[bq, 0] + sx <= xb)
           & (ya <= boxes[bq, 3]) & (boxes[bq, 2] <= yb) & (za <= boxes[bq, 5] + sz) & (boxes[bq, 4] + sz <= zb))
    swap = ids[ip] > ids[iq]        # _canonical written with selects: its branches cost more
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
            pbox = (xa, xb, ya, yb, za, zb)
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
                            found += _scan_entry(np.int64(q), np.int64(needy | (4 if below else 0)),
                                                 np.int64(1 if kq < 0 else 0), np.int64(kx), np.int64(ip), pbox,
                                                 ids, ent, ek, boxes, np.bool_(by_entry), pairs,
                                                 np.int64(base + min(found, last)), lx, lz)
                        continue
                    for oz in range(ozlo, ozhi + 1):    # the column wraps in z: cell by cell
                        kz = kiz + oz
                        q0 = p + 1 if (ox == 0 and oy == 0 and oz == 0) else cstart[col + _wrapk(kz, nz)]
                        for q in range(q0, cstart[col + _wrapk(kz, nz) + 1]):
                            dz = kz - ek[q, 2]
                            found += _scan_entry(np.int64(q), np.int64(needy | (4 if oz < 0 else 0)),
                                                 np.int64((dz > 0) - (dz < 0)), np.int64(kx), np.int64(ip), pbox,
                                                 ids, ent, ek, boxes, np.bool_(by_entry), pairs,
                                                 np.int64(base + min(found, last)), lx, lz)
        counts[j] = found


def _one_chunk():
    return 1


def _chunk_per_thread():
    # the thread count as numba's parfors read it: cached, where numba.get_num_threads()
    # in a kernel is a ctypes pointer, which keeps the kernel and its callers out of the
    # cache (engine._threaded starts numba's threads before a threaded kernel runs, which
    # declares the symbol)
    return 4 * _iget_num_threads()


@njit(cache=True)
def _boxes_by_particle(n, ent, wbox, ebox):
    """The serial scan reads the window boxes through the entries (returns False)."""
    return False


def _copy_entry_boxes_src(n, ent, wbox, ebox):
    """The window boxes in the lattice's entry order, for the parallel scan (returns True):
    each of its chunks then reads rows of its own instead of rows all over ``wbox``, which
    the box pass wrote on all threads: a row written on one core is slow to read on
    another at random (docs/performance.md, "Threads")."""
    for p in prange(n):
        i = ent[p]
        for c in range(6):
            ebox[p, c] = wbox[i, c]
    return True
