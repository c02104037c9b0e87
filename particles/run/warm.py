"""Fill numba's on-disk cache with the engine's kernels, so that the first run pays no compile.

:func:`compile_kernels` runs two tiny simulations, one on one thread (the serial binding) and
one on two (the threaded binding), which between them call every cached kernel a run calls;
``ffs compile`` is this function. Run it once per machine image, CPU model or fresh
``NUMBA_CACHE_DIR`` (docs/distributed.md: a shared cache folder serves a whole cluster).
"""
from __future__ import annotations

import time

from numba.core import event

from .config import SimulationConfig
from .simulate import simulate

__all__ = ["compile_kernels"]


class _Count(event.Listener):
    """Counts the kernels of ffs.particles that numba compiles (not those it loads from its cache)."""

    def __init__(self):
        self.compiled = 0

    def on_start(self, ev):
        disp = ev.data.get("dispatcher")
        module = getattr(getattr(disp, "py_func", None), "__module__", None) or ""
        self.compiled += module.startswith("ffs.particles")

    def on_end(self, ev):
        pass


def compile_kernels(threads=(1, 2)):
    """Compile (or load) the kernels of a run on each thread count of ``threads``; returns
    {"compiled": kernels compiled now (0: the cache was warm), "seconds": wall time}."""
    count = _Count()
    t0 = time.perf_counter()
    with event.install_listener("numba:compile", count):
        for k in threads:
            cfg = SimulationConfig(lx=12.0, ly=6.0, lz=12.0, n=24, diameter=1.0, tau_v=1.0, dt=0.1, warmup=0.5,
                                   sample=0.5, sample_every=2, D={"xx": 1e-2, "yy": 1e-2, "zz": 1e-2},
                                   threads=int(k))
            simulate(cfg, progress=False)
    return {"compiled": count.compiled, "seconds": time.perf_counter() - t0}
