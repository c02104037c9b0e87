"""Dask plugins of the task farm (imported only when a run goes to Dask)."""
from distributed.diagnostics.plugin import WorkerPlugin

__all__ = ["WarmKernels"]


class WarmKernels(WorkerPlugin):
    """A new worker fills (or loads) numba's cache of the simulator's serial kernels at start-up
    (:func:`ffs.particles.run.cache.compile_kernels`), so that its first task does not pay the
    compile; with ``NUMBA_CACHE_DIR`` on a shared filesystem one compile serves every worker of
    a CPU model (docs/distributed.md)."""

    name = "ffs-warm-kernels"

    def setup(self, worker):
        from ffs.particles.run.cache import compile_kernels

        compile_kernels(threads=(1,), workers=1)    # workers start together: one process each
