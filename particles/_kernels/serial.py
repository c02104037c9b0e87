"""The serial binding of the step loop: every pass compiled without threads, and cached.

The window build (_window.make_build_window) and the step loop
(_stepper.make_step_loop) are made from a module of passes and call what it names:
``passes.kick_pass`` in the serial step loop is :data:`kick_pass` here. _parallel.py is
the same list compiled with ``parallel=True``.
"""
import sys

from numba import njit

from .flight import _no_flags
from .jit import no_refcount
from .passes import _finish_pass_src, _free_pass_src, _kick_pass_src
from .window import _boxes_by_particle, _box_pass_src, _one_chunk, _scan_pairs_src, make_build_window

box_pass = no_refcount(_box_pass_src)
scan_pairs = no_refcount(_scan_pairs_src)
scan_chunks = njit(cache=True)(_one_chunk)
copy_entry_boxes = _boxes_by_particle      # the serial scan reads the boxes through the entries
flag_pass = _no_flags       # the serial flight computes its containment flags itself
kick_pass = no_refcount(_kick_pass_src)
free_pass = no_refcount(_free_pass_src)
finish_pass = no_refcount(_finish_pass_src)
build_window = njit(inline="always")(make_build_window(sys.modules[__name__]))   # into the step loop
