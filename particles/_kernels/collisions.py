"""Free flight with exact hard-sphere and wall collisions over one time step.

Within a step every particle moves on a straight line (the kick was applied at the
start of the step, see docs/particles.md), so contact times are roots of quadratics:
for the relative position r and velocity w of a pair, |r + w t| = d at

    t = c / (-b + sqrt(b^2 - a c)),   a = w.w, b = r.w, c = r.r - d^2,

the smaller root in a form free of cancellation, taken only when b < 0 (approaching)
and b^2 >= a c. A wall at y = d/2 (or ly - d/2) is met at t = (y_wall - y)/v_y.

Collisions (smooth spheres, equal masses): with n the unit line of centres,
v_a -= (1 + e)/2 (w.n) n, v_b += (1 + e)/2 (w.n) n: the normal relative velocity is
reversed and multiplied by the restitution e, the tangential part is kept; momentum is
conserved exactly and, for e = 1, kinetic energy. A wall reverses v_y times the wall
restitution.

Boundary codes: 0 walls, 1 periodic y, 2 Lees-Edwards (the image above, y + ly, is
shifted by +offset(t) in x and moves faster by shear_rate*ly; offset(t) grows as
shear_rate*ly*t).

Wall units. fastmath is off: the prediction relies on inf and exact comparisons.
"""
import math

import numpy as np
from numba import njit

from .events import _canonical, _floor_div, _image, _key, _pair_time_t, _push_room, _push_wall, _rel
from .jit import llvm_inlined, no_refcount
from .records import GRID_INV_CX, GRID_INV_CY, GRID_INV_CZ, GRID_NX, GRID_NY, GRID_NZ, GRID_Y0
from .records import LEES_EDWARDS, PERIODIC, WALLS  # noqa: F401  (the boundary codes, re-exported)


@njit(cache=True, inline="always")
def _wrap(x, length):
    """x mapped into [0, length) (one add or subtract in the usual case)."""
    if x < 0.0:
        x += length
    elif x >= length:
        x -= length
    if x < 0.0 or x >= length:
        x = x - math.floor(x / length) * length
        if x >= length or x < 0.0:
            x = 0.0
    return x


@llvm_inlined
def _finish_xyz(x, y, z, vx, box, offset_end):
    """(x, y, z, v_x) brought back into the box (an _records.Box) at the end of a step
    (periodic and LE maps).

    Works on values, not array rows: the array form kept numba from holding them in
    registers and cost several times as much."""
    ly = box.ly
    if box.ybc == WALLS:
        # round-off only: the flight never crosses a wall
        if y < box.ylo:
            y = box.ylo
        elif y > box.yhi:
            y = box.yhi
    else:
        if y >= ly:
            y -= ly
            x -= offset_end
            vx -= box.jump
        elif y < 0.0:
            y += ly
            x += offset_end
            vx += box.jump
        y = _wrap(y, ly)
    return _wrap(x, box.lx), y, _wrap(z, box.lz), vx


@njit(cache=True, inline="always")
def _fold(ya, yb, ylo, yhi):
    """The y-range of a path reflected at walls y = ylo, yhi (restitution <= 1)."""
    if ya < ylo:
        yb = max(yb, 2.0 * ylo - ya)
        ya = ylo
    if yb > yhi:
        ya = min(ya, 2.0 * yhi - yb)
        yb = yhi
    return max(ya, ylo), yb


@llvm_inlined
def _contained(x, y, z, vx, vy, vz, xa, xb, ya_, yb_, za, zb, h, box):
    """Is the path (x, y, z) + (vx, vy, vz) t, 0 <= t <= h, inflated by box.infl (folded at
    the walls when box.smax == 0) inside the box [xa, xb] x [ya_, yb_] x [za, zb]?

    On values: the same test on array rows, or in a helper taking arrays (numba counts a
    reference per array and call), cost several times as much in the flight's loops."""
    infl = box.infl
    ya = min(y, y + vy * h)
    yb = max(y, y + vy * h)
    if box.smax == 0:
        ya, yb = _fold(ya, yb, box.ylo, box.yhi)
    return (min(x, x + vx * h) - infl >= xa and max(x, x + vx * h) + infl <= xb
            and ya - infl >= ya_ and yb + infl <= yb_
            and min(z, z + vz * h) - infl >= za and max(z, z + vz * h) + infl <= zb)


@njit(cache=True, inline="always")
def _in_window(a, t0, rows, win, box, dt):
    """Is the rest of a's path from t0 (inflated, folded at walls) inside its window box
    (in the coordinates of the window's start) and a not outside the window?"""
    if win.outside[a]:
        return False
    pos = rows.pos
    vel = rows.vel
    wbox = win.wbox
    return _contained(pos[a, 0] + win.nw[a, 0] * box.lx, pos[a, 1], pos[a, 2] + win.nw[a, 1] * box.lz,
                      vel[a, 0], vel[a, 1], vel[a, 2], wbox[a, 0], wbox[a, 1], wbox[a, 2], wbox[a, 3],
                      wbox[a, 4], wbox[a, 5], dt - t0, box)


@njit(cache=True, inline="always")
def _wall_time(y, vy, ylo, yhi):
    """Time until a wall contact (>= 0), inf when moving parallel to the walls."""
    if vy < 0.0:
        return max((ylo - y) / vy, 0.0)
    if vy > 0.0:
        return max((yhi - y) / vy, 0.0)
    return np.inf


@njit(cache=True, inline="always")
def _fly_alone(i, pos, vel, dt, ylo, yhi, ybc, e_wall):
    """Ballistic flight of particle i over dt with only wall collisions; returns the wall hits."""
    hits = 0
    t = 0.0
    if ybc == WALLS:
        for _ in range(1000000):
            tw = _wall_time(pos[i, 1], vel[i, 1], ylo, yhi)
            if t + tw > dt:
                break
            pos[i, 0] += vel[i, 0] * tw
            pos[i, 2] += vel[i, 2] * tw
            pos[i, 1] = ylo if vel[i, 1] < 0.0 else yhi
            vel[i, 1] = -e_wall * vel[i, 1]
            t += tw
            hits += 1
    h = dt - t
    pos[i, 0] += vel[i, 0] * h
    pos[i, 1] += vel[i, 1] * h
    pos[i, 2] += vel[i, 2] * h
    return hits


@llvm_inlined
def _predict(i, j, s, mx, mz, t0, rows, box, dt, offset0, store):
    """Queue the contact of the image s of i with j shifted by (mx, mz), written smaller id
    first, if it comes before the end of the step. Typed once for its five call sites, all
    with int64 indices (_jit.llvm_inlined)."""
    ids = rows.ids
    a, b, sa, ma, na = _canonical(ids, i, j, s, mx, mz)
    t = _pair_time_t(_rel(a, b, sa, ma, na, t0, rows, box, offset0), box.d2)
    if t0 + t <= dt:
        _push_room(store, t0 + t, a, b, sa, ma, na, rows.cnt[a], rows.cnt[b], _key(ids, a, b))


@no_refcount
def _query(i, s, t0, jmin, rows, win, lat, ovf, box, dt, offset0, store):
    """Predict collisions of the image s of particle i (from time t0) with the lattice entries.

    The image s of i sits s*ly higher, s*offset(t) further in x and moves s*jump faster.
    Entries sit in the cell of their box's lower corner and span at most 2 cells per axis,
    so a query box with k-range [qlo, qhi] meets the entries with lower corners in
    [qlo - 1, qhi]; each (entry, image) is visited once, at its unwrapped lower corner.
    Entries are those of the window's start (see _window.py; ``win.nw`` counts the periodic
    wraps since). Overflow nodes hang from every cell their box touches and are scanned in
    [qlo, qhi] (a pair may be predicted twice there: the events are identical). Entries
    j < jmin and j == i are skipped. The look-ups allocate nothing: events go to the store
    through _push_room, which drops them and sets meta[FULL] when it is full (the flight
    then enlarges it and repeats the look-up).
    """
    grid = lat.grid
    cstart = lat.cstart; ent = lat.ent; ek = lat.ek
    nw = win.nw
    head = ovf.head; nodes = ovf.nodes
    pos = rows.pos; vel = rows.vel
    infl = box.infl
    nx = int(grid[GRID_NX]); ny = int(grid[GRID_NY]); nz = int(grid[GRID_NZ])
    inv_cx = grid[GRID_INV_CX]; inv_cy = grid[GRID_INV_CY]; inv_cz = grid[GRID_INV_CZ]; y0 = grid[GRID_Y0]
    h0 = t0 - rows.tref[i]
    px = pos[i, 0] + vel[i, 0] * h0 + s * (offset0 + box.jump * t0)
    py = pos[i, 1] + vel[i, 1] * h0 + s * box.ly
    pz = pos[i, 2] + vel[i, 2] * h0
    wx = vel[i, 0] + s * box.jump
    wy = vel[i, 1]
    wz = vel[i, 2]
    h = dt - t0
    qlo_y = _floor_div(min(py, py + wy * h) - infl - y0, inv_cy)
    qhi_y = _floor_div(max(py, py + wy * h) + infl - y0, inv_cy)
    if qhi_y < 0 or qlo_y > ny - 1:
        return
    qlo_x = _floor_div(min(px, px + wx * h) - infl, inv_cx)
    qhi_x = _floor_div(max(px, px + wx * h) + infl, inv_cx)
    qlo_z = _floor_div(min(pz, pz + wz * h) - infl, inv_cz)
    qhi_z = _floor_div(max(pz, pz + wz * h) + infl, inv_cz)
    for kx in range(qlo_x - 1, qhi_x + 1):
        cxm = kx % nx
        for ky in range(max(qlo_y - 1, 0), min(qhi_y, ny - 1) + 1):
            for kz in range(qlo_z - 1, qhi_z + 1):
                cell = (cxm * ny + ky) * nz + kz % nz
                for p in range(cstart[cell], cstart[cell + 1]):
                    j = ent[p]
                    if j < jmin or j == i:
                        continue
                    # the entry's k-range [k, k + w] must reach qlo on every axis
                    w = ek[p, 3]
                    if ((kx < qlo_x and not (w & 1)) or (ky < qlo_y and not (w & 2))
                            or (kz < qlo_z and not (w & 4))):
                        continue
                    # entries keep the cells of the window's start: j has since been
                    # wrapped nw[j] times
                    _predict(i, np.int64(j), s, np.int64(_image(kx, ek[p, 0], nx) + nw[j, 0]),
                             np.int64(_image(kz, ek[p, 2], nz) + nw[j, 1]), t0, rows, box, dt, offset0, store)
                if kx < qlo_x or ky < qlo_y or kz < qlo_z:
                    continue
                q = head[cell]
                while q >= 0:
                    j = nodes[q, 0]
                    if j >= jmin and j != i:
                        _predict(i, np.int64(j), s, np.int64((kx - nodes[q, 1]) // nx),
                                 np.int64((kz - nodes[q, 2]) // nz), t0, rows, box, dt, offset0, store)
                    q = nodes[q, 3]


@no_refcount
def _query_overflow(i, t0, smax, ovf, rows, box, dt, offset0, store):
    """Predict i against every particle whose flight left its recorded box (images in y
    -smax..smax, all images in x and z)."""
    pos = rows.pos; vel = rows.vel; tref = rows.tref
    lx = box.lx; ly = box.ly; lz = box.lz; jump = box.jump
    d = math.sqrt(box.d2) * (1.0 + 1e-9)    # conservative reach (round-off margin)
    h = dt - t0
    hi0 = t0 - tref[i]
    for q in range(ovf.meta[0]):
        j = ovf.listed[q]
        if j == i:
            continue
        hj = t0 - tref[j]
        wy = vel[i, 1] - vel[j, 1]
        wz = vel[i, 2] - vel[j, 2]
        reach_y = d + abs(wy) * h
        reach_z = d + abs(wz) * h
        for s in range(-smax, smax + 1):
            ry = pos[i, 1] + vel[i, 1] * hi0 + s * ly - (pos[j, 1] + vel[j, 1] * hj)
            if abs(ry) > reach_y:          # cannot meet within the step along y
                continue
            wx = vel[i, 0] + s * jump - vel[j, 0]
            reach_x = d + abs(wx) * h
            rx = pos[i, 0] + vel[i, 0] * hi0 + s * (offset0 + jump * t0) - (pos[j, 0] + vel[j, 0] * hj)
            rz = pos[i, 2] + vel[i, 2] * hi0 - (pos[j, 2] + vel[j, 2] * hj)
            m0x = int(np.rint(rx / lx))
            m0z = int(np.rint(rz / lz))
            for mx in range(m0x - 1, m0x + 2):
                if abs(rx - mx * lx) > reach_x:
                    continue
                for mz in range(m0z - 1, m0z + 2):
                    if abs(rz - mz * lz) > reach_z:
                        continue
                    _predict(i, np.int64(j), np.int64(s), np.int64(mx), np.int64(mz), t0, rows, box, dt, offset0,
                             store)


@no_refcount
def _requery_inside(a, t0, rows, win, pairs, lat, ovf, box, dt, offset0, store):
    """Predictions for particle a after a collision at t0 when the rest of its path lies
    inside its window box (walls; periodic y needs the images of _requery).

    Then a can only meet its listed partners (``pairs.adj``: partner, image at the window's
    start) and particles that left their own window boxes, which hang as overflow nodes
    from the cells of their paths (or sit in the linear overflow list).
    """
    pos = rows.pos; vel = rows.vel; ids = rows.ids
    nw = win.nw
    adj = pairs.adj
    infl = box.infl
    tw = _wall_time(pos[a, 1], vel[a, 1], box.ylo, box.yhi)
    if t0 + tw <= dt:
        _push_wall(store, t0 + tw, a, rows.cnt[a], _key(ids, a, -1))
    for q in range(pairs.adj_start[a], pairs.adj_start[a + 1]):
        j = adj[q, 0]
        _predict(a, np.int64(j), np.int64(0), np.int64(adj[q, 1] - nw[a, 0] + nw[j, 0]),
                 np.int64(adj[q, 2] - nw[a, 1] + nw[j, 1]), t0, rows, box, dt, offset0, store)
    if ovf.meta[1] > 0:
        grid = lat.grid
        head = ovf.head; nodes = ovf.nodes
        nx = int(grid[GRID_NX]); ny = int(grid[GRID_NY]); nz = int(grid[GRID_NZ])
        h = dt - t0
        px = pos[a, 0]; py = pos[a, 1]; pz = pos[a, 2]
        qlo_y = max(_floor_div(min(py, py + vel[a, 1] * h) - infl - grid[GRID_Y0], grid[GRID_INV_CY]), 0)
        qhi_y = min(_floor_div(max(py, py + vel[a, 1] * h) + infl - grid[GRID_Y0], grid[GRID_INV_CY]), ny - 1)
        qlo_x = _floor_div(min(px, px + vel[a, 0] * h) - infl, grid[GRID_INV_CX])
        qhi_x = _floor_div(max(px, px + vel[a, 0] * h) + infl, grid[GRID_INV_CX])
        qlo_z = _floor_div(min(pz, pz + vel[a, 2] * h) - infl, grid[GRID_INV_CZ])
        qhi_z = _floor_div(max(pz, pz + vel[a, 2] * h) + infl, grid[GRID_INV_CZ])
        for kx in range(qlo_x, qhi_x + 1):
            for ky in range(qlo_y, qhi_y + 1):
                for kz in range(qlo_z, qhi_z + 1):
                    q = head[(kx % nx * ny + ky) * nz + kz % nz]
                    while q >= 0:
                        j = nodes[q, 0]
                        if j != a:
                            _predict(a, np.int64(j), np.int64(0), np.int64((kx - nodes[q, 1]) // nx),
                                     np.int64((kz - nodes[q, 2]) // nz), t0, rows, box, dt, offset0, store)
                        q = nodes[q, 3]
    if ovf.meta[0] > 0:
        _query_overflow(a, t0, np.int64(0), ovf, rows, box, dt, offset0, store)


@no_refcount
def _requery(a, t0, wall_event, rows, win, lat, ovf, box, dt, offset0, store):
    """All predictions for particle a after its velocity changed at time t0 (its wall
    event too if ``wall_event``, between walls).

    If the rest of a's flight leaves its window box (and its last overflow region), a is
    entered as overflow nodes into the cells of its new box; when that is not
    possible (node store full, box outside the lattice in y, or huge) it joins the linear
    overflow list, which every prediction scans over all images.
    """
    pos = rows.pos; vel = rows.vel
    infl = box.infl
    if wall_event and box.ybc == WALLS:
        tw = _wall_time(pos[a, 1], vel[a, 1], box.ylo, box.yhi)
        if t0 + tw <= dt:
            _push_wall(store, t0 + tw, a, rows.cnt[a], _key(rows.ids, a, -1))
    for s in range(-box.smax, box.smax + 1):
        _query(a, s, t0, np.int64(0), rows, win, lat, ovf, box, dt, offset0, store)
    meta = ovf.meta
    if not ovf.flag[a]:
        grid = lat.grid
        orng = ovf.orng; nodes = ovf.nodes; head = ovf.head; touched = ovf.touched
        nx = int(grid[GRID_NX]); ny = int(grid[GRID_NY]); nz = int(grid[GRID_NZ])
        h = dt - t0
        q0 = _floor_div(min(pos[a, 0], pos[a, 0] + vel[a, 0] * h) - infl, grid[GRID_INV_CX])
        q1 = _floor_div(max(pos[a, 0], pos[a, 0] + vel[a, 0] * h) + infl, grid[GRID_INV_CX])
        q2 = _floor_div(min(pos[a, 1], pos[a, 1] + vel[a, 1] * h) - infl - grid[GRID_Y0], grid[GRID_INV_CY])
        q3 = _floor_div(max(pos[a, 1], pos[a, 1] + vel[a, 1] * h) + infl - grid[GRID_Y0], grid[GRID_INV_CY])
        q4 = _floor_div(min(pos[a, 2], pos[a, 2] + vel[a, 2] * h) - infl, grid[GRID_INV_CZ])
        q5 = _floor_div(max(pos[a, 2], pos[a, 2] + vel[a, 2] * h) + infl, grid[GRID_INV_CZ])
        # inside its window box? Then its lattice entry and the pair list still cover it
        inside = _in_window(a, t0, rows, win, box, dt)
        if not inside and orng[a, 0] <= orng[a, 1]:
            inside = (q0 >= orng[a, 0] and q1 <= orng[a, 1] and q2 >= orng[a, 2] and q3 <= orng[a, 3]
                      and q4 >= orng[a, 4] and q5 <= orng[a, 5])
        if not inside:
            ncells_box = (q1 - q0 + 1) * (q3 - q2 + 1) * (q5 - q4 + 1)
            if (q2 >= 0 and q3 <= ny - 1 and ncells_box <= 64
                    and meta[1] + ncells_box <= nodes.shape[0]
                    and meta[2] + ncells_box <= touched.shape[0]):
                for kx in range(q0, q1 + 1):
                    for ky in range(q2, q3 + 1):
                        for kz in range(q4, q5 + 1):
                            cell = (kx % nx * ny + ky) * nz + kz % nz
                            k = meta[1]
                            nodes[k, 0] = a; nodes[k, 1] = kx; nodes[k, 2] = kz
                            nodes[k, 3] = head[cell]
                            if head[cell] < 0:
                                touched[meta[2]] = cell
                                meta[2] += 1
                            head[cell] = k
                            meta[1] = k + 1
                orng[a, 0] = q0; orng[a, 1] = q1; orng[a, 2] = q2
                orng[a, 3] = q3; orng[a, 4] = q4; orng[a, 5] = q5
            else:
                ovf.flag[a] = True
                ovf.listed[meta[0]] = a
                meta[0] += 1
    if meta[0] > 0:
        _query_overflow(a, t0, box.smax, ovf, rows, box, dt, offset0, store)
    ovf.touched_count[0] = meta[2]
