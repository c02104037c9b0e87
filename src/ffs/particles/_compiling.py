"""A line on stderr while numba compiles the engine's kernels, so that a run with a cold cache
(the first after an install or an upgrade, or a fresh ``NUMBA_CACHE_DIR``) says why it waits.

numba broadcasts a ``numba:compile`` event only when it compiles, not when it loads a kernel
from its cache; the listener below says so once per process, for the cached kernels of
``ffs.particles`` ("first run only") and for the threaded ones, which are compiled in every
process that runs with threads (STYLE.md).
"""
import sys

from numba.core import event
from numba.core.caching import NullCache

COMPILING = "compiling kernels (first run only)…"
COMPILING_THREADED = "compiling the threaded kernels…"


class CompileNotice(event.Listener):
    """Writes COMPILING or COMPILING_THREADED to ``stream`` (default: sys.stderr at the time)
    when a kernel of ``prefix`` starts compiling, each line at most once."""

    def __init__(self, prefix="ffs.particles", stream=None):
        self.prefix = prefix
        self.stream = stream
        self.said = set()

    def on_start(self, ev):
        disp = ev.data.get("dispatcher")
        module = getattr(getattr(disp, "py_func", None), "__module__", None) or ""
        if not (module == self.prefix or module.startswith(self.prefix + ".")):
            return
        line = COMPILING_THREADED if isinstance(getattr(disp, "_cache", None), NullCache) else COMPILING
        if line not in self.said:
            self.said.add(line)
            stream = self.stream or sys.stderr
            stream.write(line + "\n")
            stream.flush()

    def on_end(self, ev):
        pass


NOTICE = CompileNotice()
event.register("numba:compile", NOTICE)
