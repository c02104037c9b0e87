"""Output folders of the runner: checked before any work, locked while written, tidied.

* :func:`check_output_paths`: every result path can be written (UTF-8 text, its folder is a
  folder or can be made, the path is not a folder); an :class:`OutputError` naming the path otherwise.
* :func:`output_lock`: an exclusive lock (``filelock``) on the file :data:`LOCK_NAME` of each
  output folder; a second run into a folder in use is refused with :class:`OutputBusyError`
  naming the folder. Under the lock, temporary files that a killed write left beside the
  result files (``.NAME.XXXXXXXX.tmp``, :func:`ffs.particles._files.io.atomic_write`) are removed.
* :func:`summary_path`: the ``.summary.json`` beside a result file.
* :func:`lease` and :func:`check_lease`: while this process holds a folder's lock, the file
  :data:`LEASE_NAME` there holds a random token; a task carries it, and a worker writes a
  result only if the lock is still held and the token is still the one it was given. A worker
  orphaned by a client that died or lost its scheduler thus writes nothing once the client is
  gone, nor into a folder a new run has taken.
* :func:`locked_outputs`: a decorator holding that lock for the call of a runner that takes
  its tasks (objects with ``path`` and ``summary_path``) as first argument.
"""
import contextlib
import functools
import os
import re
import uuid

__all__ = ["LOCK_NAME", "OutputBusyError", "OutputError", "check_output_paths", "output_lock",
           "remove_stale_temporaries", "locked_outputs", "summary_path", "LEASE_NAME", "LeaseLost", "lease",
           "check_lease"]


def summary_path(path):
    """``<stem>.summary.json`` beside the result file ``<stem>.nc``: its summary, for people and scripts."""
    return os.path.splitext(os.fspath(path))[0] + ".summary.json"


#: The lock file in each output folder.
LOCK_NAME = ".ffs.lock"
#: The lease file in each locked output folder: the token of the run that holds the lock.
LEASE_NAME = ".ffs.lease"
#: Folders whose lock this process holds, with the number of holders (the lock is reentrant
#: within a process: ``ffs run`` holds it around the runner, which takes it again).
_HELD = {}
#: The lease token of each folder in _HELD.
_LEASES = {}


class OutputBusyError(RuntimeError):
    """Another run holds the lock of an output folder."""


class LeaseLost(RuntimeError):
    """The run that started a task no longer holds its output folder; nothing was written."""


class OutputError(OSError, ValueError):
    """An output path that cannot be written (exit code 1 of the command line); a ValueError too,
    so that callers catching bad input catch it."""


def _shown(path):
    """The path as a message shows it: its bytes where it is not UTF-8 text."""
    try:
        path.encode("utf-8")
        return repr(path)
    except UnicodeEncodeError:
        return repr(os.fsencode(path))


def check_output_paths(paths):
    """OutputError naming the first path that cannot be written as a file: not UTF-8 text (the
    names netCDF stores), a folder, under a file, or in a folder this process cannot write."""
    for p in paths:
        p = os.path.abspath(os.fsdecode(os.fspath(p)))
        try:
            p.encode("utf-8")
        except UnicodeEncodeError:
            raise OutputError(f"output {_shown(p)}: the path is not UTF-8 text; choose another") from None
        if os.path.isdir(p):
            raise OutputError(f"output {p!r} is a folder; a result file cannot be written there")
        folder = os.path.dirname(p)
        while not os.path.exists(folder):
            folder = os.path.dirname(folder)
        if not os.path.isdir(folder):
            raise OutputError(f"output folder of {p!r}: {folder!r} is a file, not a folder")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputError(f"output folder {folder!r} is not writable")


def remove_stale_temporaries(paths):
    """Remove the temporary files ``.NAME.XXXXXXXX.tmp`` of atomic writes to ``paths``; the
    caller holds the folder's lock, so no write of this package is under way there."""
    removed = []
    by_folder = {}
    for p in paths:
        p = os.path.abspath(os.fspath(p))
        by_folder.setdefault(os.path.dirname(p), set()).add(os.path.basename(p))
    for folder, names in by_folder.items():
        pattern = re.compile(r"\.(" + "|".join(re.escape(n) for n in sorted(names)) + r")\.[A-Za-z0-9_]{8}\.tmp\Z")
        try:
            entries = os.listdir(folder)
        except OSError:
            continue
        for entry in entries:
            full = os.path.join(folder, entry)
            if pattern.match(entry) and (os.path.islink(full) or os.path.isfile(full)):
                os.remove(full)
                removed.append(full)
    return removed


@contextlib.contextmanager
def output_lock(paths):
    """Hold the lock of every folder of ``paths`` (made when missing) and tidy them; raises
    :class:`OutputBusyError` at once when another run holds one."""
    from filelock import FileLock, Timeout

    paths = [os.path.abspath(os.fspath(p)) for p in paths]
    check_output_paths(paths)
    with contextlib.ExitStack() as stack:
        for folder in sorted({os.path.dirname(p) for p in paths}):
            os.makedirs(folder, exist_ok=True)
            if folder not in _HELD:
                try:
                    stack.enter_context(FileLock(os.path.join(folder, LOCK_NAME), timeout=0))
                except Timeout:
                    raise OutputBusyError(f"another ffs run is writing into {folder!r}; wait for it to end "
                                          "or choose another output folder") from None
                _take_lease(folder)
            _HELD[folder] = _HELD.get(folder, 0) + 1
            stack.callback(_release, folder)
        remove_stale_temporaries(paths)
        yield


def _take_lease(folder):
    token = uuid.uuid4().hex
    tmp = os.path.join(folder, f".{LEASE_NAME}.{token[:8]}.tmp")
    try:
        with open(tmp, "w") as fh:
            fh.write(token)
        os.replace(tmp, os.path.join(folder, LEASE_NAME))
    except OSError as err:   # a full disk: before any work, naming the folder
        with contextlib.suppress(OSError):
            os.remove(tmp)
        raise OutputError(f"output folder {folder!r} cannot be written: {(err.strerror or str(err)).lower()}") from err
    _LEASES[folder] = token


def _release(folder):
    _HELD[folder] -= 1
    if not _HELD[folder]:
        del _HELD[folder]
        with contextlib.suppress(OSError):
            os.remove(os.path.join(folder, LEASE_NAME))
        del _LEASES[folder]


def lease(path):
    """The lease token of the folder of ``path`` while this process holds its lock, else None."""
    return _LEASES.get(os.path.dirname(os.path.abspath(os.fspath(path))))


def check_lease(path, token):
    """Return if the folder of ``path`` is still locked under the lease ``token``; else raise
    :class:`LeaseLost` naming the path (the lock is free: its run is gone; or another token:
    a new run holds the folder)."""
    from filelock import FileLock, Timeout

    folder = os.path.dirname(os.path.abspath(os.fspath(path)))
    try:
        with open(os.path.join(folder, LEASE_NAME)) as fh:
            held_by = fh.read().strip()
    except OSError:
        held_by = None
    if held_by == token:
        probe = FileLock(os.path.join(folder, LOCK_NAME), timeout=0)
        try:
            probe.acquire()
        except Timeout:
            return            # held, by the run of the token
        probe.release()       # free: the run of the token is gone
    raise LeaseLost(f"{path}: the run that started this task no longer holds {folder!r}; not written")


def locked_outputs(run):
    """Decorate ``run(tasks, ...)`` to hold :func:`output_lock` over its tasks' files."""
    @functools.wraps(run)
    def locked(tasks, *args, **kwargs):
        tasks = list(tasks)
        paths = [p for t in tasks for p in (getattr(t, "path", None), getattr(t, "summary_path", None))
                 if p is not None]
        if not paths:
            return run(tasks, *args, **kwargs)
        with output_lock(paths):
            return run(tasks, *args, **kwargs)
    return locked
