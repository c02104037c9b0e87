"""The counter-based random numbers of the engine, for use inside numba kernels.

Every random number of the simulator is a pure function of (seed, particle index, step,
stream): Philox4x32-10 (Salmon et al. 2011) keyed on the seed, with the counter
(particle, step mod 2**32, step // 2**32, stream + 256 m) for block m, and normals by the
256-layer ziggurat (layout and method in the module ``_rng``). The functions here are the
engine's own compiled functions; they can be called from other ``@njit`` code (as the
benchmarks do) or from Python.

Examples
--------
>>> z = gauss3(1, 0, 0, STREAM_KICK)
>>> len(z), all(abs(x) < 14 for x in z)
(3, True)
>>> import numpy as np
>>> out = np.empty((2, 3))
>>> gauss3_rows(1, np.arange(2), 0, STREAM_KICK, out)
>>> bool(np.array_equal(out[0], z))
True
"""
import numpy as np
from numba import njit

from ffs.particles._kernels.rng import (_MASK, _S32, STREAM_KICK, STREAM_POSITION, STREAM_VELOCITY, _gauss3, _gauss3_rows, _gauss_block,
                   _philox4x32, _word_pair)

__all__ = ["philox4x32", "counter_words", "word_pair", "gauss3", "gauss3_rows", "gauss_block",
           "STREAM_KICK", "STREAM_VELOCITY", "STREAM_POSITION"]

#: Philox4x32-10 of the counter (c0, c1, c2, c3) and key (k0, k1), all uint64 holding 32-bit
#: values; returns four 32-bit words (as uint64).
philox4x32 = _philox4x32
#: (seed, index, step, stream, m) -> the two 64-bit words (w0 | w1 << 32, w2 | w3 << 32) of block m.
word_pair = _word_pair
#: (seed, index, step, stream) -> three independent N(0, 1) deviates (the numbers of one kick).
gauss3 = _gauss3
#: (seed, ids, step, stream, out): out[j, :3] = gauss3(seed, ids[j], step, stream), bit for bit.
gauss3_rows = _gauss3_rows
#: (seed, indices, step, stream) -> (M, 4) N(0, 1) deviates (the initial velocities).
gauss_block = _gauss_block


@njit(cache=True, inline="always")
def counter_words(seed, index, step, stream):
    """The four 32-bit words (as uint64) of Philox block 0 for (seed, index, step, stream)."""
    s = np.uint64(seed)
    st = np.uint64(step)
    return _philox4x32(np.uint64(index) & _MASK, st & _MASK, st >> _S32, np.uint64(stream),
                       s & _MASK, s >> _S32)
