"""The parallel binding of the step loop: the passes of _serial.py compiled with
``parallel=True`` and cached like them (under names of their own, _jit.threaded_copy;
docs/performance.md "Cold start" says how this was tested), and the passes that only
threads need: a copy of the window boxes in entry order for the scan, four chunks of the
scan per thread, and the containment flags computed by each thread for the rows it moved.
"""
import sys

from numba import njit

from .flight import _flag_pass_src
from .jit import no_refcount
from .passes import _finish_pass_src, _free_pass_src, _kick_pass_src
from .window import _box_pass_src, _chunk_per_thread, _copy_entry_boxes_src, _scan_pairs_src, make_build_window

# numba's threads start when the engine sets their count (engine._threaded), before a kernel
# of this binding runs. Not at import: a Dask worker sets NUMBA_NUM_THREADS after its imports,
# and numba refuses, at its next compile, a count that changed once its threads ran.
box_pass = no_refcount(_box_pass_src, parallel=True)
scan_pairs = no_refcount(_scan_pairs_src, parallel=True)
scan_chunks = njit(cache=True)(_chunk_per_thread)
copy_entry_boxes = no_refcount(_copy_entry_boxes_src, parallel=True)
flag_pass = no_refcount(_flag_pass_src, parallel=True)
kick_pass = no_refcount(_kick_pass_src, parallel=True)
free_pass = no_refcount(_free_pass_src, parallel=True)
finish_pass = no_refcount(_finish_pass_src, parallel=True)
build_window = njit(inline="always")(make_build_window(sys.modules[__name__]))   # into the step loop
