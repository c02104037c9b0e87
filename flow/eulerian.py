"""Velocity-space diffusion D_ij(y) from fluid velocity signals: eqs. (2.4) and (3.1).

Given the fluid velocity at fixed wall-normal positions (an Eulerian frame, as in section 3),
:func:`diffusion_from_signals` subtracts the mean, computes the time correlation

    R_ij(t) = <u'_i(t0 + t) u'_j(t0)>      (averaged over t0, ensembles and homogeneous axes)

by FFT with the unbiased normalisation (the lag-k sum divided by the number of products in
it), integrates it with the trapezoid rule from 0 to ``cutoff`` (the paper uses 600 wall
units) and returns

    D_ij(y) = (1 / tau_v^2) * (1/2) int_0^cutoff [R_ij(t) + R_ji(t)] dt.

Symmetrisation: R_ji(t) = R_ij(-t), so the symmetric part is (1/2) int_{-cutoff}^{cutoff}
R_ij dt, half the zero-frequency cross-spectrum; the antisymmetric part of int_0 R_ij dt
cancels in D_ij d^2 f / dv_i dv_j, so the Fokker-Planck equation (2.3) sees only the
symmetric part. The unsymmetrised integral is returned too (``integral``).

Normalisation: eq. (3.1) writes D_ij as <u_i u_j>(0) times the integral of R_ij(t) /
<u_i u_j>(0). That is the same number wherever <u_i u_j>(0) != 0 but undefined where it
vanishes (at a wall, or for a cross-correlation that is zero at zero lag but not at other
lags), so D is computed from the un-normalised correlation; the integral times
``Theta_ij = int R_ij / R_ij(0)`` are reported where R_ij(0) != 0 and are NaN elsewhere
(``integral_time_defined`` says where).

Estimation error: subtracting the sample mean biases R by about -Var(mean) at every lag,
i.e. the integral by about -2 cutoff Theta / T_total relative (T_total the record length),
so records should be much longer than the cutoff. Pass a list of independent ensembles to
get an error bar (``D_standard_error``, the spread of per-ensemble estimates / sqrt(M)).
Homogeneous axes add samples, but correlated ones: they tighten the estimate without
giving an error bar.

Wall units (time nu/u*^2, velocity u*). Components in the last axis, x, y, z.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.fft import irfft, next_fast_len, rfft

__all__ = ["EulerianDiffusion", "diffusion_from_signals"]

_CHUNK_VALUES = 1 << 22   # complex values per FFT chunk (64 MiB at complex128)


def _readonly(a):
    if a is None:
        return None
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, slots=True)
class EulerianDiffusion:
    """D_ij(y) from Eulerian correlations, with what it was computed from.

    Attributes
    ----------
    D : ndarray (n_y, c, c)
        Symmetrised (1/tau_v^2) int_0^cutoff R_ij dt; eqs. (2.4), (3.1).
    integral : ndarray (n_y, c, c)
        int_0^cutoff R_ij(t) dt, not symmetrised, not divided by tau_v^2.
    integral_time : ndarray (n_y, c, c)
        integral / R_ij(0); NaN where R_ij(0) == 0 (see ``integral_time_defined``).
    integral_time_defined : ndarray of bool (n_y, c, c)
    lags : ndarray (n_lags,)
        Times t = k dt of the correlation samples, k = 0 .. n_lags - 1.
    correlation : ndarray (n_lags, n_y, c, c)
        R_ij(t_k) = <u'_i(t0 + t_k) u'_j(t0)>.
    mean : ndarray (n_y, c)
        The mean that was subtracted (pooled over times, homogeneous axes and ensembles).
    covariance : ndarray (n_y, c, c)
        R_ij(0) = <u'_i u'_j>.
    D_ensembles : ndarray (M, n_y, c, c) or None
        D of each ensemble, about the pooled mean (when a list of M >= 2 ensembles was given).
    D_standard_error : ndarray (n_y, c, c) or None
        std(D_ensembles, ddof=1) / sqrt(M).
    tau_v, dt, cutoff : float
    """

    D: np.ndarray
    integral: np.ndarray
    integral_time: np.ndarray
    integral_time_defined: np.ndarray
    lags: np.ndarray
    correlation: np.ndarray
    mean: np.ndarray
    covariance: np.ndarray
    D_ensembles: np.ndarray | None
    D_standard_error: np.ndarray | None
    tau_v: float
    dt: float
    cutoff: float


def _scalar(x, name):
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number, got {x!r}")
    x = float(x)
    if not math.isfinite(x) or x <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {x!r}")
    return x


def _as_ensembles(u):
    items = list(u) if isinstance(u, (list, tuple)) else [u]
    if not items:
        raise ValueError("u must be an array or a non-empty list of arrays")
    out = []
    for e, a in enumerate(items):
        where = "u" if len(items) == 1 and not isinstance(u, (list, tuple)) else f"u[{e}]"
        a = np.asarray(a, dtype=np.float64)
        if a.ndim < 3:
            raise ValueError(f"{where} must have shape (n_times, n_y, [homogeneous axes...,] n_components), "
                             f"got shape {a.shape}")
        if a.shape[-1] < 1:
            raise ValueError(f"{where} has no velocity components (last axis of length 0)")
        if a.shape[0] < 2:
            raise ValueError(f"{where} must have at least two times, got {a.shape[0]}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{where} must be finite")
        if out and a.shape[1:] != out[0].shape[1:]:
            raise ValueError(f"{where} has shape {a.shape}; every ensemble must share the shape after the time "
                             f"axis, {out[0].shape[1:]}")
        out.append(a)
    return out


def _lagged_sums(x, n_lags):
    """S[k, y, i, j] = sum_{s, h} x[s + k, y, h, i] x[s, y, h, j] for k < n_lags, by FFT.

    ``x`` has shape (n, n_y, H, c). Zero padding to L >= n + n_lags removes the wrap-around.
    """
    n, n_y, H, c = x.shape
    L = next_fast_len(n + n_lags, real=True)
    S = np.zeros((n_lags, n_y, c, c))
    per_h = (L // 2 + 1) * c
    step = max(1, _CHUNK_VALUES // per_h)
    for iy in range(n_y):
        acc = np.zeros((L // 2 + 1, c, c), dtype=np.complex128)
        for h0 in range(0, H, step):
            F = rfft(x[:, iy, h0:h0 + step, :], n=L, axis=0)          # (L/2+1, h, c)
            acc += np.einsum("fhi,fhj->fij", F, F.conj())
        S[:, iy] = irfft(acc, n=L, axis=0)[:n_lags]
    return S


def _trapezoid_to_cutoff(R, dt, n_full, frac):
    """int_0^{(n_full + frac) dt} R dt: trapezoid on the samples, linear in the last part-interval."""
    I = dt * (0.5 * R[0] + R[1:n_full].sum(axis=0) + 0.5 * R[n_full]) if n_full > 0 else np.zeros_like(R[0])
    if frac > 0:
        r_end = R[n_full] + frac * (R[n_full + 1] - R[n_full])
        I = I + 0.5 * frac * dt * (R[n_full] + r_end)
    return I


def diffusion_from_signals(u, dt, tau_v, cutoff=600.0):
    """D_ij(y) of eq. (3.1) from fluid velocity time series at fixed wall-normal positions.

    Parameters
    ----------
    u : array_like or list of array_like
        Fluid velocity, shape (n_times, n_y, [homogeneous axes...,] n_components): time first,
        the wall-normal positions second, any homogeneous directions (x, z points of a DNS
        plane, for instance) next, the velocity components (x, y, z) last. A list is a set of
        independent ensembles (lengths may differ; the other axes must agree).
    dt : float
        Sampling interval (wall units of time).
    tau_v : float
        Particle relaxation time; D = (symmetrised integral) / tau_v^2.
    cutoff : float, optional
        Upper limit of the time integral, 600 by default as in the paper (section 3). Must not
        exceed the shortest record, (n_times - 1) dt.

    Returns
    -------
    EulerianDiffusion

    Notes
    -----
    See the module docstring for the symmetrisation, the normalisation of eq. (3.1) and the
    bias of the mean-subtracted estimate.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal((20000, 1, 3))          # white noise, unit variance
    >>> res = diffusion_from_signals(u, dt=1.0, tau_v=1.0, cutoff=10.0)
    >>> res.D.shape
    (1, 3, 3)
    """
    dt = _scalar(dt, "dt")
    tau_v = _scalar(tau_v, "tau_v")
    cutoff = _scalar(cutoff, "cutoff")
    ens = _as_ensembles(u)
    n_min = min(a.shape[0] for a in ens)
    steps = cutoff / dt
    n_full = int(math.floor(steps + 1e-9))
    frac = steps - n_full if steps - n_full > 1e-9 else 0.0
    n_lags = n_full + (2 if frac > 0 else 1)
    if n_lags > n_min:
        raise ValueError(f"cutoff = {cutoff} needs {n_lags} lags of dt = {dt}, but the shortest record has only "
                         f"{n_min} times ((n_times - 1) dt = {(n_min - 1) * dt}); shorten cutoff or give longer "
                         f"records")
    shape = ens[0].shape
    n_y, c = shape[1], shape[-1]
    H = int(np.prod(shape[2:-1], dtype=np.int64))
    total = sum(a.shape[0] for a in ens) * H
    mean = sum(a.reshape(a.shape[0], n_y, H, c).sum(axis=(0, 2)) for a in ens) / total
    sums, counts = [], []
    for a in ens:
        x = a.reshape(a.shape[0], n_y, H, c) - mean[None, :, None, :]
        sums.append(_lagged_sums(x, n_lags))
        counts.append(H * (a.shape[0] - np.arange(n_lags, dtype=np.float64)))
    R = sum(sums) / sum(counts)[:, None, None, None]
    integral = _trapezoid_to_cutoff(R, dt, n_full, frac)
    D = 0.5 * (integral + np.swapaxes(integral, -1, -2)) / tau_v ** 2
    R0 = R[0]
    defined = R0 != 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.where(defined, integral / np.where(defined, R0, 1.0), np.nan)
    D_ens = se = None
    if len(ens) >= 2:
        per = []
        for S, n in zip(sums, counts):
            I_e = _trapezoid_to_cutoff(S / n[:, None, None, None], dt, n_full, frac)
            per.append(0.5 * (I_e + np.swapaxes(I_e, -1, -2)) / tau_v ** 2)
        D_ens = np.stack(per)
        se = D_ens.std(axis=0, ddof=1) / math.sqrt(len(per))
    return EulerianDiffusion(
        D=_readonly(D), integral=_readonly(integral), integral_time=_readonly(theta),
        integral_time_defined=_readonly(defined), lags=_readonly(dt * np.arange(n_lags)),
        correlation=_readonly(R), mean=_readonly(mean), covariance=_readonly(R0.copy()),
        D_ensembles=_readonly(D_ens), D_standard_error=_readonly(se),
        tau_v=tau_v, dt=dt, cutoff=cutoff,
    )
