"""The per-particle passes of the step loop, as sources: the kick (eq. 2.9 over dt), the
flight without pair collisions, and the end-of-step move.

Each is a loop over ``prange`` (of particles, or of blocks of rows, one per block of the
kick's scratch) in which every iteration writes only its own rows, and whose random numbers
depend only on (seed, particle, step): compiled serially (_serial) and with threads
(_parallel) they give the same bits, whatever the number of blocks. The records' arrays are
read into locals before the loop (parfors lose the writes made through a record's field).

Wall units.
"""
import numpy as np
from numba import prange

from .collisions import WALLS, _finish_xyz, _fly_alone
from .kicks import KICK_ROWS, _kick_rows


def _kick_pass_src(ids, pos, vel, kick, step):
    """The kick of step ``step`` (kick: an _records.Kick) of every particle, one block of
    rows per block of ``kick.words``."""
    knots = kick.knots; coef = kick.coef; lut = kick.lut; inv = kick.inv
    c_decay = kick.c_decay; c_noise = kick.c_noise; seed = kick.seed; words = kick.words
    n = pos.shape[0]
    nb = words.shape[0]
    for b in prange(nb):
        _kick_rows(np.int64(b * n // nb), np.int64((b + 1) * n // nb), ids, pos, vel, knots, coef, lut, inv, c_decay,
                   c_noise, seed, step, words[b])


def _free_pass_src(pos, vel, dt, box, e_wall, offset_end, wall_hits):
    """Flight over the step of particles that do not collide with each other (walls only),
    after the kick pass. A pass of its own rather than the kick's loop: every pass that
    inlines the kick costs seconds of a cold compile, and the step loop compiles this one
    even when particles collide (docs/performance.md, "Cold start")."""
    ylo = box.ylo; yhi = box.yhi; ybc = box.ybc
    for i in prange(pos.shape[0]):
        wall_hits[i] += _fly_alone(i, pos, vel, dt, ylo, yhi, ybc, e_wall)
        pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0] = _finish_xyz(pos[i, 0], pos[i, 1], pos[i, 2], vel[i, 0], box,
                                                                 offset_end)


def _finish_pass_src(ids, pos, vel, tref, win, dt, box, offset_end, kick_next, kick, step_next):
    """Move every particle from its last event time to the end of the step and map it into
    the box, counting its periodic wraps in x and z (``win.nw``) for the collision window;
    a particle that crosses a y boundary leaves its window for good (``win.outside``).
    With ``kick_next`` also apply the kick of step ``step_next``, KICK_ROWS rows behind
    the move (one block of rows per block of ``kick.words``)."""
    nw = win.nw; outside = win.outside
    knots = kick.knots; coef = kick.coef; lut = kick.lut; inv = kick.inv
    c_decay = kick.c_decay; c_noise = kick.c_noise; seed = kick.seed; words = kick.words
    lx = box.lx; lz = box.lz; ybc = box.ybc
    n = pos.shape[0]
    nb = words.shape[0]
    for b in prange(nb):
        hi = np.int64((b + 1) * n // nb)
        for c0 in range(np.int64(b * n // nb), hi, KICK_ROWS):
            c1 = min(c0 + KICK_ROWS, hi)
            for i in range(c0, c1):
                h = dt - tref[i]
                tref[i] = 0.0       # the flight of the next step starts at its beginning
                x = pos[i, 0] + vel[i, 0] * h
                y = pos[i, 1] + vel[i, 1] * h
                z = pos[i, 2] + vel[i, 2] * h
                xm, ym, zm, vxm = _finish_xyz(x, y, z, vel[i, 0], box, offset_end)
                pos[i, 0] = xm
                pos[i, 1] = ym
                pos[i, 2] = zm
                vel[i, 0] = vxm
                if ybc != WALLS and ym != y:
                    outside[i] = True
                if xm != x:
                    nw[i, 0] += int(np.rint((x - xm) / lx))
                if zm != z:
                    nw[i, 1] += int(np.rint((z - zm) / lz))
            if kick_next:
                _kick_rows(np.int64(c0), np.int64(c1), ids, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed,
                           step_next, words[b])
