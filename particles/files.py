"""The file helpers of ffs.particles that the application uses: atomic writes, versions, integrity.

* :func:`atomic_write`, :func:`write_json`: nothing half-written under a file's name; a write
  that fails for lack of room is a :class:`WriteError` naming the file and the cause;
* :func:`package_version`: the version stored in every file;
* :func:`is_intact`, :func:`verify`, :class:`IntegrityError`: the payload checksum of a result
  or state file.
"""
from ._files.integrity import IntegrityError, is_intact, verify
from ._files.io import WriteError, atomic_write, package_version, write_json

__all__ = ["atomic_write", "write_json", "WriteError", "package_version", "is_intact", "verify", "IntegrityError"]
