"""The velocity kick of one time step: drag toward U(y) plus the fluctuating force.

Between collisions eq. (2.9) holds: dv/dt = -(v - U(y) e_x)/tau_v + F, with
<F_i(t) F_j(t')> = 2 D_ij(y) delta(t - t') (eq. 2.6). Over a step h with U and D frozen
at the particle's start-of-step position both schemes read

    v <- U e_x + c_decay (v - U e_x) + c_noise L zeta,     L L^T = D(y), zeta ~ N(0, I),

"euler" (eq. 2.10 with the force of eq. 2.11): c_decay = 1 - h/tau_v, c_noise = sqrt(2 h);
"exact" (Ornstein-Uhlenbeck step): c_decay = exp(-h/tau_v),
c_noise = sqrt(tau_v (1 - exp(-2 h/tau_v))), so that the added covariance is
tau_v D (1 - exp(-2h/tau_v)) = theory.ou_step_covariance(h, tau_v, D).

L is the lower Cholesky factor of the full symmetric 3x3 D. Eq. (2.11) is this factor
for D_xz = D_yz = 0 (its F_y reads sqrt(2 D_yy/dt) (D_xy zeta_1/sqrt(D_xx D_yy)
+ zeta_2 sqrt(1 - D_xy^2/(D_xx D_yy)))). Pivots <= 1e-12 max(D_ii) give a zero column,
so positive semi-definite D (D_xx = 0, or D_yy = D_zz = 0) never produces NaN.

Wall units; index 0 = x, 1 = y, 2 = z.
"""
import math

import numpy as np
from numba import njit, prange

from .flowkernel import _eval_flow
from .jit import no_refcount
from .rng import STREAM_KICK, STREAM_VELOCITY, _gauss3, _word_pair, _zig_candidate, _zig_redo


@njit(cache=True, inline="always")
def _chol3_psd(dxx, dyy, dzz, dxy, dxz, dyz):
    """Lower factor (l00, l10, l11, l20, l21, l22) of a PSD 3x3 matrix; zero pivots -> zero column."""
    tol = 1e-12 * max(dxx, dyy, dzz, 0.0)
    l00 = l10 = l11 = l20 = l21 = l22 = 0.0
    if dxx > tol:
        l00 = math.sqrt(dxx)
        l10 = dxy / l00
        l20 = dxz / l00
    p = dyy - l10 * l10
    if p > tol:
        l11 = math.sqrt(p)
        l21 = (dyz - l20 * l10) / l11
    p = dzz - l20 * l20 - l21 * l21
    if p > tol:
        l22 = math.sqrt(p)
    return l00, l10, l11, l20, l21, l22


KICK_ROWS = 64
"""Rows kicked together (:func:`_kick_rows`): their Philox words first, in a loop that LLVM
vectorises across rows, then the rest row by row."""


@njit(cache=True, inline="always")
def _kick_row(i, rid, p0, p1, p2, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step):
    """Apply the step's kick to row i in place, given the primary words p0, p1, p2 of its
    three normals (_rng._gauss3 for the key (seed, rid, step, STREAM_KICK)); rid is the
    particle's index in the State (rows may be reordered in space)."""
    z0, r0 = _zig_candidate(p0)
    z1, r1 = _zig_candidate(p1)
    z2, r2 = _zig_candidate(p2)
    if r0 | r1 | r2:
        z0, z1, z2, _ = _zig_redo(seed, rid, step, np.int64(STREAM_KICK), p0, p1, p2, p0, z0, z1, z2, 0.0,
                                  np.int64(3))
    u, dxx, dyy, dzz, dxy, dxz, dyz = _eval_flow(knots, coef, lut, inv, pos[i, 1])
    l00, l10, l11, l20, l21, l22 = _chol3_psd(dxx, dyy, dzz, dxy, dxz, dyz)
    vel[i, 0] = u + c_decay * (vel[i, 0] - u) + c_noise * (l00 * z0)
    vel[i, 1] = c_decay * vel[i, 1] + c_noise * (l10 * z0 + l11 * z1)
    vel[i, 2] = c_decay * vel[i, 2] + c_noise * (l20 * z0 + l21 * z1 + l22 * z2)


@njit(cache=True, _nrt=False, forceinline=False)
def _kick_rows(lo, hi, ids, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step, words):
    """The kick of step ``step`` of rows lo..hi-1 in place, KICK_ROWS rows at a time, with
    ``words`` ((3, >= KICK_ROWS) uint64, a block of kick_words) as scratch for their Philox
    words; the normals of row i are _rng._gauss3(seed, ids[i], step, STREAM_KICK), bit for bit.

    One kernel, called per block of rows by the kick and end-of-step passes and the bare
    loop and never inlined: its code is compiled once (docs/performance.md, "Cold start").
    Computing the words of 64 rows first makes the kick cheaper than drawing each row's
    normals in turn (benchmarks/bench_rng.py; docs/performance.md, "Random numbers and the kick")."""
    for c0 in range(lo, hi, KICK_ROWS):
        m = min(KICK_ROWS, hi - c0)
        for j in range(m):
            rid = ids[c0 + j]
            a, b = _word_pair(seed, rid, step, STREAM_KICK, 0)
            c, _ = _word_pair(seed, rid, step, STREAM_KICK, 1)
            words[0, j] = a; words[1, j] = b; words[2, j] = c
        for j in range(m):
            _kick_row(c0 + j, ids[c0 + j], words[0, j], words[1, j], words[2, j], pos, vel, knots, coef, lut,
                      inv, c_decay, c_noise, seed, step)


def kick_words(threads):
    """Scratch of :func:`_kick_rows` for a pass over ``threads`` blocks of rows (one each),
    each row padded by a cache line so that no two threads write to the same one."""
    return np.empty((threads, 3, KICK_ROWS + 8), dtype=np.uint64)


@njit(cache=True)
def _initial_velocities(pos, knots, coef, lut, inv, sq_tau, seed):
    """Velocities of the rows ``pos`` drawn from the local Gaussian of eqs. (2.7)-(2.8),
    N(U(y) e_x, tau_v D(y)): U + sqrt(tau_v) L z (sq_tau = sqrt(tau_v), L L^T = D(y)), with
    z = _rng._gauss3(seed, i, 0, STREAM_VELOCITY), the first three of _rng._gauss4."""
    n = pos.shape[0]
    vel = np.empty((n, 3))
    for i in range(n):
        u, dxx, dyy, dzz, dxy, dxz, dyz = _eval_flow(knots, coef, lut, inv, pos[i, 1])
        l00, l10, l11, l20, l21, l22 = _chol3_psd(dxx, dyy, dzz, dxy, dxz, dyz)
        z0, z1, z2 = _gauss3(seed, np.int64(i), np.int64(0), np.int64(STREAM_VELOCITY))
        vel[i, 0] = u + sq_tau * l00 * z0
        vel[i, 1] = sq_tau * (l10 * z0 + l11 * z1)
        vel[i, 2] = sq_tau * (l20 * z0 + l21 * z1 + l22 * z2)
    return vel


def scheme_constants(scheme, dt, tau_v):
    """(c_decay, c_noise) of the kick for ``scheme`` in {"exact", "euler"}."""
    if scheme == "exact":
        a = math.exp(-dt / tau_v)
        return a, math.sqrt(tau_v * -math.expm1(-2.0 * dt / tau_v))
    if scheme == "euler":
        return 1.0 - dt / tau_v, math.sqrt(2.0 * dt)
    raise ValueError(f"scheme must be 'exact' or 'euler', got {scheme!r}")


def _kick_steps_src(pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step0, nsteps, ids, words):
    """Bare loop of kicks only (positions frozen), of the rows ``ids`` = 0..N-1 over the
    blocks of ``words`` (kick_words), as the kick pass does: the benchmark's reference
    throughput."""
    n = pos.shape[0]
    nb = words.shape[0]
    for s in range(nsteps):
        for b in prange(nb):
            _kick_rows(np.int64(b * n // nb), np.int64((b + 1) * n // nb), ids, pos, vel, knots, coef, lut, inv,
                       c_decay, c_noise, seed, np.int64(step0 + s), words[b])


# compiled as the engine's kick passes are (_serial, _parallel), so that the benchmark
# compares like with like
_kick_steps_serial = no_refcount(_kick_steps_src)
_kick_steps_parallel = no_refcount(_kick_steps_src, parallel=True)
