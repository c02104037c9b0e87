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

from ._cells import _grid_dims
from ._events import (_canonical, _collide, _floor_div, _heap_pop, _heap_push, _key,  # noqa: F401
                      _pair_time, _pair_time_t, _push, _push_fixed, _rel, _wrapk)

WALLS = 0
PERIODIC = 1
LEES_EDWARDS = 2

# the cell itself, then the 13 neighbour offsets (x, y, z) of a half shell
_HS = np.array([(0, 0, 0)] + [(1, b, c) for b in (-1, 0, 1) for c in (-1, 0, 1)]
               + [(0, 1, c) for c in (-1, 0, 1)] + [(0, 0, 1)], dtype=np.int64)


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


@njit(cache=True, inline="always")
def _finish_particle(i, pos, vel, lx, ly, lz, ylo, yhi, ybc, jump, offset_end):
    """Bring particle i back into the box at the end of a step (periodic and LE maps)."""
    if ybc == WALLS:
        # round-off only: the flight never crosses a wall
        if pos[i, 1] < ylo:
            pos[i, 1] = ylo
        elif pos[i, 1] > yhi:
            pos[i, 1] = yhi
    else:
        if pos[i, 1] >= ly:
            pos[i, 1] -= ly
            pos[i, 0] -= offset_end
            vel[i, 0] -= jump
        elif pos[i, 1] < 0.0:
            pos[i, 1] += ly
            pos[i, 0] += offset_end
            vel[i, 0] += jump
        pos[i, 1] = _wrap(pos[i, 1], ly)
    pos[i, 0] = _wrap(pos[i, 0], lx)
    pos[i, 2] = _wrap(pos[i, 2], lz)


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


@njit(cache=True, inline="always")
def _image(k, kj, n):
    """Periods m with kj + m n == k, for k and kj congruent mod n (no division when m == 0)."""
    if k == kj:
        return 0
    return (k - kj) // n


@njit(cache=True)
def _query(i, s, t0, jmin, ids, pos, vel, tref, cnt, cstart, ent, ek, head, nodes, grid, dt, lx, ly,
           lz, infl, jump, offset0, d2, ev, evt, ht, hi, meta):
    """Predict collisions of the image s of particle i (from time t0) with the lattice entries.

    The image s of i sits s*ly higher, s*offset(t) further in x and moves s*jump faster.
    Entries sit in the cell of their box's lower corner and span at most 2 cells per axis,
    so a query box with k-range [qlo, qhi] meets the entries with lower corners in
    [qlo - 1, qhi]; each (entry, image) is visited once, at its unwrapped lower corner.
    Overflow nodes hang from every cell their box touches and are scanned in [qlo, qhi]
    (a pair may be predicted twice there: the events are identical). Entries j < jmin and
    j == i are skipped.
    """
    nx = int(grid[0]); ny = int(grid[1]); nz = int(grid[2])
    cx = grid[3]; cy = grid[4]; cz = grid[5]; y0 = grid[6]  # inverse cell sizes
    h0 = t0 - tref[i]
    px = pos[i, 0] + vel[i, 0] * h0 + s * (offset0 + jump * t0)
    py = pos[i, 1] + vel[i, 1] * h0 + s * ly
    pz = pos[i, 2] + vel[i, 2] * h0
    wx = vel[i, 0] + s * jump
    wy = vel[i, 1]
    wz = vel[i, 2]
    h = dt - t0
    qlo_y = _floor_div(min(py, py + wy * h) - infl - y0, cy)
    qhi_y = _floor_div(max(py, py + wy * h) + infl - y0, cy)
    if qhi_y < 0 or qlo_y > ny - 1:
        return ev, evt, ht, hi
    qlo_x = _floor_div(min(px, px + wx * h) - infl, cx)
    qhi_x = _floor_div(max(px, px + wx * h) + infl, cx)
    qlo_z = _floor_div(min(pz, pz + wz * h) - infl, cz)
    qhi_z = _floor_div(max(pz, pz + wz * h) + infl, cz)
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
                    mx = _image(kx, ek[p, 0], nx)
                    mz = _image(kz, ek[p, 2], nz)
                    a, b, sa, ma, na = _canonical(ids, i, j, s, mx, mz)
                    t = _pair_time_t(_rel(a, b, sa, ma, na, t0, pos, vel, tref, lx, ly, lz, jump,
                                         offset0), d2)
                    if t0 + t <= dt:
                        ev, evt, ht, hi = _push(ev, evt, ht, hi, meta, t0 + t, a, b, sa, ma, na,
                                                cnt[a], cnt[b], _key(ids, a, b))
                if kx < qlo_x or ky < qlo_y or kz < qlo_z:
                    continue
                q = head[cell]
                while q >= 0:
                    j = nodes[q, 0]
                    if j >= jmin and j != i:
                        mx = (kx - nodes[q, 1]) // nx
                        mz = (kz - nodes[q, 2]) // nz
                        a, b, sa, ma, na = _canonical(ids, i, j, s, mx, mz)
                        t = _pair_time_t(_rel(a, b, sa, ma, na, t0, pos, vel, tref, lx, ly, lz,
                                             jump, offset0), d2)
                        if t0 + t <= dt:
                            ev, evt, ht, hi = _push(ev, evt, ht, hi, meta, t0 + t, a, b, sa, ma, na,
                                                    cnt[a], cnt[b], _key(ids, a, b))
                    q = nodes[q, 3]
    return ev, evt, ht, hi


@njit(cache=True)
def _query_overflow(i, t0, smax, ovf_list, novf, ids, pos, vel, tref, cnt, dt, lx, ly, lz, jump,
                    offset0, d2, ev, evt, ht, hi, meta):
    """Predict i against every particle whose flight left its recorded box (all images)."""
    d = math.sqrt(d2) * (1.0 + 1e-9)    # conservative reach (round-off margin)
    h = dt - t0
    hi0 = t0 - tref[i]
    for q in range(novf):
        j = ovf_list[q]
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
            m0x = int(np.round(rx / lx))
            m0z = int(np.round(rz / lz))
            for mx in range(m0x - 1, m0x + 2):
                if abs(rx - mx * lx) > reach_x:
                    continue
                for mz in range(m0z - 1, m0z + 2):
                    if abs(rz - mz * lz) > reach_z:
                        continue
                    a, b, sa, ma, na = _canonical(ids, i, j, s, mx, mz)
                    t = _pair_time_t(_rel(a, b, sa, ma, na, t0, pos, vel, tref, lx, ly, lz, jump,
                                         offset0), d2)
                    if t0 + t <= dt:
                        ev, evt, ht, hi = _push(ev, evt, ht, hi, meta, t0 + t, a, b, sa, ma, na,
                                                cnt[a], cnt[b], _key(ids, a, b))
    return ev, evt, ht, hi


@njit(cache=True)
def _requery(a, t0, smax, ids, pos, vel, tref, cnt, klo, khi, cstart, ent, ek, head, nodes, orng, touched,
             grid, ovf_flag, ovf_list, meta_ovf, dt, lx, ly, lz, ylo, yhi, ybc, infl, jump, offset0,
             d2, ev, evt, ht, hi, meta):
    """All predictions for particle a after its velocity changed at time t0.

    If the rest of a's flight leaves the cells it was entered in (and its last overflow
    region), a is entered as overflow nodes into the cells of its new box; when that is not
    possible (node store full, box outside the lattice in y, or huge) it joins the linear
    overflow list, which every prediction scans over all images.
    """
    if ybc == WALLS:
        tw = _wall_time(pos[a, 1], vel[a, 1], ylo, yhi)
        if t0 + tw <= dt:
            ev, evt, ht, hi = _push(ev, evt, ht, hi, meta, t0 + tw, a, -1, 0, 0, 0, cnt[a], 0,
                                    _key(ids, a, -1))
    for s in range(-smax, smax + 1):
        ev, evt, ht, hi = _query(a, s, t0, 0, ids, pos, vel, tref, cnt, cstart, ent, ek, head, nodes,
                                 grid, dt, lx, ly, lz, infl, jump, offset0, d2, ev, evt, ht, hi,
                                 meta)
    if not ovf_flag[a]:
        nx = int(grid[0]); ny = int(grid[1]); nz = int(grid[2])
        h = dt - t0
        q0 = _floor_div(min(pos[a, 0], pos[a, 0] + vel[a, 0] * h) - infl, grid[3])
        q1 = _floor_div(max(pos[a, 0], pos[a, 0] + vel[a, 0] * h) + infl, grid[3])
        q2 = _floor_div(min(pos[a, 1], pos[a, 1] + vel[a, 1] * h) - infl - grid[6], grid[4])
        q3 = _floor_div(max(pos[a, 1], pos[a, 1] + vel[a, 1] * h) + infl - grid[6], grid[4])
        q4 = _floor_div(min(pos[a, 2], pos[a, 2] + vel[a, 2] * h) - infl, grid[5])
        q5 = _floor_div(max(pos[a, 2], pos[a, 2] + vel[a, 2] * h) + infl, grid[5])
        inside = (q0 >= klo[a, 0] and q1 <= khi[a, 0] and q2 >= klo[a, 1] and q3 <= khi[a, 1]
                  and q4 >= klo[a, 2] and q5 <= khi[a, 2])
        if not inside and orng[a, 0] <= orng[a, 1]:
            inside = (q0 >= orng[a, 0] and q1 <= orng[a, 1] and q2 >= orng[a, 2] and q3 <= orng[a, 3]
                      and q4 >= orng[a, 4] and q5 <= orng[a, 5])
        if not inside:
            ncells_box = (q1 - q0 + 1) * (q3 - q2 + 1) * (q5 - q4 + 1)
            if (q2 >= 0 and q3 <= ny - 1 and ncells_box <= 64
                    and meta_ovf[1] + ncells_box <= nodes.shape[0]
                    and meta_ovf[2] + ncells_box <= touched.shape[0]):
                for kx in range(q0, q1 + 1):
                    for ky in range(q2, q3 + 1):
                        for kz in range(q4, q5 + 1):
                            cell = (kx % nx * ny + ky) * nz + kz % nz
                            k = meta_ovf[1]
                            nodes[k, 0] = a; nodes[k, 1] = kx; nodes[k, 2] = kz
                            nodes[k, 3] = head[cell]
                            if head[cell] < 0:
                                touched[meta_ovf[2]] = cell
                                meta_ovf[2] += 1
                            head[cell] = k
                            meta_ovf[1] = k + 1
                orng[a, 0] = q0; orng[a, 1] = q1; orng[a, 2] = q2
                orng[a, 3] = q3; orng[a, 4] = q4; orng[a, 5] = q5
            else:
                ovf_flag[a] = True
                ovf_list[meta_ovf[0]] = a
                meta_ovf[0] += 1
    if meta_ovf[0] > 0:
        ev, evt, ht, hi = _query_overflow(a, t0, smax, ovf_list, meta_ovf[0], ids, pos, vel, tref, cnt,
                                          dt, lx, ly, lz, jump, offset0, d2, ev, evt, ht, hi, meta)
    return ev, evt, ht, hi


@njit(cache=True)
def _flight_events(ids, pos, vel, tref, cnt, klo, khi, cstart, ent, ek, ep, head, nodes, orng, touched,
                   touched_count, ovf_flag, ovf_list, vbound, ev, evt, ht, hi, dt, lx, ly, lz,
                   diameter, ybc, jump, offset0, e_pair, e_wall, max_events):
    """Ballistic flight of all particles over dt with exact, time-ordered collisions.

    On return every particle i sits at pos[i] at time tref[i] with velocity vel[i]
    (the caller moves it on to dt). Returns (status, pair collisions, wall collisions,
    ev, evt, ht, hi): status 0 ok, 1 event cap reached, 2 box too small.

    Lattice (docs/particles.md): every particle's swept box over the step, inflated by
    d/2, is entered in each cell it touches; cells are at least as wide as the largest
    box, so a box touches at most 2 cells per axis. Two spheres can only touch if their
    boxes overlap, so every possible contact is found from the cells of one box. A
    particle whose velocity changes inside the step is predicted again from the cells of
    its new box; if that box leaves its recorded cells it is entered again, as overflow
    nodes linked from the cells of the new box (see _requery).
    """
    n = pos.shape[0]
    ylo = 0.5 * diameter
    yhi = ly - 0.5 * diameter
    d2 = diameter * diameter
    infl = 0.5 * diameter * (1.0 + 1e-9)
    smax = 0 if ybc == WALLS else 1
    meta = np.zeros(2, dtype=np.int64)
    meta_ovf = np.zeros(3, dtype=np.int64)   # linear overflow list, nodes, touched cells
    # heads of the overflow nodes: clear those the last step used
    for k in range(touched_count[0]):
        head[touched[k]] = -1
    touched_count[0] = 0
    # --- lattice: cells at least as wide as the widest swept box. The widths come from a
    # bound on |v| per axis (last step's maxima + 25 %), checked on every particle while
    # it is entered; if one exceeds it the pass is redone with the exact maxima.
    if ev.shape[0] < n + 16:
        ev = np.empty((2 * n + 16, 8), dtype=np.int64)
        evt = np.empty(2 * n + 16)
    if ht.shape[0] < n + 16:
        ht = np.empty(2 * n + 16)
        hi = np.empty(2 * n + 16, dtype=np.int64)
    nx = ny = nz = 1
    cx = cy = cz = y0 = e1 = 0.0
    for attempt in range(2):
        if attempt == 1 or vbound[0] <= 0.0:
            for ax in range(3):
                vbound[ax] = 0.0
            for i in range(n):
                for ax in range(3):
                    vbound[ax] = max(vbound[ax], abs(vel[i, ax]))
        e0 = (vbound[0] * dt + 2.0 * infl) * (1.0 + 1e-12)
        e1 = (vbound[1] * dt + 2.0 * infl) * (1.0 + 1e-12)
        e2 = (vbound[2] * dt + 2.0 * infl) * (1.0 + 1e-12)
        y0 = (ylo if smax == 0 else 0.0) - e1
        ly_grid = (yhi if smax == 0 else ly) + e1 - y0
        nx, ny, nz = _grid_dims(lx, ly_grid, lz, e0, e1, e2, cstart.shape[0] - 1)
        if nx < 2 or nz < 2 or (smax == 1 and ly < 2.0 * e1):
            if attempt == 0:
                continue
            return 2, 0, 0, ev, evt, ht, hi
        cx = nx / lx          # inverse cell sizes
        cy = ny / ly_grid
        cz = nz / lz
        ncell = nx * ny * nz
        for c in range(ncell + 1):
            cstart[c] = 0
        meta[0] = 0
        meta[1] = 0
        m0 = 0.0; m1 = 0.0; m2 = 0.0
        ok = True
        for i in range(n):
            tref[i] = 0.0
            ovf_flag[i] = False
            orng[i, 0] = 0
            orng[i, 1] = -1
            x = pos[i, 0]; y = pos[i, 1]; z = pos[i, 2]
            vx = vel[i, 0]; vy = vel[i, 1]; vz = vel[i, 2]
            ax_ = abs(vx); ay_ = abs(vy); az_ = abs(vz)
            if ax_ > vbound[0] or ay_ > vbound[1] or az_ > vbound[2]:
                ok = False
                break
            m0 = max(m0, ax_); m1 = max(m1, ay_); m2 = max(m2, az_)
            klo[i, 0] = _floor_div(min(x, x + vx * dt) - infl, cx)
            khi[i, 0] = _floor_div(max(x, x + vx * dt) + infl, cx)
            ya = min(y, y + vy * dt)
            yb = max(y, y + vy * dt)
            if smax == 0:
                # fold the segment at the walls: the box then holds the reflected path too
                # (restitution <= 1 only shortens it), so a wall hit needs no overflow entry
                if ya < ylo:
                    yb = max(yb, 2.0 * ylo - ya)
                    ya = ylo
                if yb > yhi:
                    ya = min(ya, 2.0 * yhi - yb)
                    yb = yhi
                ya = max(ya, ylo)
            klo[i, 1] = max(_floor_div(ya - infl - y0, cy), 0)
            khi[i, 1] = min(_floor_div(yb + infl - y0, cy), ny - 1)
            klo[i, 2] = _floor_div(min(z, z + vz * dt) - infl, cz)
            khi[i, 2] = _floor_div(max(z, z + vz * dt) + infl, cz)
            cstart[(_wrapk(klo[i, 0], nx) * ny + klo[i, 1]) * nz + _wrapk(klo[i, 2], nz) + 1] += 1
            if smax == 0:
                tw = _wall_time(y, vy, ylo, yhi)
                if tw <= dt:
                    _push_fixed(ev, evt, ht, hi, meta, tw, i, -1, 0, 0, 0, cnt[i], 0, _key(ids, i, -1))
        if ok:
            vbound[0] = 1.25 * m0
            vbound[1] = 1.25 * m1
            vbound[2] = 1.25 * m2
            break
    grid = np.array([nx, ny, nz, cx, cy, cz, y0])
    ncell = nx * ny * nz
    for c in range(ncell):
        cstart[c + 1] += cstart[c]
    # fill (descending i, so a cell lists its entries in ascending order), with each entry's
    # unwrapped lower corner, its widths (bit 0, 1, 2: the box spans 2 cells in x, y, z), its
    # id, position and velocity (the scan below then reads the entries in order only)
    for i in range(n - 1, -1, -1):
        c = (_wrapk(klo[i, 0], nx) * ny + klo[i, 1]) * nz + _wrapk(klo[i, 2], nz)
        cstart[c + 1] -= 1
        p = cstart[c + 1]
        ent[p] = i
        ek[p, 0] = klo[i, 0]
        ek[p, 1] = klo[i, 1]
        ek[p, 2] = klo[i, 2]
        ek[p, 3] = (khi[i, 0] - klo[i, 0]) | ((khi[i, 1] - klo[i, 1]) << 1) | ((khi[i, 2] - klo[i, 2]) << 2)
        ek[p, 4] = ids[i]
        for ax in range(3):
            ep[p, ax] = pos[i, ax]
            ep[p, 3 + ax] = vel[i, ax]
    for c in range(ncell):
        cstart[c] = cstart[c + 1]
    cstart[ncell] = n
    # --- first predictions: boxes overlap only if their lower corners are neighbour cells;
    # each (pair, image) once: the same cell (later entries), or the 13 offsets of a half shell
    # (an offset o needs the box behind to span 2 cells: o = +1 the first, o = -1 the second)
    cap = ev.shape[0]
    while True:
        full = False
        for p in range(n):
            kix = ek[p, 0]; kiy = ek[p, 1]; kiz = ek[p, 2]; wi = ek[p, 3]
            for ox in range(2):
                if ox == 1 and not (wi & 1):
                    continue
                kx = kix + ox
                cx_ = _wrapk(kx, nx)
                for oy in range(-1 if ox == 1 else 0, 2 if wi & 2 else 1):
                    ky = kiy + oy
                    if ky < 0 or ky >= ny:
                        continue
                    for oz in range(-1 if ox == 1 or oy == 1 else 0, 2 if wi & 4 else 1):
                        kz = kiz + oz
                        # the widths an entry needs to be reached behind i (o = -1)
                        need = (2 if oy < 0 else 0) | (4 if oz < 0 else 0)
                        cell = (cx_ * ny + ky) * nz + _wrapk(kz, nz)
                        if ox == 0 and oy == 0 and oz == 0:
                            q0 = p + 1
                        else:
                            q0 = cstart[cell]
                        for q in range(q0, cstart[cell + 1]):
                            if ek[q, 3] & need != need:
                                continue
                            mx = _image(kx, ek[q, 0], nx)
                            mz = _image(kz, ek[q, 2], nz)
                            # _rel at t = 0 (tref = 0) of the pair with the smaller id first
                            pa = p; pb = q
                            if ek[p, 4] > ek[q, 4]:
                                pa = q; pb = p; mx = -mx; mz = -mz
                            t = _pair_time(ep[pa, 0] - ep[pb, 0] - mx * lx, ep[pa, 1] - ep[pb, 1],
                                           ep[pa, 2] - ep[pb, 2] - mz * lz, ep[pa, 3] - ep[pb, 3],
                                           ep[pa, 4] - ep[pb, 4], ep[pa, 5] - ep[pb, 5], d2)
                            if t <= dt:
                                if meta[0] < cap:
                                    a = ent[pa]; b = ent[pb]
                                    _push_fixed(ev, evt, ht, hi, meta, t, a, b, 0, mx, mz, cnt[a],
                                                cnt[b], _key(ids, a, b))
                                else:
                                    full = True
        if not full:
            break
        # not enough room: enlarge, queue the wall events again and redo the scan
        cap = 2 * cap
        ev = np.empty((cap, 8), dtype=np.int64)
        evt = np.empty(cap)
        ht = np.empty(cap)
        hi = np.empty(cap, dtype=np.int64)
        meta[0] = 0
        meta[1] = 0
        if smax == 0:
            for i in range(n):
                tw = _wall_time(pos[i, 1], vel[i, 1], ylo, yhi)
                if tw <= dt:
                    _push_fixed(ev, evt, ht, hi, meta, tw, i, -1, 0, 0, 0, cnt[i], 0, _key(ids, i, -1))
    if smax == 1:
        for i in range(n):
            # images of i across y (only near the y boundaries do they reach the lattice)
            if pos[i, 1] < 2.0 * e1 or pos[i, 1] > ly - 2.0 * e1:
                for s in (-1, 1):
                    ev, evt, ht, hi = _query(i, s, 0.0, i + 1, ids, pos, vel, tref, cnt, cstart, ent, ek,
                                             head, nodes, grid, dt, lx, ly, lz, infl, jump, offset0, d2, ev, evt,
                                             ht, hi, meta)
    # --- events in time order
    npp = 0
    nw = 0
    nproc = 0
    while meta[1] > 0:
        t = ht[0]
        k = int(hi[0])
        _heap_pop(ht, hi, ev, meta[1])
        meta[1] -= 1
        a = ev[k, 0]
        b = ev[k, 1]
        if cnt[a] != ev[k, 5] or (b >= 0 and cnt[b] != ev[k, 6]):
            continue
        nproc += 1
        if nproc > max_events:
            return 1, npp, nw, ev, evt, ht, hi
        ha = t - tref[a]
        pos[a, 0] += vel[a, 0] * ha
        pos[a, 1] += vel[a, 1] * ha
        pos[a, 2] += vel[a, 2] * ha
        tref[a] = t
        if b < 0:
            pos[a, 1] = ylo if vel[a, 1] < 0.0 else yhi
            vel[a, 1] = -e_wall * vel[a, 1]
            cnt[a] += 1
            nw += 1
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
        ev, evt, ht, hi = _requery(a, t, smax, ids, pos, vel, tref, cnt, klo, khi, cstart, ent, ek, head,
                                   nodes, orng, touched, grid, ovf_flag, ovf_list, meta_ovf, dt,
                                   lx, ly, lz, ylo, yhi, ybc, infl, jump, offset0, d2, ev, evt,
                                   ht, hi, meta)
        touched_count[0] = meta_ovf[2]
        if b >= 0:
            ev, evt, ht, hi = _requery(b, t, smax, ids, pos, vel, tref, cnt, klo, khi, cstart, ent, ek, head,
                                       nodes, orng, touched, grid, ovf_flag, ovf_list, meta_ovf,
                                       dt, lx, ly, lz, ylo, yhi, ybc, infl, jump, offset0, d2, ev,
                                       evt, ht, hi, meta)
            touched_count[0] = meta_ovf[2]
    return 0, npp, nw, ev, evt, ht, hi
