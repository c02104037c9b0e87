"""Event primitives of the collision flight: contact times, the collision rule, the event
queue (a binary min-heap with validity counters and tie-break keys), canonical pair
orientation, and integer helpers of the cell lattice.

Contact of a pair with relative position r and velocity w: |r + w t| = d at

    t = c / (-b + sqrt(b^2 - a c)),   a = w.w, b = r.w, c = r.r - d^2,

the smaller root in a form free of cancellation, taken only when b < 0 (approaching) and
b^2 >= a c. Collisions (smooth spheres, equal masses): with n the unit line of centres,
v_a -= (1 + e)/2 (w.n) n, v_b += (1 + e)/2 (w.n) n.

Wall units. fastmath is off: the prediction relies on inf and exact comparisons.
"""
import math

import numpy as np
from numba import njit

from .jit import llvm_inlined
from .records import EV_A, EV_B, EV_COUNT_A, EV_COUNT_B, EV_IMAGE, EV_KEY, EV_MX, EV_MZ, Events


# ---------------------------------------------------------------------------
# pair prediction and resolution


@njit(cache=True, inline="always")
def _pair_time(rx, ry, rz, wx, wy, wz, d2):
    """First time t >= 0 with |r + w t|^2 = d2 while approaching; inf if none."""
    b = rx * wx + ry * wy + rz * wz
    if b >= 0.0:
        return np.inf
    a = wx * wx + wy * wy + wz * wz
    c = rx * rx + ry * ry + rz * rz - d2
    disc = b * b - a * c
    if disc < 0.0:
        return np.inf
    if c <= 0.0:
        return 0.0
    return c / (-b + math.sqrt(disc))


@njit(cache=True, inline="always")
def _collide(va, vb, rx, ry, rz, wx, wy, wz, e):
    """Smooth-sphere collision rule: returns the impulse per unit mass (Dx, Dy, Dz).

    v_a -= D, v_b += D with D = (1 + e)/2 (w.n) n, n = r/|r|, w = v_a - v_b (image
    velocity shifts included). Only applied when w.n < 0.
    """
    r = math.sqrt(rx * rx + ry * ry + rz * rz)
    nx = rx / r; ny = ry / r; nz = rz / r
    wn = wx * nx + wy * ny + wz * nz
    if wn >= 0.0:
        return 0.0, 0.0, 0.0
    f = 0.5 * (1.0 + e) * wn
    return f * nx, f * ny, f * nz


# ---------------------------------------------------------------------------
# event queue: a binary min-heap of (time, event index)

# the event store's counters in ``meta``: events stored in ``ev`` (their rows are never
# reused within a step), events queued in the heap (ht, hi), and a flag set when an event
# was dropped for want of room (_push_room)
STORED, QUEUED, FULL = 0, 1, 2


@njit(cache=True)
def _grow_f(a):
    """``a`` (1-d) copied into the first half of an array twice as long (loops: see _grow_i2)."""
    b = np.empty(2 * a.shape[0], dtype=a.dtype)
    for k in range(a.shape[0]):
        b[k] = a[k]
    return b


@njit(cache=True)
def _grow_i2(a):
    """``a`` (2-d) copied into the first rows of an array with twice as many; loops, not
    ``b[:m] = a``, whose shape check numba compiles with its error message (seconds of a
    cold start)."""
    b = np.empty((2 * a.shape[0], a.shape[1]), dtype=a.dtype)
    for k in range(a.shape[0]):
        for c in range(a.shape[1]):
            b[k, c] = a[k, c]
    return b


@njit(cache=True)
def _grow_events(store):
    """The event store (an _records.Events) rebuilt on arrays twice as long, its events and
    counters kept."""
    return Events(_grow_i2(store.ev), _grow_f(store.evt), _grow_f(store.ht), _grow_f(store.hi), store.meta)


@njit(cache=True, inline="always")
def _heap_push(ht, hi, ev, size, t, idx):
    """Queue event idx at time t; equal times are ordered by the event key ev[idx, EV_KEY]."""
    key = ev[idx, EV_KEY]
    k = size
    while k > 0:
        p = (k - 1) >> 1
        tp = ht[p]
        if tp < t or (tp == t and ev[hi[p], 7] <= key):
            break
        ht[k] = tp; hi[k] = hi[p]
        k = p
    ht[k] = t; hi[k] = idx


@njit(cache=True, inline="always")
def _heap_pop(ht, hi, ev, size):
    """Remove the root of a heap of ``size`` >= 1 (caller reads ht[0], hi[0] first)."""
    size -= 1
    t = ht[size]; idx = hi[size]
    key = ev[idx, EV_KEY]
    k = 0
    while True:
        c = 2 * k + 1
        if c >= size:
            break
        if c + 1 < size and (ht[c + 1] < ht[c] or (ht[c + 1] == ht[c] and ev[hi[c + 1], 7] < ev[hi[c], 7])):
            c += 1
        if ht[c] > t or (ht[c] == t and ev[hi[c], 7] >= key):
            break
        ht[k] = ht[c]; hi[k] = hi[c]
        k = c
    if size > 0:
        ht[k] = t; hi[k] = idx


@njit(cache=True, inline="always")
def _push_fixed(store, t, a, b, s, mx, mz, ca, cb, key):
    """Store an event and queue it, in arrays known to have room (no reallocation)."""
    ev = store.ev
    meta = store.meta
    k = meta[STORED]
    ev[k, EV_A] = a; ev[k, EV_B] = b; ev[k, EV_IMAGE] = s; ev[k, EV_MX] = mx; ev[k, EV_MZ] = mz
    ev[k, EV_COUNT_A] = ca; ev[k, EV_COUNT_B] = cb; ev[k, EV_KEY] = key
    store.evt[k] = t
    _heap_push(store.ht, store.hi, ev, meta[QUEUED], t, k)
    meta[STORED] = k + 1
    meta[QUEUED] += 1


@llvm_inlined
def _push_room(store, t, a, b, s, mx, mz, ca, cb, key):
    """:func:`_push_fixed` if the store (an _records.Events) has room; else the event is
    dropped and meta[FULL] set. The caller then enlarges the arrays and predicts again for
    the same particle: an event queued twice is harmless (once the first copy is processed
    the second is stale, its counters no longer match). Typed once (every integer argument
    int64; a wall event has b = -1) and inlined by LLVM (_jit.llvm_inlined)."""
    meta = store.meta
    if meta[STORED] >= store.ev.shape[0] or meta[QUEUED] >= store.ht.shape[0]:
        meta[FULL] = 1
        return
    _push_fixed(store, t, a, b, s, mx, mz, ca, cb, key)


@njit(cache=True, inline="always")
def _push_wall(store, t, a, ca, key):
    """The wall event of particle a at time t (b = -1) through :func:`_push_room`."""
    _push_room(store, t, np.int64(a), np.int64(-1), np.int64(0), np.int64(0), np.int64(0), ca, np.int64(0), key)


@llvm_inlined
def _rel(a, b, s, mx, mz, t, rows, box, offset0):
    """Relative position and velocity at time t of the image s of a and b shifted by (mx, mz)
    (rows: an _records.Rows, box: an _records.Box, offset0: the Lees-Edwards offset at t = 0).
    Typed once, the integers int64 (_jit.llvm_inlined)."""
    pos = rows.pos
    vel = rows.vel
    ha = t - rows.tref[a]
    hb = t - rows.tref[b]
    jump = box.jump
    rx = (pos[a, 0] + vel[a, 0] * ha + s * (offset0 + jump * t)) - (pos[b, 0] + vel[b, 0] * hb) - mx * box.lx
    ry = (pos[a, 1] + vel[a, 1] * ha + s * box.ly) - (pos[b, 1] + vel[b, 1] * hb)
    rz = (pos[a, 2] + vel[a, 2] * ha) - (pos[b, 2] + vel[b, 2] * hb) - mz * box.lz
    return (rx, ry, rz, (vel[a, 0] + s * jump) - vel[b, 0], vel[a, 1] - vel[b, 1],
            vel[a, 2] - vel[b, 2])


@njit(cache=True, inline="always")
def _pair_time_t(rw, d2):
    """_pair_time of a (rx, ry, rz, wx, wy, wz) tuple."""
    return _pair_time(rw[0], rw[1], rw[2], rw[3], rw[4], rw[5], d2)


@njit(cache=True, inline="always")
def _canonical(ids, a, b, s, mx, mz):
    """The same pair and image written with the smaller particle id first."""
    if ids[a] > ids[b]:
        return b, a, -s, -mx, -mz
    return a, b, s, mx, mz


@njit(cache=True, inline="always")
def _key(ids, a, b):
    """Order of events with equal times: by particle ids (walls: b < 0)."""
    return ids[a] * 4294967296 + (ids[b] + 2 if b >= 0 else 1)


@njit(cache=True, inline="always")
def _wrapk(k, n):
    """k mod n for k in [-n, 2n) without a division."""
    if k < 0:
        return k + n
    if k >= n:
        return k - n
    return k


@njit(cache=True, inline="always")
def _floor_div(x, inv_c):
    """Cell index floor(x / c), computed as floor(x * (1/c)) (the same map everywhere)."""
    return int(math.floor(x * inv_c))


@njit(cache=True, inline="always")
def _image(k, kj, n):
    """Periods m with kj + m n == k, for k and kj congruent mod n (no division when m == 0)."""
    if k == kj:
        return 0
    return (k - kj) // n
