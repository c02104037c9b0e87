"""Integrity of the netCDF files ffs writes and reads back: a payload checksum.

* :func:`check_self_contained` and :func:`netcdf_engine` (from :mod:`ffs.flow.netcdf`) refuse a
  file that would read other files and tell netCDF-4 from netCDF-3 classic.
* :func:`seal` stores the SHA-256 of a file's payload (every dataset's dtype, shape and raw
  values, every attribute but HDF5's and netCDF's own bookkeeping, over all groups in name
  order) as the root attribute :data:`CHECKSUM_ATTR`; :func:`verify` recomputes it and
  raises :class:`IntegrityError` naming the file when the file cannot be read or the digests
  differ (a flipped byte, a zeroed block, a truncated file).
"""
import hashlib
import os

import numpy as np

from ffs.flow.netcdf import IntegrityError, walk_hdf5, check_self_contained, netcdf_engine

__all__ = ["IntegrityError", "CHECKSUM_ATTR", "check_self_contained", "seal", "verify", "root_attribute",
           "is_intact", "netcdf_engine"]

#: Root attribute holding the hex SHA-256 of the payload.
CHECKSUM_ATTR = "payload_sha256"
#: Attributes that HDF5 dimension scales and the netCDF-4 layer keep for themselves.
_BOOKKEEPING = frozenset({"DIMENSION_LIST", "REFERENCE_LIST", "CLASS", "NAME", "_Netcdf4Dimid",
                          "_Netcdf4Coordinates", "_NCProperties", "_nc3_strict", CHECKSUM_ATTR})
#: Largest payload read (result files are a few groups, < 1 GB).
_MAX_BYTES = 1 << 33


def _attr_bytes(value):
    if isinstance(value, str):
        return value.encode("utf-8")
    if isinstance(value, bytes):
        return value
    a = np.asarray(value)
    if a.dtype.kind == "O":
        return repr([str(x) for x in a.ravel()]).encode("utf-8")
    return a.dtype.str.encode() + repr(a.shape).encode() + a.tobytes()


def _digest(f, what):
    h = hashlib.sha256()
    total = 0
    for name, obj in [("/", f)] + list(walk_hdf5(f, what)):
        h.update(b"\0object\0" + name.encode("utf-8"))
        for key in sorted(k for k in obj.attrs.keys() if k not in _BOOKKEEPING):
            h.update(b"\0attr\0" + key.encode("utf-8") + b"\0" + _attr_bytes(obj.attrs[key]))
        if hasattr(obj, "dtype"):
            total += obj.size * obj.dtype.itemsize
            if total > _MAX_BYTES:
                raise IntegrityError(f"{what}: payload larger than {_MAX_BYTES} bytes")
            h.update(b"\0data\0" + obj.dtype.str.encode() + repr(obj.shape).encode())
            h.update(_attr_bytes(obj[()]))
    return h.hexdigest()


def seal(path):
    """Store the payload's SHA-256 in the file (root attribute CHECKSUM_ATTR); returns it."""
    import h5py

    with h5py.File(os.fspath(path), "r+") as f:
        digest = _digest(f, repr(os.fspath(path)))
        f.attrs[CHECKSUM_ATTR] = digest
    return digest


def verify(path, what=None):
    """Check the stored payload checksum; IntegrityError naming the file when it is missing,
    does not match, or the file cannot be read."""
    import h5py

    path = os.fspath(path)
    what = what or repr(path)
    if not os.path.isfile(path):
        raise IntegrityError(f"{what}: not a regular file")
    try:
        with h5py.File(path, "r") as f:
            stored = f.attrs.get(CHECKSUM_ATTR)
            digest = _digest(f, what)
    except IntegrityError:
        raise
    except Exception as err:  # noqa: BLE001 - any failure of HDF5 to read is a damaged file
        raise IntegrityError(f"{what}: damaged or not a netCDF-4 file ({type(err).__name__}: {err})") from None
    if isinstance(stored, bytes):
        stored = stored.decode("ascii", "replace")
    if stored is None:
        raise IntegrityError(f"{what}: holds no payload checksum ({CHECKSUM_ATTR}); write it again")
    if stored != digest:
        raise IntegrityError(f"{what}: damaged: the payload checksum does not match ({CHECKSUM_ATTR})")
    return digest


def root_attribute(path, name, what=None):
    """A root attribute of a netCDF-4/HDF5 file (None when absent), str for text; IntegrityError
    naming the file when it cannot be read."""
    import h5py

    path = os.fspath(path)
    what = what or repr(path)
    if not os.path.isfile(path):
        raise IntegrityError(f"{what}: not a regular file")
    try:
        with h5py.File(path, "r") as f:
            value = f.attrs.get(name)
    except Exception as err:  # noqa: BLE001 - any failure of HDF5 to read is a damaged file
        raise IntegrityError(f"{what}: damaged or not a netCDF-4 file ({type(err).__name__}: {err})") from None
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else value


def is_intact(path):
    """Whether :func:`verify` passes."""
    try:
        verify(path)
    except IntegrityError:
        return False
    return True
