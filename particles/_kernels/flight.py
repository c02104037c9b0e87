"""The flight of one step within a collision window (_window.py): ballistic paths with
exact, time-ordered pair and wall collisions.

A step runs in phases: START lists the escaped particles and the wall
candidates (_step_flags) and queues the wall events and the listed pairs of contained
particles; ESCAPED looks up every escaped particle in the lattice (_requery); IMAGES looks
up the y images of contained particles that can reach the window boxes (periodic y);
EVENTS processes the events in time order, predicting again for the particles of each
(_repredict). START and EVENTS are kernels; the small phases are inlined into
:func:`_flight_phases` and :func:`_flight_window` into the step loop: each level of
kernels costs LLVM another optimisation of everything it calls (docs/performance.md,
"Cold start").
The phases allocate nothing (no reference counting, _jit.no_refcount): when the event
store is full a phase returns NEED_ROOM, :func:`_flight_window` doubles the store and the
flight goes on where ``meta`` says it stands.

Wall units. fastmath is off: the prediction relies on inf and exact comparisons.
"""
import numpy as np
from numba import njit, prange

from .collisions import _contained, _in_window, _query, _requery, _requery_inside, _wall_time
from .events import (FULL, QUEUED, STORED, _collide, _grow_events, _heap_pop, _key, _pair_time_t, _push_room,
                      _push_wall, _rel)
from .records import EV_A, EV_B, EV_COUNT_A, EV_COUNT_B, EV_IMAGE, EV_MX, EV_MZ, GRID_YBOX_HI, GRID_YBOX_LO
from .jit import llvm_inlined, no_refcount

# where the flight stands, in ``meta`` of the event store after its counters (_events):
# its phase, the next item of the phase, the number of escaped particles and of those with
# y images, the collision counts, the events processed, and the particles (a, b) whose
# look-ups after the last event must be redone (-1: none)
PHASE, NEXT, NESC, NCAND, NPP, NWALL, NPROC, PEND_A, PEND_B = range(3, 12)
META_SIZE = 12
NEED_ROOM = 3           # a status of the phases: the event store is full
START, ESCAPED, IMAGES, EVENTS = range(4)


@llvm_inlined
def _step_flags(i, pos, vel, wbox, nw, outside, dt, box, fresh):
    """(may i meet a wall in this step, is i contained): the wall test is conservative by a
    band 1e-9 ly wide around the walls; in a fresh window the step box lies in the window
    box by construction, in floating point too (_window._box_pass_src; tested)."""
    band = 1e-9 * box.ly
    y = pos[i, 1]
    vy = vel[i, 1]
    wc = box.smax == 0 and (min(y, y + vy * dt) <= box.ylo + band or max(y, y + vy * dt) >= box.yhi - band)
    inside = not outside[i] and (fresh or _contained(
        pos[i, 0] + nw[i, 0] * box.lx, y, pos[i, 2] + nw[i, 1] * box.lz, vel[i, 0], vy, vel[i, 2], wbox[i, 0],
        wbox[i, 1], wbox[i, 2], wbox[i, 3], wbox[i, 4], wbox[i, 5], dt, box))
    return wc, inside


@njit(cache=True)
def _no_flags(pos, vel, win, flags, dt, box, fresh):
    """The serial flight computes the flags itself (returns False)."""
    return False


def _flag_pass_src(pos, vel, win, flags, dt, box, fresh):
    """_step_flags of every particle into (flags.wflag, flags.escaped), for the parallel
    binding (returns True): each thread tests the rows it moved in the end-of-step pass,
    and the flight only lists the flags (on two threads the flight, whose containment loop
    read rows the other core wrote, was a fifth of the step). The records' arrays are read
    into locals before the ``prange`` loop (parfors lose the writes made through a
    record's field)."""
    wbox = win.wbox; nw = win.nw; outside = win.outside
    wflag = flags.wflag; escaped = flags.escaped
    for i in prange(pos.shape[0]):
        wc, inside = _step_flags(np.int64(i), pos, vel, wbox, nw, outside, dt, box, fresh)
        wflag[i] = wc
        escaped[i] = not inside
    return True


@njit(cache=True, inline="always")
def _flight_window(rows, win, pairs, flags, lat, ovf, store, box, dt, offset0, e_pair, e_wall, max_events, fresh,
                   flagged):
    """Ballistic flight of all particles over dt with exact, time-ordered collisions, within
    a window built by _window.make_build_window (records of _records); ``fresh``: the
    window was built at this step, from these positions and velocities (every particle
    not outside it is then contained); ``flagged``: ``flags.escaped`` and ``flags.wflag``
    already hold :func:`_step_flags` of every particle (the parallel binding's flag pass).

    On entry tref is 0 (the end-of-step pass resets it) and no particle has overflow
    nodes (``ovf.orng`` empty, ``ovf.flag`` off: this function resets them before
    returning). On return every particle i sits at pos[i] at time tref[i] with velocity
    vel[i] (the caller moves it on to dt). Returns (status, pair collisions, wall
    collisions, the event store): status 0 ok, 1 event cap reached. The store (of any
    length on entry) is returned rebuilt on longer arrays when it was full.
    """
    meta = store.meta
    for c in range(META_SIZE):
        meta[c] = 0
    omet = ovf.meta     # linear overflow list, nodes, touched cells
    for c in range(3):
        omet[c] = 0
    while True:
        status = _flight_phases(rows, win, pairs, flags, lat, ovf, store, box, dt, offset0, e_pair, e_wall,
                                max_events, fresh, flagged)
        if status != NEED_ROOM:
            break
        store = _grow_events(store)
        meta[FULL] = 0
    if status != 0:
        return status, meta[NPP], meta[NWALL], store
    # the overflow state back to empty, only for the particles that have some
    for q in range(omet[0]):
        ovf.flag[ovf.listed[q]] = False
    orng = ovf.orng
    for q in range(omet[1]):
        orng[ovf.nodes[q, 0], 0] = 0
        orng[ovf.nodes[q, 0], 1] = -1
    return 0, meta[NPP], meta[NWALL], store


@no_refcount
def _flight_phases(rows, win, pairs, flags, lat, ovf, store, box, dt, offset0, e_pair, e_wall, max_events, fresh,
                   flagged):
    """The phases of the flight from the one ``store.meta`` names (START, ESCAPED, IMAGES,
    EVENTS). Returns 0 when done, 1 when the event cap is reached, NEED_ROOM when
    the event store is full: an event was dropped (_push_room). The call after the arrays
    are enlarged starts the phase START again, or repeats the look-up that was cut (the
    events it had queued are then queued twice, which is harmless) and goes on."""
    meta = store.meta
    if meta[PHASE] == START and _flight_start(rows, win, pairs, flags, ovf, store, box, dt, offset0, fresh,
                                              flagged):
        return NEED_ROOM
    if meta[PHASE] == ESCAPED and _flight_escaped(rows, win, flags, lat, ovf, store, box, dt, offset0):
        return NEED_ROOM
    if meta[PHASE] == IMAGES and _flight_images(rows, win, flags, lat, ovf, store, box, dt, offset0):
        return NEED_ROOM
    if meta[PEND_A] >= 0 and _flight_pending(rows, win, pairs, lat, ovf, store, box, dt, offset0):
        return NEED_ROOM
    return _flight_events(rows, win, pairs, lat, ovf, store, box, dt, offset0, e_pair, e_wall, max_events)


@no_refcount
def _flight_start(rows, win, pairs, flags, ovf, store, box, dt, offset0, fresh, flagged):
    """Phase START: the escaped particles and the wall candidates listed (_step_flags), the
    wall events queued after the loop (the pushes inside it cost more), then the listed
    pairs of contained particles. Returns whether the store is full (the phase then
    starts again: it changes nothing else)."""
    pos = rows.pos; vel = rows.vel; ids = rows.ids; cnt = rows.cnt
    escaped = flags.escaped; wflag = flags.wflag; esc = flags.esc; wcand = flags.wcand
    head = ovf.head; touched = ovf.touched; touched_count = ovf.touched_count
    n = pos.shape[0]
    for k in range(touched_count[0]):        # heads of the overflow nodes of the last step
        head[touched[k]] = -1
    touched_count[0] = 0
    nesc = 0
    nwc = 0
    # two loops, not one pass of flags for both bindings: a flag pass before the serial
    # flight makes it slower (docs/performance.md)
    if flagged:
        for i in range(n):
            if wflag[i]:
                wcand[nwc] = i
                nwc += 1
            if escaped[i]:
                esc[nesc] = i
                nesc += 1
    else:
        wbox = win.wbox; nw = win.nw; outside = win.outside
        for i in range(n):
            wc, inside = _step_flags(i, pos, vel, wbox, nw, outside, dt, box, fresh)
            if wc:
                wcand[nwc] = i
                nwc += 1
            escaped[i] = not inside
            if not inside:
                esc[nesc] = i
                nesc += 1
    for q in range(nwc):
        i = wcand[q]
        tw = _wall_time(pos[i, 1], vel[i, 1], box.ylo, box.yhi)
        if tw <= dt:
            _push_wall(store, tw, i, cnt[i], _key(ids, i, -1))
    plist = pairs.pairs
    nw = win.nw
    for q in range(pairs.npairs):
        a = plist[q, 0]
        b = plist[q, 1]
        if escaped[a] or escaped[b]:
            continue
        mx = plist[q, 2] - nw[a, 0] + nw[b, 0]
        mz = plist[q, 3] - nw[a, 1] + nw[b, 1]
        t = _pair_time_t(_rel(np.int64(a), np.int64(b), np.int64(0), np.int64(mx), np.int64(mz), 0.0, rows, box,
                              offset0), box.d2)
        if t <= dt:
            _push_room(store, t, np.int64(a), np.int64(b), np.int64(0), np.int64(mx), np.int64(mz), cnt[a], cnt[b],
                       _key(ids, a, b))
    meta = store.meta
    if meta[FULL]:
        meta[STORED] = 0
        meta[QUEUED] = 0
        return True
    meta[NESC] = nesc
    meta[NEXT] = 0
    meta[PEND_A] = -1
    meta[PHASE] = ESCAPED
    return False


@njit(cache=True, inline="always")
def _flight_escaped(rows, win, flags, lat, ovf, store, box, dt, offset0):
    """Phase ESCAPED: each escaped particle looked up like a particle after a collision at
    t = 0 (the first _requery enters it as overflow nodes; its wall event is already
    queued); then the contained particles whose images across y can reach the window
    boxes (paths into [grid[GRID_YBOX_LO], grid[GRID_YBOX_HI]]) listed after them in ``flags.esc`` (escaped
    partners look them up themselves). Returns whether the store is full."""
    meta = store.meta
    esc = flags.esc
    for e in range(meta[NEXT], meta[NESC]):
        _requery(np.int64(esc[e]), 0.0, np.bool_(False), rows, win, lat, ovf, box, dt, offset0, store)
        if meta[FULL]:
            meta[NEXT] = e
            return True
    ncand = meta[NESC]
    if box.smax == 1:
        pos = rows.pos; vel = rows.vel; escaped = flags.escaped; grid = lat.grid
        infl = box.infl; ly = box.ly
        for i in range(pos.shape[0]):
            if not escaped[i]:
                y = pos[i, 1]
                y1 = y + vel[i, 1] * dt
                if min(y, y1) - infl + ly <= grid[GRID_YBOX_HI] or max(y, y1) + infl - ly >= grid[GRID_YBOX_LO]:
                    esc[ncand] = i
                    ncand += 1
    meta[NCAND] = ncand
    meta[NEXT] = meta[NESC]
    meta[PHASE] = IMAGES
    return False


@njit(cache=True, inline="always")
def _flight_images(rows, win, flags, lat, ovf, store, box, dt, offset0):
    """Phase IMAGES: the images across y of the candidates of phase ESCAPED looked up in the
    lattice (entries j > i: each pair once). Returns whether the store is full."""
    meta = store.meta
    esc = flags.esc
    pos = rows.pos; vel = rows.vel; grid = lat.grid
    infl = box.infl; ly = box.ly
    for e in range(meta[NEXT], meta[NCAND]):
        i = np.int64(esc[e])    # the index type of _query's other call site: one compiled variant
        y = pos[i, 1]
        y1 = y + vel[i, 1] * dt
        for s in (-1, 1):
            if (s == 1 and min(y, y1) - infl + ly <= grid[GRID_YBOX_HI]) or (s == -1 and max(y, y1) + infl - ly >= grid[GRID_YBOX_LO]):
                _query(i, s, 0.0, i + 1, rows, win, lat, ovf, box, dt, offset0, store)
        if meta[FULL]:
            meta[NEXT] = e
            return True
    meta[PHASE] = EVENTS
    return False


@njit(cache=True, inline="always")
def _flight_pending(rows, win, pairs, lat, ovf, store, box, dt, offset0):
    """The look-ups after the last event, cut short by a full store (tref is its time).
    Returns whether the store is full again."""
    meta = store.meta
    for c in (meta[PEND_A], meta[PEND_B]):
        if c < 0:
            break
        _repredict(c, rows.tref[c], rows, win, pairs, lat, ovf, box, dt, offset0, store)
        if meta[FULL]:
            if c != meta[PEND_A]:
                meta[PEND_A] = c
                meta[PEND_B] = -1
            return True
    meta[PEND_A] = -1
    return False


@no_refcount
def _flight_events(rows, win, pairs, lat, ovf, store, box, dt, offset0, e_pair, e_wall, max_events):
    """Phase EVENTS: the events in time order; after each, the predictions for its
    particles (_repredict). Returns 0 when the queue is empty, 1 when the event cap is
    reached, NEED_ROOM when the store is full (the look-ups to redo in PEND_A, PEND_B)."""
    meta = store.meta
    ev = store.ev; ht = store.ht; hi = store.hi
    pos = rows.pos; vel = rows.vel; tref = rows.tref; cnt = rows.cnt
    npp = meta[NPP]
    nwl = meta[NWALL]
    nproc = meta[NPROC]
    status = 0
    while meta[QUEUED] > 0:
        t = ht[0]
        k = int(hi[0])
        _heap_pop(ht, hi, ev, meta[QUEUED])
        meta[QUEUED] -= 1
        a = ev[k, EV_A]
        b = ev[k, EV_B]
        if cnt[a] != ev[k, EV_COUNT_A] or (b >= 0 and cnt[b] != ev[k, EV_COUNT_B]):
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
            pos[a, 1] = box.ylo if vel[a, 1] < 0.0 else box.yhi
            vel[a, 1] = -e_wall * vel[a, 1]
            cnt[a] += 1
            nwl += 1
        else:
            hb = t - tref[b]
            pos[b, 0] += vel[b, 0] * hb
            pos[b, 1] += vel[b, 1] * hb
            pos[b, 2] += vel[b, 2] * hb
            tref[b] = t
            rx, ry, rz, wx, wy, wz = _rel(a, b, ev[k, EV_IMAGE], ev[k, EV_MX], ev[k, EV_MZ], t, rows, box, offset0)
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
            _repredict(c, t, rows, win, pairs, lat, ovf, box, dt, offset0, store)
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


@njit(cache=True, inline="always")
def _repredict(c, t, rows, win, pairs, lat, ovf, box, dt, offset0, store):
    """The predictions for particle c after its velocity changed at time t: from its listed
    partners and the overflow nodes when the rest of its path lies in its window box
    (walls), else from the lattice (_requery)."""
    if box.smax == 0 and _in_window(c, t, rows, win, box, dt):
        _requery_inside(c, t, rows, win, pairs, lat, ovf, box, dt, offset0, store)
    else:
        _requery(c, t, np.bool_(True), rows, win, lat, ovf, box, dt, offset0, store)
