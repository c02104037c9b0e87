"""Stopping a run on SIGINT or SIGTERM: a flag set by a signal handler, read between chunks.

A Python signal handler that raises (the default SIGINT handler raises KeyboardInterrupt)
may fire inside the Python code numba runs when a compiled kernel hands back its results
(it unpickles the array types there) and leave the interpreter with an exception it does
not expect: a SystemError, or a crash. So while :func:`ffs.particles.run.simulate` runs it
holds :func:`handling_signals`: handlers for SIGINT and SIGTERM that only record the signal.
The run reads the record between calls of the step loop (at most about 200 000 particle
steps apart, tens of milliseconds) and during a compilation of kernels, writes a last
checkpoint when it writes checkpoints, and raises :class:`Interrupted`.

Handlers are installed only in the main thread and only over the default ones (or over
those that mark themselves with an attribute ``ffs_signals``, as the command line's do); a
signal that the process ignores stays ignored. On a Dask worker the run is told to stop by
:func:`request_stop` (``client.run``), read the same way.
"""
from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["SIGNALS", "Interrupted", "handling_signals", "pending", "check", "request_stop", "clear"]

#: The signals that stop a run.
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_received = None      # the first signal since the handlers were installed (or request_stop)
_depth = 0            # nesting of handling_signals in the main thread
_previous = {}        # the handlers ours replaced


class Interrupted(BaseException):
    """A run stopped by a signal. ``signum``: the signal; ``checkpoint``: the checkpoint file
    written at the stop (the run goes on from it), or None.

    A BaseException, like KeyboardInterrupt, so that handlers of errors let it pass; not a
    KeyboardInterrupt, which would shut down a Dask worker instead of ending its task."""

    def __init__(self, signum, checkpoint=None):
        super().__init__(signum, checkpoint)
        self.signum, self.checkpoint = int(signum), checkpoint

    @property
    def signal_name(self):
        return signal_name(self.signum)

    @property
    def exit_code(self):
        """128 + the signal number, the shell's code of a process ended by that signal."""
        return 128 + self.signum

    def __str__(self):
        where = f"; checkpoint {self.checkpoint}" if self.checkpoint else ""
        return f"stopped by {self.signal_name}{where}"


def signal_name(signum):
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def _record(signum, frame):
    global _received
    if _received is None:
        _received = signum


_record.ffs_signals = True


def _replaceable(handler):
    return handler in (signal.SIG_DFL, signal.default_int_handler) or getattr(handler, "ffs_signals", False)


@contextlib.contextmanager
def handling_signals(reraise=True):
    """Within: SIGINT and SIGTERM are recorded (:func:`pending`), not raised; nested uses share
    the outer one's record, and elsewhere than in the main thread it does nothing. With
    ``reraise`` the outermost use starts with no record and, leaving without an exception,
    raises :class:`Interrupted` for a signal received after the last :func:`check`; without,
    the record stays for the caller to :func:`check`."""
    global _depth, _received
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    if _depth == 0:
        if reraise:
            _received = None
        _previous.clear()
        for sig in SIGNALS:
            current = signal.getsignal(sig)
            if _replaceable(current):
                _previous[sig] = current
                signal.signal(sig, _record)
    _depth += 1
    try:
        yield
    finally:
        _depth -= 1
        if _depth == 0:
            for sig, handler in _previous.items():
                signal.signal(sig, handler)
            _previous.clear()
    if reraise and _depth == 0:
        check()


def pending():
    """The signal received and not yet acted on (or asked for by :func:`request_stop`), or None."""
    return _received


def check(checkpoint=None):
    """Raise :class:`Interrupted` when a signal is pending (and forget it: it is acted on)."""
    global _received
    if _received is not None:
        signum, _received = _received, None
        raise Interrupted(signum, checkpoint)


def request_stop(signum=signal.SIGINT):
    """Ask the runs of this process to stop as on ``signum`` (a Dask worker, from the client)."""
    _record(signum, None)


def clear():
    """Forget a stop asked for by :func:`request_stop`."""
    global _received
    _received = None


@contextlib.contextmanager
def checked_while_compiling():
    """Within: a pending signal raises :class:`Interrupted` at numba's next compilation event
    (a cold compilation of the kernels takes tens of seconds, Python code where raising is safe)."""
    from numba.core import event

    class Checking(event.Listener):
        def on_start(self, ev):
            check()

        def on_end(self, ev):
            check()

    with event.install_listener("numba:compile", Checking()):
        yield
