"""Compilation options shared by the kernels."""
from numba import njit


def no_refcount(fn, parallel=False):
    """njit without reference counting, for kernels that allocate nothing and only use the
    arrays they are given (numba's ``_nrt`` option, which numba uses itself for such
    kernels). Otherwise every array argument costs a reference-count increment and
    decrement per call, inlined helpers included: about 200 ns for a look-up that takes
    30 arrays, against 40 ns for its work (docs/performance.md). Serial kernels are cached;
    parallel ones are not (STYLE.md)."""
    if parallel:
        return njit(parallel=True, _nrt=False)(fn)
    return njit(cache=True, _nrt=False)(fn)
