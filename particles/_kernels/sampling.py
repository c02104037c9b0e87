"""Numba kernels of the sampling: per-bin velocity moments and core velocity histograms.

Private; the wrappers in ffs.particles.run.sampling validate and convert the arrays. Both
kernels only add to the accumulators they are given (one pass over the particles).
Wall units throughout.
"""
import numpy as np
from numba import njit


@njit(cache=True)
def _bin_moments(pos, vel, lo, hi, shift, counts, s1, s2):
    """Add one snapshot to per-bin sums over uniform bins of y in [lo, hi].

    pos, vel : (N, 3) positions and velocities.
    shift : (B, 3) per-bin reference velocity c_b subtracted before summing (keeps the
        sums of squares well conditioned; the moments do not depend on it).
    counts : (B,) int64 += particles in bin b.
    s1 : (B, 4) += sums of (w_x, w_y, w_z, eta) with w = v - c_b and eta = y - y_b the
        offset from the bin centre y_b.
    s2 : (B, 10) += sums of w_x^2, w_y^2, w_z^2, w_x w_y, w_x w_z, w_y w_z, eta w_x,
        eta w_y, eta w_z, eta^2.
    Particles with y outside [lo, hi] (or not finite) are skipped; y = hi goes to the last bin.
    """
    nb = counts.shape[0]
    h = (hi - lo) / nb
    inv = nb / (hi - lo)
    for p in range(pos.shape[0]):
        y = pos[p, 1]
        if not (y >= lo and y <= hi):
            continue
        b = int((y - lo) * inv)
        if b >= nb:
            b = nb - 1
        e = y - (lo + (b + 0.5) * h)
        wx = vel[p, 0] - shift[b, 0]
        wy = vel[p, 1] - shift[b, 1]
        wz = vel[p, 2] - shift[b, 2]
        counts[b] += 1
        s1[b, 0] += wx
        s1[b, 1] += wy
        s1[b, 2] += wz
        s1[b, 3] += e
        s2[b, 0] += wx * wx
        s2[b, 1] += wy * wy
        s2[b, 2] += wz * wz
        s2[b, 3] += wx * wy
        s2[b, 4] += wx * wz
        s2[b, 5] += wy * wz
        s2[b, 6] += e * wx
        s2[b, 7] += e * wy
        s2[b, 8] += e * wz
        s2[b, 9] += e * e


@njit(cache=True)
def _core_histograms(pos, vel, lo, hi, y_ref, ref_a, ref_b, h_lo, h_inv, hist, outside):
    """Add one snapshot to the core histograms of the fluctuation w = v - (ref_a + ref_b (y - y_ref)).

    Only particles with y in [lo, hi] count. Row k of hist (4, M) int64 is the histogram of
    w_x, w_y, w_z and w_r = sqrt(w_y^2 + w_z^2), over bins of width 1/h_inv[k] starting at
    h_lo[k]; a value outside the M bins adds one to outside[k] instead.
    """
    m = hist.shape[1]
    w = np.empty(4)
    for p in range(pos.shape[0]):
        y = pos[p, 1]
        if not (y >= lo and y <= hi):
            continue
        dy = y - y_ref
        w[0] = vel[p, 0] - (ref_a[0] + ref_b[0] * dy)
        w[1] = vel[p, 1] - (ref_a[1] + ref_b[1] * dy)
        w[2] = vel[p, 2] - (ref_a[2] + ref_b[2] * dy)
        w[3] = np.sqrt(w[1] * w[1] + w[2] * w[2])
        for k in range(4):
            x = (w[k] - h_lo[k]) * h_inv[k]
            if x >= 0.0 and x < m:
                hist[k, int(x)] += 1
            else:
                outside[k] += 1
