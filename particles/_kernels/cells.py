"""Cell lattices: random non-overlapping placement, smallest centre distance, and the
per-step lattice of swept boxes used by the collision search (docs/particles.md).

Memory is O(N): the number of cells is capped at a fixed multiple of N, so very dilute
systems get cells larger than the step needs rather than a lattice mostly empty.

Wall units; index 0 = x, 1 = y, 2 = z.
"""
import math

import numpy as np
from numba import njit

from .records import LEES_EDWARDS, WALLS
from .rng import STREAM_POSITION, _philox4x32, _uniform

MAX_CELLS_PER_PARTICLE = 4


@njit(cache=True)
def _grid_dims(L0, L1, L2, c0, c1, c2, max_cells, min0, min2):
    """Cells per axis: side >= (c0, c1, c2) and at most ``max_cells`` cells in all; the cells
    grow by one factor on every axis, except that axes 0 and 2 keep at least ``min0`` and
    ``min2`` cells where their sides allow it (a dilute box, whose cell cap would otherwise
    leave one cell across a periodic axis that holds several)."""
    lo0 = max(1, min(min0, int(math.floor(L0 / c0))))
    lo2 = max(1, min(min2, int(math.floor(L2 / c2))))
    f = 1.0
    for _ in range(10000):
        n0 = max(lo0, int(math.floor(L0 / (c0 * f))))
        n1 = max(1, int(math.floor(L1 / (c1 * f))))
        n2 = max(lo2, int(math.floor(L2 / (c2 * f))))
        if n0 * n1 * n2 <= max_cells:
            return n0, n1, n2
        f *= max(1.01, 0.999 * (n0 * n1 * n2 / max_cells) ** (1.0 / 3.0))
    return 1, 1, 1


@njit(cache=True, inline="always")
def _offsets(n, periodic):
    """First offset and count of neighbour offsets along an axis with n cells."""
    if periodic and n < 3:
        return 0, n
    return -1, 3


@njit(cache=True)
def _place_random(n, lx, ly, lz, diameter, ybc, seed, max_attempts):
    """Random sequential addition of n spheres; returns (pos, number placed).

    x in [0, lx), z in [0, lz); y in [d/2, ly - d/2] for walls (ybc == WALLS), else [0, ly)
    periodic. Uniform trial points from Philox stream 2 keyed on (particle, attempt).
    """
    d2 = diameter * diameter
    periodic_y = ybc != WALLS
    y0 = 0.0 if periodic_y else 0.5 * diameter
    yspan = ly if periodic_y else ly - diameter
    nx, ny, nz = _grid_dims(lx, ly, lz, diameter, diameter, diameter, max(8, 2 * n), np.int64(1), np.int64(1))
    cx = lx / nx
    cy = ly / ny
    cz = lz / nz
    head = -np.ones(nx * ny * nz, dtype=np.int64)
    nxt = -np.ones(max(n, 1), dtype=np.int64)
    pos = np.zeros((n, 3))
    s = np.uint64(seed)
    ox, kx = _offsets(nx, True)
    oy, ky = _offsets(ny, periodic_y)
    oz, kz = _offsets(nz, True)
    for i in range(n):
        placed = False
        for att in range(max_attempts):
            w0, w1, w2, _ = _philox4x32(np.uint64(i), np.uint64(att), np.uint64(0),
                                        np.uint64(STREAM_POSITION), s & np.uint64(0xFFFFFFFF),
                                        s >> np.uint64(32))
            x = lx * _uniform(w0)
            y = y0 + yspan * _uniform(w1)
            z = lz * _uniform(w2)
            x = min(x, np.nextafter(lx, 0.0))
            z = min(z, np.nextafter(lz, 0.0))
            if periodic_y:
                y = min(y, np.nextafter(ly, 0.0))
            ix = min(int(x / cx), nx - 1)
            iy = min(int(y / cy), ny - 1)
            iz = min(int(z / cz), nz - 1)
            ok = True
            for a in range(kx):
                jx = (ix + ox + a) % nx
                for b in range(ky):
                    jy = iy + oy + b
                    if periodic_y:
                        jy = jy % ny
                    elif jy < 0 or jy >= ny:
                        continue
                    for c in range(kz):
                        jz = (iz + oz + c) % nz
                        j = head[(jx * ny + jy) * nz + jz]
                        while j >= 0:
                            dx = x - pos[j, 0]
                            dx -= lx * np.rint(dx / lx)
                            dy = y - pos[j, 1]
                            if periodic_y:
                                dy -= ly * np.rint(dy / ly)
                            dz = z - pos[j, 2]
                            dz -= lz * np.rint(dz / lz)
                            if dx * dx + dy * dy + dz * dz < d2:
                                ok = False
                                break
                            j = nxt[j]
                        if not ok:
                            break
                    if not ok:
                        break
                if not ok:
                    break
            if ok:
                pos[i, 0] = x; pos[i, 1] = y; pos[i, 2] = z
                cell = (ix * ny + iy) * nz + iz
                nxt[i] = head[cell]
                head[cell] = i
                placed = True
                break
        if not placed:
            return pos, i
    return pos, n


@njit(cache=True, inline="always")
def _image_dist2(pos, i, j, lx, ly, lz, ybc, offset):
    """Smallest squared distance between i and the images of j (x, z periodic; y per ybc)."""
    best = np.inf
    smin = 0 if ybc == WALLS else -1
    smax = 0 if ybc == WALLS else 1
    for sy in range(smin, smax + 1):
        dy = pos[i, 1] - (pos[j, 1] + sy * ly)
        dx = pos[i, 0] - (pos[j, 0] + sy * offset)
        dx -= lx * np.rint(dx / lx)
        dz = pos[i, 2] - pos[j, 2]
        dz -= lz * np.rint(dz / lz)
        r2 = dx * dx + dy * dy + dz * dz
        if r2 < best:
            best = r2
    return best


@njit(cache=True)
def _min_dist_brute(pos, lx, ly, lz, ybc, offset):
    """Smallest centre distance over all pairs and images, O(N^2) (small N or huge cells)."""
    n = pos.shape[0]
    best = np.inf
    for i in range(n):
        for j in range(i + 1, n):
            r2 = _image_dist2(pos, i, j, lx, ly, lz, ybc, offset)
            if r2 < best:
                best = r2
    return math.sqrt(best)


@njit(cache=True)
def _min_dist_cells(pos, lx, ly, lz, ybc, offset, c):
    """Smallest centre distance among pairs in neighbouring cells of side >= c.

    Exact whenever the returned value is <= c (every closer pair shares a neighbourhood).
    Returns inf when the lattice has fewer than 3 cells along a periodic axis.
    """
    n = pos.shape[0]
    nx, ny, nz = _grid_dims(lx, ly, lz, c, c, c, max(27, 4 * n), np.int64(1), np.int64(1))
    if nx < 3 or nz < 3 or (ybc != WALLS and ny < 3):
        return np.inf
    cx = lx / nx; cy = ly / ny; cz = lz / nz
    head = -np.ones(nx * ny * nz, dtype=np.int64)
    nxt = -np.ones(n, dtype=np.int64)
    cell = np.empty((n, 3), dtype=np.int64)
    for i in range(n):
        ix = min(max(int(pos[i, 0] / cx), 0), nx - 1)
        iy = min(max(int(pos[i, 1] / cy), 0), ny - 1)
        iz = min(max(int(pos[i, 2] / cz), 0), nz - 1)
        cell[i, 0] = ix; cell[i, 1] = iy; cell[i, 2] = iz
        k = (ix * ny + iy) * nz + iz
        nxt[i] = head[k]
        head[k] = i
    best = np.inf
    shift = int(round(offset / cx))  # LE: the image row above is shifted by about this many cells
    for i in range(n):
        ix = cell[i, 0]; iy = cell[i, 1]; iz = cell[i, 2]
        for b in range(-1, 2):
            jy = iy + b
            extra = 0
            if jy < 0 or jy >= ny:
                if ybc == WALLS:
                    continue
                if ybc == LEES_EDWARDS:
                    extra = 1  # widen the x search across the sheared boundary
                jy = jy % ny
            for a in range(-1 - extra, 2 + extra):
                for cc in range(-1, 2):
                    jx = ix + a
                    if extra:
                        jx += shift if b < 0 else -shift
                    k = ((jx % nx) * ny + jy) * nz + (iz + cc) % nz
                    j = head[k]
                    while j >= 0:
                        if j > i:
                            r2 = _image_dist2(pos, i, j, lx, ly, lz, ybc, offset)
                            if r2 < best:
                                best = r2
                        j = nxt[j]
    return math.sqrt(best)
