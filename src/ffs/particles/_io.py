"""File helpers shared by the state and result files: atomic writes and package versions."""
import importlib.metadata
import json
import os
import tempfile

__all__ = ["atomic_write", "package_version", "write_json"]


def package_version(dist):
    """Installed version of a distribution ("unknown" when not installed); "ffs" gives the
    package version (the source of ``ffs.__version__`` too)."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def atomic_write(path, write):
    """Call write(tmp_path), then rename tmp_path to path (nothing half-written under path)."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=f".{os.path.basename(path)}.", suffix=".tmp", dir=folder)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes the file owner-only; give it the usual mode
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path


def write_json(path, data):
    """Write JSON (indent 2) atomically; returns the path."""
    def write(tmp):
        with open(tmp, "w") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)
            fh.write("\n")
    return atomic_write(path, write)
