"""A line on stderr while numba compiles the engine's kernels, so that a run with a cold cache
(the first after an install or an upgrade, or a fresh ``NUMBA_CACHE_DIR``) says why it waits.

numba broadcasts a ``numba:compile`` event only when it compiles, not when it loads a kernel
from its cache; the listener below says so once per process for the kernels of
``ffs.particles``, all of which are cached (the threaded binding too, docs/performance.md
"Cold start"): the line appears on the first run only.
"""
import sys

from numba.core import event

COMPILING = "compiling kernels (first run only)…"


class CompileNotice(event.Listener):
    """Writes COMPILING to ``stream`` (default: sys.stderr at the time) when a kernel of
    ``prefix`` starts compiling, at most once."""

    def __init__(self, prefix="ffs.particles", stream=None):
        self.prefix = prefix
        self.stream = stream
        self.said = False

    def on_start(self, ev):
        disp = ev.data.get("dispatcher")
        module = getattr(getattr(disp, "py_func", None), "__module__", None) or ""
        if self.said or not (module == self.prefix or module.startswith(self.prefix + ".")):
            return
        self.said = True
        stream = self.stream or sys.stderr
        stream.write(COMPILING + "\n")
        stream.flush()

    def on_end(self, ev):
        pass


NOTICE = CompileNotice()
event.register("numba:compile", NOTICE)
