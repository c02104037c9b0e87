"""File helpers shared by the state and result files: atomic writes and package versions."""
import importlib
import json
import os
import tempfile

__all__ = ["atomic_write", "package_version", "write_json"]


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

    ``before_rename(path)``, when given, is called just before the rename: if it raises,
    the temporary file is removed and nothing is written under ``path``."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        write(tmp)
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


def write_json(path, data, before_rename=None):
    """Write JSON (indent 2) atomically (``before_rename`` as :func:`atomic_write`); returns the path."""
    def write(tmp):
        with open(tmp, "w") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)
            fh.write("\n")
    return atomic_write(path, write, before_rename)
