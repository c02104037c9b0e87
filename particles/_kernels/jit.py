"""Compilation options shared by the kernels, and the rule that keeps their cold compile short.

numba compiles a kernel once per tuple of argument types, and a literal int or bool
argument (``0``, ``True``, a module constant such as ``STREAM_KICK``) is a type of its own:
``f(x, 0)`` and ``f(x, k)`` compile f twice, with everything it calls. Calls between kernels
therefore pass ``np.int64(...)`` or ``np.bool_(...)`` where they would pass a constant, and
cast int32 indices read from the work arrays to int64 where the callee also gets an int64
(docs/performance.md, "Cold start"). Scalars are rounded with ``np.rint`` (what
``np.round`` does to a scalar, without compiling numba's general ``round_ndigits``), and
arrays are copied in loops (``a[:] = b`` compiles a shape check with its error message).

numba itself (type inference and the lowering to LLVM IR, in Python), more than LLVM,
takes most of a cold compile, and an ``inline="always"`` helper is inlined into numba's
IR, typed and lowered again at every call site. A helper that is large or called from
many places is therefore compiled once, as a kernel of its own that LLVM inlines wherever
it is called (:func:`llvm_inlined`); the small ones stay ``inline="always"``, and so does
Philox, whose bare kick loop was slower that way (benchmarks/ab_steady.py). The kick is one kernel, out of
line, called per block of rows (_kicks._kick_rows). Each level of kernels costs LLVM
another optimisation of all it calls: a helper with one caller is inlined. A
kernel that must stay out of line (the ziggurat's slow path) says ``forceinline=False``:
numba's callees inherit the option otherwise.
"""
import types

from numba import njit


def threaded_copy(fn):
    """``fn`` as a new function named ``<name>_threaded``, for its ``parallel=True`` kernel.

    numba files a cached kernel under its function's qualified name and looks it up by
    the argument types and the bytecode, not by the compile options: the serial and the
    threaded kernel of one source would read each other's cache entries."""
    g = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__ + "_threaded", fn.__defaults__, fn.__closure__)
    g.__qualname__ = fn.__qualname__ + "_threaded"
    g.__module__ = fn.__module__
    g.__doc__ = fn.__doc__
    return g


def llvm_inlined(fn):
    """njit without reference counting (as :func:`no_refcount`), compiled and cached once and
    inlined by LLVM at every call site (numba's ``forceinline``: LLVM's ``alwaysinline``):
    the code of an ``inline="always"`` helper without typing it again per call site. One
    compile per tuple of argument types: callers pass the same types (see above)."""
    return njit(cache=True, _nrt=False, forceinline=True)(fn)


def no_refcount(fn, parallel=False):
    """njit without reference counting, for kernels that allocate nothing and only use the
    arrays they are given (numba's ``_nrt`` option, which numba uses itself for such
    kernels). Otherwise every array argument costs a reference-count increment and
    decrement per call, inlined helpers included: for a look-up that takes about 30 arrays,
    several times the cost of its work (docs/performance.md). Cached, the parallel
    kernels too (under the name of :func:`threaded_copy`)."""
    if parallel:
        return njit(cache=True, parallel=True, _nrt=False)(threaded_copy(fn))
    return njit(cache=True, _nrt=False)(fn)
