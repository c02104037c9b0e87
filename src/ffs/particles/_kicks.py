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

from ._flowkernel import _eval_flow
from ._jit import no_refcount
from ._rng import STREAM_KICK, _gauss3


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


@njit(cache=True, inline="always")
def _kick_one(i, rid, pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step):
    """Apply the step's kick to row i in place; random numbers keyed on (seed, rid, step),
    rid being the particle's index in the State (rows may be reordered in space).

    Inlined into numba's IR of its three callers (the kick and end-of-step passes and the
    bare loop): compiled once and inlined by LLVM instead (_jit.llvm_inlined), it saves 3 s
    of a cold compile, but the bare loop took 2-3 % longer in one measurement and the
    steady state of run 13 4-5 % in another (docs/performance.md, "Cold start")."""
    u, dxx, dyy, dzz, dxy, dxz, dyz = _eval_flow(knots, coef, lut, inv, pos[i, 1])
    l00, l10, l11, l20, l21, l22 = _chol3_psd(dxx, dyy, dzz, dxy, dxz, dyz)
    z0, z1, z2 = _gauss3(seed, rid, step, STREAM_KICK)
    vel[i, 0] = u + c_decay * (vel[i, 0] - u) + c_noise * (l00 * z0)
    vel[i, 1] = c_decay * vel[i, 1] + c_noise * (l10 * z0 + l11 * z1)
    vel[i, 2] = c_decay * vel[i, 2] + c_noise * (l20 * z0 + l21 * z1 + l22 * z2)


def scheme_constants(scheme, dt, tau_v):
    """(c_decay, c_noise) of the kick for ``scheme`` in {"exact", "euler"}."""
    if scheme == "exact":
        a = math.exp(-dt / tau_v)
        return a, math.sqrt(tau_v * -math.expm1(-2.0 * dt / tau_v))
    if scheme == "euler":
        return 1.0 - dt / tau_v, math.sqrt(2.0 * dt)
    raise ValueError(f"scheme must be 'exact' or 'euler', got {scheme!r}")


def _kick_steps_src(pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed, step0, nsteps):
    """Bare loop of kicks only (positions frozen): the benchmark's reference throughput."""
    n = pos.shape[0]
    for s in range(nsteps):
        for i in prange(n):
            _kick_one(np.int64(i), np.int64(i), pos, vel, knots, coef, lut, inv, c_decay, c_noise, seed,
                      np.int64(step0 + s))


# compiled as the engine's kick passes are (_serial, _parallel), so that the benchmark
# compares like with like
_kick_steps_serial = no_refcount(_kick_steps_src)
_kick_steps_parallel = no_refcount(_kick_steps_src, parallel=True)
