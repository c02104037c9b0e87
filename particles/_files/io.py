"""File helpers shared by the state and result files: atomic writes and package versions."""
import errno
import importlib
import json
import os
import resource
import tempfile

__all__ = ["WriteError", "atomic_write", "package_version", "write_json"]

#: A write that failed with less than this free in its folder failed for lack of room: a full
#: disk fills to within a block, as write(2) writes what fits before ENOSPC.
FULL_DISK_BYTES = 1 << 20
_CAUSES = {errno.ENOSPC: "no space left on device", errno.EDQUOT: "disk quota exceeded",
           errno.EFBIG: "file too large for its filesystem"}


class WriteError(OSError):
    """A file that could not be written: ``filename`` the file, ``strerror`` the cause, ``errno``
    ENOSPC, EDQUOT or EFBIG where the disk, quota or file size limit is the cause."""

    def __str__(self):
        return f"cannot write {self.filename}: {self.strerror}"


def package_version(package):
    """``__version__`` of an importable package ("ffs", "numpy", "numba"; "unknown" when it
    has none). ``importlib.metadata`` would give the same for these and costs a run its import
    (the warm overhead of benchmarks/cold_start.py)."""
    try:
        return str(importlib.import_module(package).__version__)
    except (ImportError, AttributeError):
        return "unknown"


def atomic_write(path, write, before_rename=None):
    """Call write(tmp_path), then rename tmp_path to path (nothing half-written under path).
    A write that fails for lack of room raises :class:`WriteError` naming ``path`` and the cause.

    ``before_rename(path)``, when given, is called just before the rename: if it raises,
    the temporary file is removed and nothing is written under ``path``."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        try:
            write(tmp)
        except (OSError, RuntimeError) as err:   # netCDF's errors are RuntimeErrors
            failure = _write_failure(err, tmp, folder, path)
            if failure is None:
                raise
            raise failure from err
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes the file owner-only; give it the usual mode
        if before_rename is not None:
            before_rename(path)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path


def _file_size_limit():
    soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    return None if soft == resource.RLIM_INFINITY else soft


def _write_failure(err, tmp, folder, path):
    """A WriteError naming ``path`` and the cause of ``err`` where the cause is the room left:
    the error's errno (ENOSPC, EDQUOT, EFBIG) or, for netCDF's "HDF error" that carries none, a
    temporary within :data:`FULL_DISK_BYTES` of the process's file size limit (RLIMIT_FSIZE; a
    write past it fails with EFBIG) or a folder with less than that free. None otherwise."""
    if isinstance(err, WriteError):
        return None    # a nested atomic write named its own file
    try:
        size = os.path.getsize(tmp)
    except OSError:
        size = 0
    limit = _file_size_limit()
    at_limit = limit is not None and size + FULL_DISK_BYTES > limit
    code = getattr(err, "errno", None)
    if code not in _CAUSES:
        try:
            st = os.statvfs(folder)
        except OSError:
            return None
        free = (st.f_bfree if os.geteuid() == 0 else st.f_bavail) * st.f_frsize
        code = errno.EFBIG if at_limit else errno.ENOSPC if free < FULL_DISK_BYTES else None
    if code is None:
        return None
    cause = _CAUSES[code]
    if code == errno.EFBIG and at_limit:
        cause = f"file size limit exceeded (RLIMIT_FSIZE {limit} bytes)"
    return WriteError(code, cause, path)


def write_json(path, data, before_rename=None):
    """Write JSON (indent 2) atomically (``before_rename`` as :func:`atomic_write`); returns the path."""
    def write(tmp):
        with open(tmp, "w") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)
            fh.write("\n")
    return atomic_write(path, write, before_rename)
