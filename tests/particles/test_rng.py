"""Philox4x32-10 and the ziggurat normals of ffs.particles._kernels.rng."""
import ctypes
import math
import threading

import numpy as np
import pytest
from numba import njit
from scipy import integrate, stats

from ffs.particles._kernels import rng
from ffs.particles._kernels.rng import _gauss_block, _philox_block

import naive

# Random123 kat_vectors, the three "philox4x32 10" lines: counter, key -> output
KAT = [
    ([0, 0, 0, 0], [0, 0], [0x6627E8D5, 0xE169C58D, 0xBC57AC4C, 0x9B00DBD8]),
    ([0xFFFFFFFF] * 4, [0xFFFFFFFF] * 2, [0x408F276D, 0x41C83B0E, 0xA20BC7C6, 0x6D5451FD]),
    ([0x243F6A88, 0x85A308D3, 0x13198A2E, 0x03707344], [0xA4093822, 0x299F31D0],
     [0xD16CFE09, 0x94FDCCEB, 0x5001E420, 0x24126EA1]),
]


@pytest.mark.parametrize("ctr, key, expected", KAT)
def test_philox_known_answers(ctr, key, expected):
    out = _philox_block(np.array([ctr], dtype=np.uint64), np.array(key, dtype=np.uint64))
    assert [int(x) for x in out[0]] == expected
    assert naive.philox4x32_10(ctr, key) == expected


def test_philox_matches_python_twin_on_random_counters():
    rng = np.random.default_rng(0)
    ctr = rng.integers(0, 2 ** 32, size=(50, 4), dtype=np.uint64)
    key = rng.integers(0, 2 ** 32, size=2, dtype=np.uint64)
    out = _philox_block(ctr, key)
    for c, o in zip(ctr, out):
        assert naive.philox4x32_10(c, key) == [int(x) for x in o]


def test_counter_keys_give_different_streams():
    idx = np.arange(4, dtype=np.int64)
    a = _gauss_block(1, idx, 0, 0)
    assert not np.array_equal(a, _gauss_block(2, idx, 0, 0))   # seed
    assert not np.array_equal(a, _gauss_block(1, idx, 1, 0))   # step
    assert not np.array_equal(a, _gauss_block(1, idx, 0, 1))   # stream
    np.testing.assert_array_equal(a, _gauss_block(1, idx, 0, 0))  # pure function


# ---------------------------------------------------------------------------------------
# Ziggurat normals (_gauss4, _gauss3, _gauss_block, _gauss3_rows)
# ---------------------------------------------------------------------------------------

MASK32 = 0xFFFFFFFF
R = rng.ZIGGURAT_R
SEED_BIG, STEP_BIG = 2 ** 40 + 12345, 2 ** 33 + 7

# numpy/random/src/distributions/ziggurat_constants.h (ki_double, wi_double, fi_double):
# a few entries of numpy's 256-layer tables, built independently of ours
NUMPY_KI = {0: 0x000EF33D8025EF6A, 2: 0x000C08BE98FBC6A8, 3: 0x000DA354FABD8142,
            255: 0x000F1A5A4B331C4A}
NUMPY_WI = {0: 8.68362706080130616677e-16, 1: 4.77933017572773682428e-17,
            255: 8.11384933765648418565e-16}
NUMPY_FI = {1: 9.77101701267671596263e-01, 254: 2.60907274610215926189e-03,
            255: 1.26028593049859797236e-03}


@njit(cache=True)
def _gauss3_loop(seed, indices, step, stream):
    out = np.empty((indices.shape[0], 3))
    for i in range(indices.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = rng._gauss3(seed, indices[i], step, stream)
    return out


def _primary_words(seed, idx, step, stream):
    """(M, 4) primary words of normals 0..3, from the tested Philox block kernel."""
    idx = np.asarray(idx, dtype=np.uint64)
    key = np.array([seed & MASK32, seed >> 32], dtype=np.uint64)
    words = []
    for m in (0, 1):
        ctr = np.zeros((len(idx), 4), dtype=np.uint64)
        ctr[:, 0] = idx & np.uint64(MASK32)
        ctr[:, 1] = step & MASK32
        ctr[:, 2] = step >> 32
        ctr[:, 3] = stream + 256 * m
        b = _philox_block(ctr, key)
        words += [b[:, 0] | (b[:, 1] << np.uint64(32)), b[:, 2] | (b[:, 3] << np.uint64(32))]
    return np.stack(words, axis=1)


@pytest.fixture(scope="module")
def sample():
    """4e6 deviates: 1e6 particle indices x 4 components, seed 11, step 5, stream 0."""
    return rng._gauss_block(11, np.arange(1_000_000, dtype=np.int64), 5, 0)


@pytest.fixture(scope="module")
def rejected_rows():
    """Rows whose ziggurat leaves the fast path, found by scanning 2e5 indices (large seed
    and step): each row's path through the twin, by component."""
    idx = np.arange(200_000, dtype=np.int64)
    w = _primary_words(SEED_BIG, idx, STEP_BIG, 2)
    layer = (w & np.uint64(0xFF)).astype(np.int64)
    rabs = (w >> np.uint64(9)) & np.uint64(2 ** 52 - 1)
    rejected = rabs >= rng._ZIG_KI[layer]
    rows = {}
    tables = (rng._ZIG_KI, rng._ZIG_WI, rng._ZIG_FI)
    for i, k in zip(*np.nonzero(rejected)):
        _, path = naive.ziggurat(naive.gauss_words(SEED_BIG, int(i), STEP_BIG, 2, int(k)), tables)
        rows.setdefault(int(i), []).extend(path)
    return rows


def test_ziggurat_tables_close_and_match_twin_build():
    assert abs(rng.ZIGGURAT_CLOSURE) < 1e-12 * rng.ZIGGURAT_V
    # the value printed by Marsaglia & Tsang (2000), 12 digits; ours is the closed form
    assert abs(rng.ZIGGURAT_V - 4.92867323399e-3) < 2e-14
    ki, wi, fi = naive.ziggurat_tables(R)
    assert np.all(np.abs(np.array(ki, dtype=np.int64) - rng._ZIG_KI.astype(np.int64)) <= 1)
    np.testing.assert_allclose(rng._ZIG_WI, wi, rtol=1e-15, atol=0)
    np.testing.assert_allclose(rng._ZIG_FI, fi, rtol=1e-15, atol=0)
    assert not rng._ZIG_KI.flags.writeable


def test_ziggurat_layers_have_equal_areas():
    x = rng._ZIG_WI * 2.0 ** 52             # x_1..x_255 (x_0 = 0), entry 0 is q = v/f(r)
    f = lambda t: np.exp(-0.5 * t * t)      # noqa: E731
    tail, _ = integrate.quad(lambda t: math.exp(-0.5 * t * t), R, np.inf, epsabs=0, epsrel=5e-14)
    v = R * f(R) + tail                     # base layer: rectangle + tail, by quadrature
    np.testing.assert_allclose(rng.ZIGGURAT_V, v, rtol=1e-13)
    areas = x[1:] * (rng._ZIG_FI[:-1] - rng._ZIG_FI[1:])          # layers 1..255
    np.testing.assert_allclose(areas, v, rtol=1e-12)
    np.testing.assert_allclose(rng._ZIG_FI[1:], f(x[1:]), rtol=1e-15)
    np.testing.assert_allclose(x[0] * f(R), v, rtol=1e-15)
    assert x[255] == R and np.all(np.diff(x[1:]) > 0)
    # acceptance thresholds: rabs < ki[i] <=> x below the next layer's edge
    np.testing.assert_allclose(rng._ZIG_KI[2:] / 2.0 ** 52, x[1:-1] / x[2:], rtol=1e-15)
    assert rng._ZIG_KI[1] == 0


def test_ziggurat_tables_match_numpys():
    # numpy's tables differ from ours by table-construction round-off (< 2e-14 relative)
    for i, k in NUMPY_KI.items():
        assert abs(int(rng._ZIG_KI[i]) - k) < 1e-13 * k
    for i, w in NUMPY_WI.items():
        assert rng._ZIG_WI[i] == pytest.approx(w, rel=1e-13)
    for i, f in NUMPY_FI.items():
        assert rng._ZIG_FI[i] == pytest.approx(f, rel=1e-13)


def test_gauss_block_matches_twin_bit_for_bit():
    idx = np.array(list(range(150)) + [2 ** 31, 2 ** 32 - 1], dtype=np.int64)
    for seed, step, stream in ((0, 0, 0), (SEED_BIG, STEP_BIG, 1), (2 ** 63 - 1, 2 ** 63 - 1, 255)):
        got = rng._gauss_block(seed, idx, step, stream)
        want = np.array([naive.gauss4(seed, int(i), step, stream) for i in idx])
        np.testing.assert_array_equal(got, want)


def test_gauss_block_matches_twin_on_tail_and_wedge_paths(rejected_rows):
    paths = [p for path in rejected_rows.values() for p in path]
    # the scan must exercise every branch (expected counts: tail 200, tail rejection 13,
    # wedge 5000, wedge rejection 30)
    for branch in ("tail-accept", "tail-reject", "wedge-accept", "wedge-reject"):
        assert branch in paths, branch
    pick = [i for i, p in rejected_rows.items() if "wedge-reject" in p or "tail-accept" in p]
    pick += [i for i, p in rejected_rows.items() if "wedge-accept" in p][:100]
    idx = np.array(sorted(set(pick)), dtype=np.int64)
    got = rng._gauss_block(SEED_BIG, idx, STEP_BIG, 2)
    want = np.array([naive.gauss4(SEED_BIG, int(i), STEP_BIG, 2) for i in idx])
    np.testing.assert_array_equal(got, want)
    tails = np.abs(got[np.abs(got) > R])
    assert len(tails) > 100 and np.all(np.isfinite(tails))


def test_gauss3_is_gauss4_without_the_fourth(rejected_rows):
    idx = np.array(sorted(rejected_rows)[:300] + list(range(200)), dtype=np.int64)
    g4 = rng._gauss_block(SEED_BIG, idx, STEP_BIG, 2)
    np.testing.assert_array_equal(_gauss3_loop(SEED_BIG, idx, STEP_BIG, 2), g4[:, :3])
    out = np.full((len(idx), 3), np.nan)
    rng._gauss3_rows(SEED_BIG, idx, STEP_BIG, 2, out)      # 500 rows: chunks of 64 + 52
    np.testing.assert_array_equal(out, g4[:, :3])


def test_gauss_is_a_pure_function_of_its_counters():
    idx = np.arange(8, dtype=np.int64)
    a = rng._gauss_block(1, idx, 0, 0)
    np.testing.assert_array_equal(a, rng._gauss_block(1, idx, 0, 0))
    for other in (rng._gauss_block(2, idx, 0, 0), rng._gauss_block(1, idx, 1, 0),
                  rng._gauss_block(1, idx, 0, 1), rng._gauss_block(1, idx + 8, 0, 0)):
        assert np.all(a != other)                       # seed, step, stream, index
    # order and batch size do not matter
    np.testing.assert_array_equal(rng._gauss_block(1, idx[::-1].copy(), 0, 0), a[::-1])
    np.testing.assert_array_equal(rng._gauss_block(1, idx[3:4], 0, 0), a[3:4])


def test_gauss_moments_and_ks(sample):
    n = sample.shape[0]
    for k in range(4):
        z = sample[:, k]
        # KS against N(0, 1): a fixed seed with p above 1e-3
        assert stats.kstest(z, "norm").pvalue > 1e-3
        # mean, variance, skewness, excess kurtosis within 5 standard errors:
        # 1/sqrt(n), sqrt(2/n), sqrt(6/n), sqrt(24/n) for a normal sample
        assert abs(z.mean()) < 5 / math.sqrt(n)
        assert abs(z.var() - 1) < 5 * math.sqrt(2 / n)
        assert abs(stats.skew(z)) < 5 * math.sqrt(6 / n)
        assert abs(stats.kurtosis(z)) < 5 * math.sqrt(24 / n)


@pytest.mark.parametrize("a", [2.0, 3.0, R, 4.0, 4.5])
def test_gauss_tail_frequencies(sample, a):
    z = sample.ravel()
    p = math.erfc(a / math.sqrt(2))                     # exact P(|z| > a)
    # observed frequency within 5 binomial standard errors sqrt(p (1 - p) / n)
    assert abs(np.mean(np.abs(z) > a) - p) < 5 * math.sqrt(p * (1 - p) / z.size)


def test_gauss_histogram_and_tail_shape(sample):
    z = sample.ravel()
    edges = stats.norm.ppf(np.linspace(0, 1, 201))      # 200 equiprobable bins
    counts = np.histogram(z, edges)[0]
    e = z.size / 200
    chi2 = np.sum((counts - e) ** 2 / e)
    # chi-square with 199 dof: within 5 standard errors (sqrt(2 * 199)) of its mean
    assert abs(chi2 - 199) < 5 * math.sqrt(2 * 199)
    assert stats.chi2.sf(chi2, 199) > 1e-3
    # large deviates occur (expected 27 beyond 4.5) and nothing is NaN or infinite
    assert np.all(np.isfinite(sample)) and np.abs(z).max() > 4.5


def test_gauss_components_neighbours_and_steps_are_uncorrelated(sample):
    n = sample.shape[0]
    se = 1 / math.sqrt(n)        # SE of a sample correlation of independent variables
    later = rng._gauss_block(11, np.arange(n, dtype=np.int64), 6, 0)
    other_stream = rng._gauss_block(11, np.arange(n, dtype=np.int64), 5, 1)
    for k in range(4):
        for j in range(k + 1, 4):                        # components, and their squares
            assert abs(np.corrcoef(sample[:, k], sample[:, j])[0, 1]) < 5 * se
            assert abs(np.corrcoef(sample[:, k] ** 2, sample[:, j] ** 2)[0, 1]) < 5 * se
        assert abs(np.corrcoef(sample[:-1, k], sample[1:, k])[0, 1]) < 5 * se   # index i, i+1
        assert abs(np.corrcoef(sample[:, k], later[:, k])[0, 1]) < 5 * se       # step, step+1
        assert abs(np.corrcoef(sample[:, k], other_stream[:, k])[0, 1]) < 5 * se
        assert abs(np.corrcoef(sample[:, k] ** 2, later[:, k] ** 2)[0, 1]) < 5 * se


def test_gauss_tail_method_gives_the_normal_tail():
    # the deviates whose primary word falls in layer 0 beyond r (about 5000 among 2e7),
    # found by scanning: they all come from the exponential tail method
    idx, comp = [], []
    for start in range(0, 5_000_000, 1_000_000):
        i = np.arange(start, start + 1_000_000, dtype=np.int64)
        w = _primary_words(3, i, 9, 0)
        rabs = (w >> np.uint64(9)) & np.uint64(2 ** 52 - 1)
        hit = ((w & np.uint64(0xFF)) == 0) & (rabs >= rng._ZIG_KI[0])
        idx.append(i[np.nonzero(hit)[0]])
        comp.append(np.nonzero(hit)[1])
    idx, comp = np.concatenate(idx), np.concatenate(comp)
    t = np.abs(rng._gauss_block(3, idx, 9, 0)[np.arange(len(idx)), comp])
    assert len(t) > 4000 and np.all(t > R) and np.all(np.isfinite(t))
    assert stats.kstest(t, lambda s: 1 - stats.norm.sf(s) / stats.norm.sf(R)).pvalue > 1e-3
    # mean excess E[|z| - r | |z| > r] = phi(r)/Q(r) - r, within 5 standard errors
    # (sample standard deviation / sqrt(n)); an untested exponential excess is 1/r, 8 % more
    excess = stats.norm.pdf(R) / stats.norm.sf(R) - R
    assert abs(np.mean(t - R) - excess) < 5 * np.std(t) / math.sqrt(len(t))


class _WordFeed:
    """A bit generator for numpy.random.Generator (the capsule protocol of numpy's
    bitgen_t) that hands out the 64-bit words of an iterator, counting them: numpy's own
    C ziggurat (random_standard_normal) then runs on our words."""
    _u64 = ctypes.CFUNCTYPE(ctypes.c_uint64, ctypes.c_void_p)
    _u32 = ctypes.CFUNCTYPE(ctypes.c_uint32, ctypes.c_void_p)
    _dbl = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_void_p)

    class _Bitgen(ctypes.Structure):
        _fields_ = [("state", ctypes.c_void_p), ("next_uint64", ctypes.c_void_p),
                    ("next_uint32", ctypes.c_void_p), ("next_double", ctypes.c_void_p),
                    ("next_raw", ctypes.c_void_p)]

    _NAME = b"BitGenerator"

    def __init__(self):
        self.words, self.used = iter(()), 0

        def u64(_):
            self.used += 1
            return next(self.words)
        self._funcs = (self._u64(u64), self._u32(lambda s: u64(s) >> 32),
                       self._dbl(lambda s: (u64(s) >> 11) * 2.0 ** -53))
        ptr = [ctypes.cast(f, ctypes.c_void_p).value for f in self._funcs]
        self._bitgen = self._Bitgen(None, ptr[0], ptr[1], ptr[2], ptr[0])
        new = ctypes.pythonapi.PyCapsule_New
        new.restype, new.argtypes = ctypes.py_object, [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
        self.capsule = new(ctypes.addressof(self._bitgen), self._NAME, None)
        self.lock = threading.Lock()


def test_gauss_agrees_with_numpys_ziggurat_on_the_same_words(rejected_rows):
    feed = _WordFeed()
    gen = np.random.Generator(feed)
    idx = np.array(sorted(rejected_rows)[:400] + list(range(100)), dtype=np.int64)
    ours = rng._gauss_block(SEED_BIG, idx, STEP_BIG, 2)
    tables = (rng._ZIG_KI, rng._ZIG_WI, rng._ZIG_FI)
    for row, i in enumerate(idx):
        for k in range(4):
            feed.words, feed.used = naive.gauss_words(SEED_BIG, int(i), STEP_BIG, 2, k), 0
            theirs = gen.standard_normal()
            _, path = naive.ziggurat(naive.gauss_words(SEED_BIG, int(i), STEP_BIG, 2, k), tables)
            # same branches, so the same number of words (tail: 1 + 2 per attempt)
            words = sum(1 if p == "fast" else 2 for p in path) + any(p.startswith("tail") for p in path)
            assert feed.used == words
            # numpy's tables differ from ours by construction round-off (< 4e-14 relative)
            assert ours[row, k] == pytest.approx(theirs, rel=1e-13, abs=0)
