"""Fill numba's on-disk cache with the engine's kernels, so that the first run pays no compile.

:func:`compile_kernels` (``ffs compile``) compiles the kernels of a run in parallel processes
when the cache is cold (:func:`ffs.particles.run.warm.compile_in_parallel`), then runs two tiny
simulations, one on one thread (the serial binding) and one on two (the threaded binding),
which load them from the cache (and compile whatever the pool left out). Run it once per
machine image, CPU model or fresh ``NUMBA_CACHE_DIR`` (docs/distributed.md: a shared cache
folder serves a whole cluster).
"""
from __future__ import annotations

import time

from numba.core import event

from .simulate import simulate
from .warm import _Count, _loop_cached, _tiny_config, compile_in_parallel

__all__ = ["compile_kernels"]


def compile_kernels(threads=(1, 2), workers=None):
    """Compile (or load) the kernels of a run on each thread count of ``threads``, in parallel
    when the cache is cold; returns {"compiled": kernels compiled now (0: the cache was warm),
    "seconds": wall time}."""
    count = _Count()
    t0 = time.perf_counter()
    compiled = 0
    if not all(_loop_cached(int(k) > 1) for k in threads):
        compiled = compile_in_parallel(threads, workers)["compiled"]
    with event.install_listener("numba:compile", count):
        for k in threads:
            simulate(_tiny_config(k), progress=False)
    return {"compiled": compiled + count.compiled, "seconds": time.perf_counter() - t0}
