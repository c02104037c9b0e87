"""Slow, obvious NumPy/Python twins of the engine's numba kernels (for tests only).

Each function does the same job as a kernel with the plainest possible algorithm:
Python integers for Philox, np.searchsorted for the tables, brute force over all pairs
and all periodic images for the next collision.
"""
import math

import numpy as np

M0, M1 = 0xD2511F53, 0xCD9E8D57
W0, W1 = 0x9E3779B9, 0xBB67AE85
MASK = 0xFFFFFFFF


def philox4x32_10(ctr, key):
    """Philox4x32-10 of Salmon et al. (2011) with Python integers."""
    c = [int(x) for x in ctr]
    k = [int(x) for x in key]
    for r in range(10):
        if r:
            k = [(k[0] + W0) & MASK, (k[1] + W1) & MASK]
        p0 = M0 * c[0]
        p1 = M1 * c[2]
        c = [((p1 >> 32) ^ c[1] ^ k[0]) & MASK, p1 & MASK, ((p0 >> 32) ^ c[3] ^ k[1]) & MASK, p0 & MASK]
    return c


def ziggurat_tables(r=3.6541528853610088):
    """The 256-layer ziggurat of Marsaglia & Tsang (2000), built from its definition.

    Edges 0 = x_0 < ... < x_255 = r with equal areas v: the base is [0, r] x [0, f(r)] plus
    the tail of f(x) = exp(-x^2/2) past r; layer i >= 1 is [0, x_i] x [f(x_i), f(x_{i-1})].
    Returns (ki, wi, fi) as lists: Python ints and floats.
    """
    f = lambda x: math.exp(-x * x / 2)      # noqa: E731
    v = r * f(r) + math.sqrt(math.pi / 2) * math.erfc(r / math.sqrt(2))
    x = {255: r}
    for i in range(255, 1, -1):           # f(x_{i-1}) = f(x_i) + v / x_i
        x[i - 1] = math.sqrt(-2 * math.log(f(x[i]) + v / x[i]))
    x[0] = 0.0
    q = v / f(r)                          # base rectangle of area v and height f(r)
    ki = [int(r / q * 2 ** 52), 0] + [int(x[i - 1] / x[i] * 2 ** 52) for i in range(2, 256)]
    wi = [q / 2 ** 52] + [x[i] / 2 ** 52 for i in range(1, 256)]
    fi = [1.0] + [f(x[i]) for i in range(1, 256)]
    return ki, wi, fi


def gauss_words(seed, index, step, stream, k):
    """The 64-bit words normal k = 0..3 may consume, in order (a generator).

    Philox block m has counter (index, step lo, step hi, stream + 256 m); a word is
    w_even | w_odd << 32. The primary word of normal k is word k of blocks 0, 1; after
    that, the two words of blocks 2 + k + 4 j, j = 0, 1, ...
    """
    def block(m):
        w = philox4x32_10([index & MASK, step & MASK, step >> 32, (stream + 256 * m) & MASK],
                          [seed & MASK, seed >> 32])
        return [w[0] | (w[1] << 32), w[2] | (w[3] << 32)]
    yield block(k // 2)[k % 2]
    j = 0
    while True:
        yield from block(2 + k + 4 * j)
        j += 1


def ziggurat(words, tables, r=3.6541528853610088, max_attempts=64, max_tail=128):
    """One standard normal from an iterator of 64-bit words, the loop of numpy's
    random_standard_normal written out; returns (z, path) with path the branches taken
    ("fast", "wedge-accept", "wedge-reject", "tail-accept", "tail-reject")."""
    ki, wi, fi = tables
    u53 = lambda w: (w >> 11) * 2.0 ** -53     # noqa: E731
    path = []
    x = 0.0
    for _ in range(max_attempts):
        w = next(words)
        idx = w & 0xFF
        sign = (w >> 8) & 1
        rabs = (w >> 9) & (2 ** 52 - 1)
        x = float(rabs) * float(wi[idx])
        if sign:
            x = -x
        if rabs < int(ki[idx]):
            path.append("fast")
            return x, path
        if idx == 0:
            for _ in range(max_tail):
                xx = -(1.0 / r) * math.log1p(-u53(next(words)))
                yy = -math.log1p(-u53(next(words)))
                if yy + yy > xx * xx:
                    path.append("tail-accept")
                    break
                path.append("tail-reject")
            return (-(r + xx) if (rabs >> 8) & 1 else r + xx), path
        if (float(fi[idx - 1]) - float(fi[idx])) * u53(next(words)) + float(fi[idx]) < math.exp(-0.5 * x * x):
            path.append("wedge-accept")
            return x, path
        path.append("wedge-reject")
    return x, path


def gauss4(seed, index, step, stream, tables=None):
    """Four ziggurat normals keyed as ffs.particles._kernels.rng's _gauss4 (tables: theirs by default)."""
    if tables is None:
        from ffs.particles._kernels.rng import _ZIG_FI, _ZIG_KI, _ZIG_WI
        tables = (_ZIG_KI, _ZIG_WI, _ZIG_FI)
    return [ziggurat(gauss_words(seed, index, step, stream, k), tables)[0] for k in range(4)]

def eval_flow(knots, coef, y):
    """(M, 7) table values: searchsorted for the interval, the power sum written out."""
    y = np.atleast_1d(y)
    i = np.clip(np.searchsorted(knots, y, side="right") - 1, 0, len(knots) - 2)
    s = y - knots[i]
    return np.array([[sum(coef[ii, c, k] * ss ** k for k in range(4)) for c in range(7)]
                                for ii, ss in zip(i, s)])


def psd_factor(D):
    """A factor L with L L^T = D for PSD D, from the eigen-decomposition (no Cholesky)."""
    w, V = np.linalg.eigh(D)
    return V * np.sqrt(np.clip(w, 0.0, None))


def psd_lower_factor(D, rtol=1e-12):
    """The lower-triangular L with L L^T = D for symmetric PSD D, zero pivots -> zero columns.

    Outer-product Cholesky: column j is S[:, j] / sqrt(S[j, j]) of the Schur complement S
    left by columns 0..j-1, which is then updated by S -= l l^T; a pivot S[j, j] <=
    rtol * max(D_ii) (a zero up to round-off) leaves column j zero and S unchanged. This
    is the convention of the engine (docs/particles.md, notes on eq. 2.11), so the same zeta
    gives the same force for singular D too (D_xx = 0 of fig. 21, D_yy = D_zz = 0 of
    section 5).
    """
    S = np.array(D, dtype=float)
    n = S.shape[0]
    tol = rtol * max(float(np.max(np.diag(S))), 0.0)
    L = np.zeros((n, n))
    for j in range(n):
        if S[j, j] > tol:
            L[j:, j] = S[j:, j] / math.sqrt(S[j, j])
            S[j:, j:] -= np.outer(L[j:, j], L[j:, j])
    return L


def kick(pos, vel, knots, coef, c_decay, c_noise, seed, step):
    """The step's kick with explicit matrices: v <- U + c_decay (v - U) + c_noise L zeta.

    L is any factor of D; the lower-triangular one with zero columns at zero pivots
    (:func:`psd_lower_factor`, the engine's convention) is used so that the same zeta gives
    the same velocity for any symmetric PSD D, singular ones included.
    """
    out = vel.copy()
    vals = eval_flow(knots, coef, pos[:, 1])
    for i in range(len(pos)):
        u, dxx, dyy, dzz, dxy, dxz, dyz = vals[i]
        D = np.array([[dxx, dxy, dxz], [dxy, dyy, dyz], [dxz, dyz, dzz]])
        L = psd_lower_factor(D)
        z = np.array(gauss4(seed, i, step, 0)[:3])
        U = np.array([u, 0.0, 0.0])
        out[i] = U + c_decay * (vel[i] - U) + c_noise * (L @ z)
    return out


def _contact_time(r, w, d):
    b = r @ w
    if b >= 0:
        return math.inf
    a = w @ w
    c = r @ r - d * d
    if c <= 0:
        return 0.0          # touching (or overlapping by round-off) and approaching
    disc = b * b - a * c
    if disc < 0:
        return math.inf
    return (-b - math.sqrt(disc)) / a


def _contact_times(r, w, d):
    """Vectorised _contact_time over rows of r and w."""
    b = np.einsum("ij,ij->i", r, w)
    a = np.einsum("ij,ij->i", w, w)
    c = np.einsum("ij,ij->i", r, r) - d * d
    disc = b * b - a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-b - np.sqrt(disc)) / a
    t = np.where(c <= 0, 0.0, t)
    return np.where((b < 0) & (disc >= 0), t, np.inf)


def flight(pos, vel, dt, box, d, y_boundary="walls", shear_rate=0.0, offset0=0.0,
           restitution=1.0, wall_restitution=1.0):
    """Brute-force event-driven flight over dt: next event = minimum over all pairs,
    all images (x, z in -1..1; y in -1..1 with the Lees-Edwards shift) and walls.

    Returns (pos, vel, pair collisions, wall collisions) with positions mapped back
    into the box as the engine does.
    """
    lx, ly, lz = box
    pos = pos.astype(float).copy()
    vel = vel.astype(float).copy()
    n = len(pos)
    jump = shear_rate * ly
    ys = [0] if y_boundary == "walls" else [-1, 0, 1]
    t = 0.0
    npp = nw = 0
    ia, ib = np.triu_indices(n, 1)
    images = np.array([(s, mx, mz) for s in ys for mx in (-2, -1, 0, 1, 2) for mz in (-1, 0, 1)])
    while True:
        best = (dt - t, None)
        if y_boundary == "walls":
            with np.errstate(divide="ignore"):
                tw = np.where(vel[:, 1] < 0, (d / 2 - pos[:, 1]) / vel[:, 1],
                              np.where(vel[:, 1] > 0, (ly - d / 2 - pos[:, 1]) / vel[:, 1], np.inf))
            tw = np.maximum(tw, 0.0)
            a = int(np.argmin(tw))
            if tw[a] < best[0]:
                best = (tw[a], ("wall", a))
        for s, mx, mz in images:
            # every pair (a < b) with the image (s, mx, mz) of a relative to b
            r = pos[ia] - pos[ib] + np.array([s * (offset0 + jump * t) - mx * lx, s * ly, -mz * lz])
            w = vel[ia] - vel[ib] + np.array([s * jump, 0.0, 0.0])
            tc = _contact_times(r, w, d)
            k = int(np.argmin(tc))
            if tc[k] < best[0]:
                best = (tc[k], ("pair", ia[k], ib[k], s, mx, mz))
        h, ev = best
        pos += vel * h
        t += h
        if ev is None:
            break
        if ev[0] == "wall":
            a = ev[1]
            pos[a, 1] = d / 2 if vel[a, 1] < 0 else ly - d / 2
            vel[a, 1] *= -wall_restitution
            nw += 1
        else:
            _, a, b, s, mx, mz = ev
            r = pos[a] + np.array([s * (offset0 + jump * t) - mx * lx, s * ly, -mz * lz]) - pos[b]
            w = vel[a] + np.array([s * jump, 0, 0]) - vel[b]
            nvec = r / np.linalg.norm(r)
            dv = 0.5 * (1 + restitution) * (w @ nvec) * nvec
            vel[a] -= dv
            vel[b] += dv
            npp += 1
    # maps back into the box
    offset_end = offset0 + jump * dt
    for i in range(n):
        if y_boundary != "walls":
            if pos[i, 1] >= ly:
                pos[i] += [-offset_end, -ly, 0]
                vel[i, 0] -= jump
            elif pos[i, 1] < 0:
                pos[i] += [offset_end, ly, 0]
                vel[i, 0] += jump
        else:
            pos[i, 1] = min(max(pos[i, 1], d / 2), ly - d / 2)
    pos[:, 0] %= lx
    pos[:, 2] %= lz
    return pos, vel, npp, nw


def min_distance(pos, box, y_boundary="walls", offset=0.0):
    """Smallest centre distance over all pairs and all images, by brute force."""
    lx, ly, lz = box
    ys = [0] if y_boundary == "walls" else [-1, 0, 1]
    best = math.inf
    for a in range(len(pos)):
        for b in range(a + 1, len(pos)):
            for s in ys:
                for mx in (-2, -1, 0, 1, 2):
                    for mz in (-1, 0, 1):
                        r = pos[a] - pos[b] + [s * offset - mx * lx, s * ly, -mz * lz]
                        best = min(best, float(np.linalg.norm(r)))
    return best
