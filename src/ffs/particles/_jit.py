"""Compilation options shared by the kernels, and the rule that keeps their cold compile short.

numba compiles a kernel once per tuple of argument types, and a literal int or bool
argument (``0``, ``True``, a module constant such as ``STREAM_KICK``) is a type of its own:
``f(x, 0)`` and ``f(x, k)`` compile f twice, with everything it calls. Calls between kernels
therefore pass ``np.int64(...)`` or ``np.bool_(...)`` where they would pass a constant, and
cast int32 indices read from the work arrays to int64 where the callee also gets an int64
(docs/performance.md, "Cold start").
"""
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
