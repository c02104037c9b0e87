"""Cost of the per-particle normals: the ziggurat `gauss3` (ffs.particles.engine.rng) against Box-Muller on the same words.

Run:  python benchmarks/bench_rng.py [--particles 8000] [--steps 300] [--repeat 5]

Each kernel draws three N(0, 1) deviates for every (particle, step) of the grid, keyed on
(seed, particle, step, stream 0) exactly as the kick does, and sums them so that nothing is
optimised away; `gauss3_rows` fills an (N, 3) array per step instead (the same bits).
Prints ns per call or row (best of --repeat, one thread) and the ratios. The machine
is shared: timings are noisy, take the best of several runs.
"""
import argparse
import math
import time

from numba import njit

import numpy as np

from ffs.particles.engine.rng import counter_words, gauss3, gauss3_rows, word_pair

_B9 = np.uint64(9)      # the ziggurat's layer (8 bits) and sign (1 bit) below the 53 bits of a float


@njit(cache=True, inline="always")
def _normals3(seed, index, step, stream):
    """Box-Muller on one Philox block (the classic alternative to the ziggurat)."""
    w0, w1, w2, w3 = counter_words(seed, index, step, stream)
    r0 = math.sqrt(-2.0 * math.log((np.float64(w0) + 0.5) * 2.3283064365386963e-10))
    a0 = 6.283185307179586 * (np.float64(w1) + 0.5) * 2.3283064365386963e-10
    r1 = math.sqrt(-2.0 * math.log((np.float64(w2) + 0.5) * 2.3283064365386963e-10))
    a1 = 6.283185307179586 * (np.float64(w3) + 0.5) * 2.3283064365386963e-10
    return r0 * math.cos(a0), r0 * math.sin(a0), r1 * math.cos(a1)


@njit(cache=True)
def _sum_normals3(seed, n, steps):
    acc = 0.0
    for s in range(steps):
        for i in range(n):
            a, b, c = _normals3(seed, i, s, 0)
            acc += a + b + c
    return acc


@njit(cache=True)
def _sum_gauss3(seed, n, steps):
    acc = 0.0
    for s in range(steps):
        for i in range(n):
            a, b, c = gauss3(seed, i, s, 0)
            acc += a + b + c
    return acc


@njit(cache=True)
def _sum_philox2(seed, n, steps):
    """The floor of `gauss3`: its two Philox blocks, three words to floats, no ziggurat."""
    acc = 0.0
    for s in range(steps):
        for i in range(n):
            a, b = word_pair(seed, i, s, 0, 0)
            c, _ = word_pair(seed, i, s, 0, 1)
            acc += np.float64(np.int64(a >> _B9)) + np.float64(np.int64(b >> _B9)) \
                + np.float64(np.int64(c >> _B9))
    return acc


@njit(cache=True)
def _sum_gauss3_rows(seed, n, steps):
    ids = np.arange(n)
    out = np.empty((n, 3))
    acc = 0.0
    for s in range(steps):
        gauss3_rows(seed, ids, s, 0, out)
        for i in range(n):
            acc += out[i, 0] + out[i, 1] + out[i, 2]
    return acc


def ns_per_call(kernel, n, steps, repeat):
    kernel(1, 10, 2)                                   # compile (or load the cache)
    best = float("inf")
    for r in range(repeat):
        t = time.perf_counter()
        total = kernel(1 + r, n, steps)
        best = min(best, time.perf_counter() - t)
    return best / (n * steps) * 1e9, total


def measure(particles=8000, steps=300, repeat=5):
    """ns per call (or row) of each kernel, best of ``repeat``: a dict, and the sums of each."""
    bm, sbm = ns_per_call(_sum_normals3, particles, steps, repeat)
    zg, szg = ns_per_call(_sum_gauss3, particles, steps, repeat)
    ph, _ = ns_per_call(_sum_philox2, particles, steps, repeat)
    rows, srows = ns_per_call(_sum_gauss3_rows, particles, steps, repeat)
    assert srows == szg, "_gauss3_rows must give the bits of _gauss3"
    return dict(box_muller=bm, ziggurat=zg, philox2=ph, rows=rows), (sbm, szg)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--particles", type=int, default=8000)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args(argv)
    ns, (sbm, szg) = measure(a.particles, a.steps, a.repeat)
    bm, zg, ph, rows = ns["box_muller"], ns["ziggurat"], ns["philox2"], ns["rows"]
    m = 3 * a.particles * a.steps
    print(f"{a.particles} particles x {a.steps} steps, 3 normals per call, best of {a.repeat}")
    print(f"_normals3 (Box-Muller): {bm:6.2f} ns/call   (mean of the sums / m: {sbm / m:+.1e})")
    print(f"_gauss3   (ziggurat)  : {zg:6.2f} ns/call   (mean of the sums / m: {szg / m:+.1e})")
    print(f"_gauss3_rows (64-row chunks): {rows:6.2f} ns/row")
    print(f"two Philox blocks alone (the floor of _gauss3): {ph:6.2f} ns/call")
    print(f"ratio Box-Muller / ziggurat: {bm / zg:.2f} per call, {bm / rows:.2f} by rows")


if __name__ == "__main__":
    main()
