"""Sampling kernels against slow, obvious NumPy twins; moments, pooling and fits against NumPy."""
import numpy as np
import pytest

from ffs.particles._kernels.sampling import _bin_moments, _core_histograms
from ffs.particles.run.sampling import BinnedMoments, CoreHistograms, linear_fit

PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def _snap(rng, n=500, ly=10.0):
    pos = rng.uniform(0, 1, (n, 3)) * [30.0, ly, 20.0]
    vel = rng.normal(size=(n, 3)) * [2.0, 0.5, 1.0] + [[3.0, 0.1, -0.2]]
    vel[:, 0] += 0.4 * pos[:, 1]
    return pos, vel


# ---------------------------------------------------------------- NumPy twins
def naive_bin_moments(pos, vel, lo, hi, shift):
    nb = shift.shape[0]
    counts, s1, s2 = np.zeros(nb, np.int64), np.zeros((nb, 4)), np.zeros((nb, 10))
    edges = np.linspace(lo, hi, nb + 1)
    for p in range(pos.shape[0]):
        y = pos[p, 1]
        if not lo <= y <= hi:
            continue
        b = min(int(np.searchsorted(edges, y, side="right")) - 1, nb - 1)
        w = vel[p] - shift[b]
        e = y - 0.5 * (edges[b] + edges[b + 1])
        counts[b] += 1
        s1[b] += [*w, e]
        s2[b] += [*(w[i] * w[j] for i, j in PAIRS), e * w[0], e * w[1], e * w[2], e * e]
    return counts, s1, s2


def naive_local_moments(y, v):
    """Covariance of the residuals of v about its least-squares line in y (one bin)."""
    A = np.column_stack([np.ones_like(y), y])
    r = v - A @ np.linalg.lstsq(A, v, rcond=None)[0]
    return r.T @ r / y.size


def naive_core_histograms(pos, vel, lo, hi, y_ref, a, b, edges):
    keep = (pos[:, 1] >= lo) & (pos[:, 1] <= hi)
    w = vel[keep] - (a + np.outer(pos[keep, 1] - y_ref, b))
    vals = [w[:, 0], w[:, 1], w[:, 2], np.hypot(w[:, 1], w[:, 2])]
    hist = np.array([np.histogram(v, bins=e)[0] for v, e in zip(vals, edges)])
    inside = [((v >= e[0]) & (v < e[-1])).sum() for v, e in zip(vals, edges)]
    return hist, np.array([v.size for v in vals]) - inside


def test_bin_moments_kernel_matches_twin():
    rng = np.random.default_rng(1)
    pos, vel = _snap(rng)
    pos[:3, 1] = [10.0, 0.0, -1e-9]  # the upper edge counts in the last bin; below lo is skipped
    pos[3, 1] = np.nan                # a non-finite y is skipped, never binned
    lo, hi, nb = 0.0, 10.0, 7
    shift = rng.normal(size=(nb, 3))
    counts, s1, s2 = np.zeros(nb, np.int64), np.zeros((nb, 4)), np.zeros((nb, 10))
    pos.flags.writeable = vel.flags.writeable = False      # as a State's (one compile)
    _bin_moments(pos, vel, lo, hi, shift, counts, s1, s2)
    c0, t1, t2 = naive_bin_moments(pos, vel, lo, hi, shift)
    np.testing.assert_array_equal(counts, c0)
    assert counts.sum() == pos.shape[0] - 2
    np.testing.assert_allclose(s1, t1, rtol=1e-12, atol=1e-12)  # summation order only
    np.testing.assert_allclose(s2, t2, rtol=1e-12, atol=1e-12)


def test_bin_moments_accepts_read_only_views():
    rng = np.random.default_rng(2)
    pos, vel = _snap(rng, 50)
    pos.flags.writeable = vel.flags.writeable = False
    bm = BinnedMoments(0.0, 10.0, 4)
    bm.add(pos, vel)
    assert bm.counts.sum() == 50


def test_core_histograms_kernel_matches_twin():
    rng = np.random.default_rng(3)
    pos, vel = _snap(rng, 2000)
    lo, hi, y_ref = 3.0, 7.0, 5.0
    a, b = np.array([5.0, 0.1, -0.2]), np.array([0.4, 0.0, 0.01])
    m = 13
    h_lo = np.array([-4.0, -1.0, -2.0, 0.0])
    h_hi = np.array([4.0, 1.0, 2.0, 2.0])  # narrow enough that some values fall outside
    hist, outside = np.zeros((4, m), np.int64), np.zeros(4, np.int64)
    pos.flags.writeable = vel.flags.writeable = False      # as a State's (one compile)
    _core_histograms(pos, vel, lo, hi, y_ref, a, b, h_lo, m / (h_hi - h_lo), hist, outside)
    edges = [np.linspace(h_lo[k], h_hi[k], m + 1) for k in range(4)]
    h0, o0 = naive_core_histograms(pos, vel, lo, hi, y_ref, a, b, edges)
    # bin index by multiplication vs np.histogram's search: they may differ only for a value
    # within round-off of an edge, which these random values do not hit
    np.testing.assert_array_equal(hist, h0)
    np.testing.assert_array_equal(outside, o0)
    assert outside.min() > 0


def test_binned_moments_against_numpy_per_bin():
    rng = np.random.default_rng(4)
    snaps = [_snap(rng, 400) for _ in range(5)]
    nb = 5
    bm = BinnedMoments(0.0, 10.0, nb, shift=np.column_stack([np.linspace(-3, 3, nb), np.ones(nb), np.zeros(nb)]))
    plain = BinnedMoments(0.0, 10.0, nb)
    for k, (p, v) in enumerate(snaps):
        bm.add(p, v)
        plain.add(p, v)
    pos = np.concatenate([s[0] for s in snaps])
    vel = np.concatenate([s[1] for s in snaps])
    b = np.minimum((pos[:, 1] / 2.0).astype(int), nb - 1)
    for i in range(nb):
        v, y = vel[b == i], pos[b == i, 1]
        cov = naive_local_moments(y, v)  # about the least-squares line in the bin
        np.testing.assert_allclose(bm.mean()[i], v.mean(0), rtol=1e-12)
        np.testing.assert_allclose(bm.mean_y()[i], y.mean(), rtol=1e-12)
        np.testing.assert_allclose(bm.moments()[i], [cov[p, q] for p, q in PAIRS], rtol=1e-10, atol=1e-12)
    # the shift only conditions the sums: same moments without it
    np.testing.assert_allclose(plain.moments(), bm.moments(), rtol=1e-10, atol=1e-12)
    # pooled: count-weighted average of the per-bin moments
    n = bm.counts
    np.testing.assert_allclose(bm.pooled_moments(), (bm.moments() * n[:, None]).sum(0) / n.sum(), rtol=1e-12)
    np.testing.assert_allclose(bm.pooled_mean(), vel.mean(0), rtol=1e-12)
    # slope: weighted least squares of the bin means against the bins' mean y
    slope = np.polyfit(bm.mean_y(), bm.mean()[:, 0], 1, w=np.sqrt(n))[0]
    assert bm.slope(0) == pytest.approx(slope, rel=1e-10)


def test_local_mean_removes_a_linear_profile_inside_bins():
    # v_x = 2 y + noise of variance 0.25: the moment about the local mean is the noise variance,
    # for any bin width (the bin-mean form would add 4 h^2 / 12); 1e5 samples give it to ~0.5 %
    rng = np.random.default_rng(7)
    n = 100_000
    pos = np.column_stack([np.zeros(n), rng.uniform(0, 10, n), np.zeros(n)])
    vel = np.column_stack([2 * pos[:, 1] + 0.5 * rng.normal(size=n), np.zeros(n), np.zeros(n)])
    bm = BinnedMoments(0.0, 10.0, 2)
    bm.add(pos, vel)
    assert bm.pooled_moments()[0] == pytest.approx(0.25, rel=0.02)
    assert bm.slope(0) == pytest.approx(2.0, rel=1e-3)


def test_blocks_add_up_to_the_total():
    rng = np.random.default_rng(5)
    bm, one = BinnedMoments(0.0, 10.0, 3, blocks=4), BinnedMoments(0.0, 10.0, 3)
    for k in range(8):
        p, v = _snap(rng, 100)
        bm.add(p, v, block=k // 2)
        one.add(p, v)
    np.testing.assert_array_equal(bm.counts, one.counts)
    np.testing.assert_allclose(bm.moments(), one.moments(), rtol=1e-12)
    assert bm.pooled_moments(per_block=True).shape == (4, 6)
    with pytest.raises(ValueError, match="block"):
        bm.add(p, v, block=4)


def test_linear_fit_recovers_a_line_and_ignores_empty_bins():
    x = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    a, b, x0 = linear_fit(x, 2.0 + 0.5 * x, np.array([1, 2, 0, 1, 3]))
    assert b == pytest.approx(0.5, rel=1e-14) and a == pytest.approx(2.0 + 0.5 * x0, rel=1e-14)
    with pytest.raises(ValueError, match="two non-empty bins"):
        linear_fit(x, x, np.array([0, 0, 3, 0, 0]))


def test_core_histograms_pdf_of_a_gaussian():
    # 2e5 unit normals: each bin's count is binomial; the pdf matches the normal density
    # within 4 standard errors per bin
    rng = np.random.default_rng(6)
    n = 200_000
    pos = np.column_stack([np.zeros(n), rng.uniform(0, 1, n), np.zeros(n)])
    vel = rng.normal(size=(n, 3))
    h = CoreHistograms(0.0, 1.0, np.zeros(3), np.zeros(3), 0.5, np.ones(3), 5.0, 40)
    h.add(pos, vel)
    e = h.edges(0)
    c = 0.5 * (e[1:] + e[:-1])
    width = e[1] - e[0]
    exact = np.exp(-c ** 2 / 2) / np.sqrt(2 * np.pi)
    se = np.sqrt(exact * width * (1 - exact * width) / n) / width
    assert np.all(np.abs(h.pdf(0) - exact) < 4 * se + 1e-3 * exact)
    assert h.samples == n
    # w_r = sqrt(w_y^2 + w_z^2) of unit normals is Rayleigh: density r exp(-r^2/2)
    er = h.edges(3)
    cr = 0.5 * (er[1:] + er[:-1])
    ray = cr * np.exp(-cr ** 2 / 2)
    wr = er[1] - er[0]
    se_r = np.sqrt(ray * wr / n) / wr
    assert np.all(np.abs(h.pdf(3) - ray) < 4 * se_r + 0.02 * ray)  # + midpoint-rule bias of a bin


def test_bad_snapshot_shapes():
    bm = BinnedMoments(0.0, 1.0, 2)
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        bm.add(np.zeros((4, 2)), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="lo < hi"):
        BinnedMoments(1.0, 1.0, 2)
