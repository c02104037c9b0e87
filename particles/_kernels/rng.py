"""Counter-based random numbers: Philox4x32-10 (Salmon et al. 2011, Random123) in numba,
and ziggurat normals.

Every random number of the simulator is a pure function of (seed, particle index, step,
stream), so results do not depend on the number of threads, on the order in which
particles are processed, or on where a run was stopped and resumed.

Layout: key = (seed mod 2**32, seed // 2**32); counter = (particle, step mod 2**32,
step // 2**32, stream + 256 m) for block m = 0, 1, ...; one Philox call gives four 32-bit
words. Uniforms for the initial positions are (w + 1/2) 2**-32, strictly inside (0, 1).

Streams in use: 0 the per-step kick of eqs. (2.10)/(2.11) or the exact OU step,
1 initial velocities, 2 initial positions.

Ziggurat normals (`_gauss4`, `_gauss3`, `_gauss_block`, `_gauss3_rows`): the 256-layer
ziggurat of Marsaglia & Tsang (2000) in the 64-bit form of numpy's random_standard_normal.

* Words. Philox block m = 0, 1, ... has counter (particle, step mod 2**32, step // 2**32,
  stream + 256 m) and the key above, so block 0 is the plain counter; streams must be
  in 0..255. A 64-bit word is w_even | w_odd << 32 of a block. The primary word of normal
  k = 0..3 is word k of blocks 0 and 1; if it is rejected, normal k draws its further words
  only from its own blocks 2 + k + 4 j, j = 0, 1, ..., so no normal depends on another's
  rejection and `_gauss3` is the first three of `_gauss4` bit for bit.
* Method. From a word r: layer i = r & 0xff, sign = bit 8, rabs = the next 52 bits,
  x = rabs wi[i]; accept at once if rabs < ki[i] (probability 0.9933 in all). Layer 0
  beyond r = 3.6541528853610088: exponential tail method (Marsaglia 1964),
  x = -ln(1 - U1)/r, y = -ln(1 - U2) until 2 y > x^2, then +-(r + x), the sign from
  bit 8 of rabs. Layers 1..255: accept x if fi[i] + (fi[i-1] - fi[i]) U < exp(-x^2/2),
  else start again with a fresh word. Uniforms U = (w >> 11) 2**-53 in [0, 1 - 2**-53].
* Tables (`ziggurat_tables`): built at import, with v = r f(r) + sqrt(pi/2) erfc(r/sqrt 2)
  the equal area of every layer (f(x) = exp(-x^2/2)); the recursion closes to 1e-15. They
  are frozen module arrays that numba compiles in as constants.
* Exactness: the accepted points are uniform under f, so the output is exactly N(0, 1) up
  to the 52-bit resolution of rabs within a layer (a lattice of spacing x_i 2**-52) and
  table round-off (1e-16 relative). Since U <= 1 - 2**-53 the largest possible |z| is
  r + 53 ln(2)/r = 13.7 (a normal exceeds it with probability 1e-42).
* Bounds: at most 64 outer attempts (each rejects with probability 0.0067: all fail with
  probability 6e-140) and 128 tail attempts (each rejects with probability 0.062: 5e-155);
  then the last candidate is returned, so there is no infinite loop and never a NaN.
"""
import math

import numpy as np
from numba import njit

_M0 = np.uint64(0xD2511F53)
_M1 = np.uint64(0xCD9E8D57)
_W0 = np.uint64(0x9E3779B9)
_W1 = np.uint64(0xBB67AE85)
_MASK = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)

STREAM_KICK = 0
STREAM_VELOCITY = 1
STREAM_POSITION = 2


@njit(cache=True, inline="always")
def _philox4x32(c0, c1, c2, c3, k0, k1):
    """Philox4x32 with 10 rounds; all arguments uint64 holding 32-bit values. Inlined into
    numba's IR: compiled once and inlined by LLVM (_jit.llvm_inlined), the bare kick loop
    was slower (benchmarks/ab_steady.py)."""
    c0 = np.uint64(c0); c1 = np.uint64(c1); c2 = np.uint64(c2); c3 = np.uint64(c3)
    k0 = np.uint64(k0); k1 = np.uint64(k1)
    for r in range(10):
        if r > 0:
            k0 = (k0 + _W0) & _MASK
            k1 = (k1 + _W1) & _MASK
        p0 = _M0 * c0
        p1 = _M1 * c2
        n0 = ((p1 >> _S32) ^ c1 ^ k0) & _MASK
        n1 = p1 & _MASK
        n2 = ((p0 >> _S32) ^ c3 ^ k1) & _MASK
        n3 = p0 & _MASK
        c0 = n0; c1 = n1; c2 = n2; c3 = n3
    return c0, c1, c2, c3


@njit(cache=True, inline="always")
def _uniform(w):
    """A 32-bit word to a uniform deviate in the open interval (0, 1) (initial positions)."""
    return (np.float64(w) + 0.5) * 2.3283064365386963e-10


@njit(cache=True)
def _philox_block(counters, key):
    """Philox4x32-10 of each row of ``counters`` (M, 4) uint64 with ``key`` (2,): (M, 4) uint64."""
    out = np.empty_like(counters)
    for i in range(counters.shape[0]):
        a, b, c, d = _philox4x32(counters[i, 0], counters[i, 1], counters[i, 2], counters[i, 3],
                                 key[0], key[1])
        out[i, 0] = a; out[i, 1] = b; out[i, 2] = c; out[i, 3] = d
    return out


# ---------------------------------------------------------------------------------------
# Ziggurat normals (Marsaglia & Tsang 2000, 256 layers, the 64-bit form of numpy's
# random_standard_normal)
# ---------------------------------------------------------------------------------------

ZIGGURAT_R = 3.6541528853610088
"""Right edge r of the base layer: x_255 in the construction of :func:`ziggurat_tables`."""

ZIGGURAT_V_PUBLISHED = 4.92867323399e-3
"""Layer area v as printed by Marsaglia & Tsang (2000) for 256 layers (12 digits)."""

ZIGGURAT_MAX_ATTEMPTS = 64
"""Bound on the ziggurat's outer attempts (primary word included) for one normal."""

ZIGGURAT_MAX_TAIL_ATTEMPTS = 128
"""Bound on the attempts of the exponential tail method for one normal."""

_ZIG_INV_R = 1.0 / ZIGGURAT_R
_ZIG_M = 4503599627370496.0            # 2**52, the resolution of rabs
_U53 = 1.1102230246251565e-16          # 2**-53
_B8 = np.uint64(8)
_B9 = np.uint64(9)
_B11 = np.uint64(11)
_FF = np.uint64(0xFF)
_ONE = np.uint64(1)
_M52 = np.uint64(0xFFFFFFFFFFFFF)      # 2**52 - 1
_BLOCK_STRIDE = np.uint64(256)         # counter word 3 of block m is stream + 256 m


def ziggurat_layer_area(r):
    """Area v of each of the 256 ziggurat layers for the base-layer edge ``r``.

    The base layer is the rectangle [0, r] x [0, f(r)] plus the tail of f(x) =
    exp(-x^2/2) beyond r, so v = r f(r) + sqrt(pi/2) erfc(r/sqrt(2)).
    """
    return r * math.exp(-0.5 * r * r) + math.sqrt(0.5 * math.pi) * math.erfc(r / math.sqrt(2.0))


def ziggurat_tables(r=ZIGGURAT_R, v=None):
    """The tables (ki, wi, fi) of the 256-layer ziggurat and the closure error.

    Parameters
    ----------
    r : float
        Right edge of the base layer (x_255).
    v : float, optional
        Area of every layer; by default :func:`ziggurat_layer_area` of ``r``,
        4.928673233974658e-3 (Marsaglia & Tsang print 4.92867323399e-3, 1.5e-14 higher,
        with which the recursion closes only to 5e-12 instead of 1e-15).

    Returns
    -------
    ki : (256,) uint64
        Acceptance thresholds on the 52-bit integer rabs: ki[i] = floor(2^52 x_{i-1}/x_i)
        for i >= 2, ki[1] = 0 (the top layer has no inner rectangle), ki[0] =
        floor(2^52 r/q) with q = v/f(r) the width of a rectangle of area v and height f(r).
    wi : (256,) float64
        Scale from rabs to x: wi[i] = x_i/2^52, wi[0] = q/2^52.
    fi : (256,) float64
        f(x_i) = exp(-x_i^2/2), fi[0] = 1 (the top of the top layer, x_0 = 0).
    closure : float
        x_1 (1 - f(x_1)) - v: the area of the top layer minus v. Zero for an exact r, v.

    Notes
    -----
    Edges 0 = x_0 < x_1 < ... < x_255 = r, with f(x_{i-1}) = f(x_i) + v/x_i (each
    rectangle [0, x_i] x [f(x_i), f(x_{i-1})] has area v), i.e. the downward recursion
    x_{i-1} = sqrt(-2 ln(v/x_i + f(x_i))), i = 255, ..., 2. The top layer then must have
    area v as well; ``closure`` measures by how much it misses.
    """
    if v is None:
        v = ziggurat_layer_area(r)
    f = lambda x: math.exp(-0.5 * x * x)      # noqa: E731 - the unnormalised density
    x = [0.0] * 256
    x[255] = r
    for i in range(255, 1, -1):
        x[i - 1] = math.sqrt(-2.0 * math.log(v / x[i] + f(x[i])))
    q = v / f(r)
    ki = np.zeros(256, dtype=np.uint64)
    ki[0] = int(r / q * _ZIG_M)
    for i in range(2, 256):
        ki[i] = int(x[i - 1] / x[i] * _ZIG_M)
    wi = np.array(x) / _ZIG_M
    wi[0] = q / _ZIG_M
    fi = np.array([f(xi) for xi in x])
    fi[0] = 1.0
    return ki, wi, fi, x[1] * (1.0 - f(x[1])) - v


ZIGGURAT_V = ziggurat_layer_area(ZIGGURAT_R)
_ZIG_KI, _ZIG_WI, _ZIG_FI, ZIGGURAT_CLOSURE = ziggurat_tables(ZIGGURAT_R, ZIGGURAT_V)
if not (abs(ZIGGURAT_V - ZIGGURAT_V_PUBLISHED) < 2e-14 and abs(ZIGGURAT_CLOSURE) < 1e-12 * ZIGGURAT_V):
    raise RuntimeError("ziggurat tables: the layer recursion does not close")   # pragma: no cover
for _t in (_ZIG_KI, _ZIG_WI, _ZIG_FI):
    _t.flags.writeable = False     # frozen: numba compiles them in as constants


@njit(cache=True, inline="always")
def _word_pair(seed, index, step, stream, m):
    """The two 64-bit words (w0 | w1 << 32, w2 | w3 << 32) of Philox block ``m``."""
    s = np.uint64(seed)
    st = np.uint64(step)
    c3 = (np.uint64(stream) + _BLOCK_STRIDE * np.uint64(m)) & _MASK
    w0, w1, w2, w3 = _philox4x32(np.uint64(index) & _MASK, st & _MASK, st >> _S32, c3,
                                 s & _MASK, s >> _S32)
    return w0 | (w1 << _S32), w2 | (w3 << _S32)


@njit(cache=True, forceinline=False)
def _extra_word(seed, index, step, stream, k, n):
    """Word n = 0, 1, ... after the primary one of normal k: block 2 + k + 4 (n // 2). Out of
    line, on the ziggurat's slow path: inlined, its Philox was typed and lowered at each of
    its four call sites in :func:`_zig_rejected`."""
    a, b = _word_pair(seed, index, step, stream, 2 + k + 4 * (n // 2))
    return a if n % 2 == 0 else b


@njit(cache=True, inline="always")
def _u53(w):
    """A 64-bit word to a uniform deviate in [0, 1 - 2^-53] (its top 53 bits)."""
    return np.float64(np.int64(w >> _B11)) * _U53


@njit(cache=True, forceinline=False)      # out of line, whoever calls it (_jit.py)
def _zig_rejected(seed, index, step, stream, k, w):
    """Normal k after its primary word ``w`` failed the fast test: the rest of the ziggurat.

    Layer 0 beyond r: exponential tail method (Marsaglia 1964) with 1 - U. Layers
    1..255: the wedge test against exp(-x^2/2); on rejection a fresh word. Bounded at
    ZIGGURAT_MAX_ATTEMPTS outer and ZIGGURAT_MAX_TAIL_ATTEMPTS tail attempts (then the last
    candidate is returned: finite, and reached with probability < 1e-139).
    """
    n = np.int64(0)     # not a literal 0: that would type a second _extra_word
    x = 0.0
    for attempt in range(ZIGGURAT_MAX_ATTEMPTS):
        if attempt > 0:
            w = _extra_word(seed, index, step, stream, k, n)
            n += 1
        idx = w & _FF
        rabs = (w >> _B9) & _M52
        x = np.float64(np.int64(rabs)) * _ZIG_WI[idx]
        if (w >> _B8) & _ONE:
            x = -x
        if rabs < _ZIG_KI[idx]:
            return x
        if idx == 0:
            neg = ((rabs >> _B8) & _ONE) != 0
            for _ in range(ZIGGURAT_MAX_TAIL_ATTEMPTS):
                xx = -_ZIG_INV_R * math.log1p(-_u53(_extra_word(seed, index, step, stream, k, n)))
                yy = -math.log1p(-_u53(_extra_word(seed, index, step, stream, k, n + 1)))
                n += 2
                if yy + yy > xx * xx:
                    break
            return -(ZIGGURAT_R + xx) if neg else ZIGGURAT_R + xx
        u = _u53(_extra_word(seed, index, step, stream, k, n))
        n += 1
        if (_ZIG_FI[idx - 1] - _ZIG_FI[idx]) * u + _ZIG_FI[idx] < math.exp(-0.5 * x * x):
            return x
    return x


@njit(cache=True, inline="always")
def _zig_candidate(w):
    """The fast test of the ziggurat on word ``w``: (x, rejected); x is the normal unless
    ``rejected`` (probability 0.0067)."""
    idx = w & _FF
    rabs = (w >> _B9) & _M52
    x = np.float64(np.int64(rabs)) * _ZIG_WI[idx]
    return (-x if (w >> _B8) & _ONE else x), rabs >= _ZIG_KI[idx]


@njit(cache=True, forceinline=False)
def _zig_redo(seed, index, step, stream, p0, p1, p2, p3, z0, z1, z2, z3, n):
    """Replace those of the first ``n`` normals z_k whose primary word p_k failed the fast
    test by the rest of the ziggurat (:func:`_zig_rejected`); out of the hot path. One call
    site in a loop, not one per normal: LLVM inlines the callee at each call site, and four
    copies cost four compiles (benchmarks/cold_start.py)."""
    for k in range(n):
        p = p0 if k == 0 else (p1 if k == 1 else (p2 if k == 2 else p3))
        if _zig_candidate(p)[1]:
            z = _zig_rejected(seed, index, step, stream, k, p)
            if k == 0:
                z0 = z
            elif k == 1:
                z1 = z
            elif k == 2:
                z2 = z
            else:
                z3 = z
    return z0, z1, z2, z3


@njit(cache=True, inline="always")
def _gauss4(seed, index, step, stream):
    """Four independent N(0, 1) deviates for (seed, particle index, step, stream) by the
    ziggurat; normal k = 0..3 uses word k of Philox blocks 0 and 1 (and, if rejected,
    only its own blocks 2 + k + 4 j). Stream must be in 0..255."""
    p0, p1 = _word_pair(seed, index, step, stream, 0)
    p2, p3 = _word_pair(seed, index, step, stream, 1)
    z0, r0 = _zig_candidate(p0)
    z1, r1 = _zig_candidate(p1)
    z2, r2 = _zig_candidate(p2)
    z3, r3 = _zig_candidate(p3)
    if r0 | r1 | r2 | r3:
        return _zig_redo(seed, index, step, np.int64(stream), p0, p1, p2, p3, z0, z1, z2, z3, np.int64(4))
    return z0, z1, z2, z3


@njit(cache=True, inline="always")
def _gauss3(seed, index, step, stream):
    """The first three of :func:`_gauss4`, bit for bit (the fourth is never computed)."""
    p0, p1 = _word_pair(seed, index, step, stream, 0)
    p2, p3 = _word_pair(seed, index, step, stream, 1)
    z0, r0 = _zig_candidate(p0)
    z1, r1 = _zig_candidate(p1)
    z2, r2 = _zig_candidate(p2)
    if r0 | r1 | r2:
        z0, z1, z2, _ = _zig_redo(seed, index, step, np.int64(stream), p0, p1, p2, p3, z0, z1, z2, 0.0, np.int64(3))
    return z0, z1, z2


@njit(cache=True)
def _gauss_block(seed, indices, step, stream):
    """(M, 4) ziggurat normals :func:`_gauss4` for the particle ``indices`` at ``step``."""
    out = np.empty((indices.shape[0], 4))
    for i in range(indices.shape[0]):
        a, b, c, d = _gauss4(seed, indices[i], step, stream)
        out[i, 0] = a; out[i, 1] = b; out[i, 2] = c; out[i, 3] = d
    return out


_ROWS_CHUNK = 64


@njit(cache=True)
def _gauss3_rows(seed, ids, step, stream, out):
    """out[j, :3] = :func:`_gauss3` (seed, ids[j], step, stream) for every row j, bit for bit.

    The Philox blocks of 64 rows at a time are computed first in a branch-free loop, which
    LLVM vectorises across rows (SIMD 32x32 -> 64-bit multiplies); the ziggurat then runs
    row by row. Faster per row than a loop of :func:`_gauss3` calls, whose cost is dominated
    by the two scalar Philox blocks (measured by benchmarks/bench_rng.py).
    """
    words = np.empty((3, _ROWS_CHUNK), dtype=np.uint64)
    n = ids.shape[0]
    for i0 in range(0, n, _ROWS_CHUNK):
        m = min(_ROWS_CHUNK, n - i0)
        for j in range(m):
            a, b = _word_pair(seed, ids[i0 + j], step, stream, 0)
            c, _ = _word_pair(seed, ids[i0 + j], step, stream, 1)
            words[0, j] = a; words[1, j] = b; words[2, j] = c
        for j in range(m):
            p0 = words[0, j]; p1 = words[1, j]; p2 = words[2, j]
            z0, r0 = _zig_candidate(p0)
            z1, r1 = _zig_candidate(p1)
            z2, r2 = _zig_candidate(p2)
            if r0 | r1 | r2:
                z0, z1, z2, _ = _zig_redo(seed, ids[i0 + j], step, np.int64(stream), p0, p1, p2, p0,
                                          z0, z1, z2, 0.0, np.int64(3))
            out[i0 + j, 0] = z0; out[i0 + j, 1] = z1; out[i0 + j, 2] = z2
