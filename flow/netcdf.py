"""Reading a netCDF file safely: which engine reads it, and that it reads no other file.

* :func:`netcdf_engine` tells a netCDF-4 (HDF5) file from a netCDF-3 classic one by its
  signature, and checks an HDF5 one with :func:`check_self_contained`.
* :func:`check_self_contained` refuses an HDF5 file with an external or soft link, a dataset
  whose data lie in another file (external storage) or a virtual dataset: reading such a file
  would read other files.

Used for profile files here and for result and state files by :mod:`ffs.particles`.
"""
import os

__all__ = ["IntegrityError", "netcdf_engine", "check_self_contained", "walk_hdf5"]

#: Deepest group nesting read.
_MAX_DEPTH = 16


class IntegrityError(ValueError):
    """A file is damaged, not what it claims to be, or refers to other files; names the file."""


def netcdf_engine(path, what):
    """"h5netcdf" for a netCDF-4 (HDF5) file, "scipy" for netCDF-3 classic; ValueError else."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise IntegrityError(f"{what}: not a regular file")
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head.startswith(b"CDF\x01") or head.startswith(b"CDF\x02"):
        return "scipy"
    if head == b"\x89HDF\r\n\x1a\n":
        check_self_contained(path, what)
        return "h5netcdf"
    raise IntegrityError(f"{what}: not a netCDF file (neither netCDF-4/HDF5 nor netCDF-3 classic)")


def walk_hdf5(group, what, depth=0):
    """(name, object) of every dataset and group under ``group`` by hard links, in name order;
    IntegrityError on a link or storage that leads to another file."""
    import h5py

    if depth > _MAX_DEPTH:
        raise IntegrityError(f"{what}: groups nested deeper than {_MAX_DEPTH}")
    for name in sorted(group.keys()):
        link = group.get(name, getlink=True)
        if isinstance(link, h5py.ExternalLink):
            raise IntegrityError(f"{what}: {group.name.rstrip('/')}/{name} is a link to another file "
                                 f"({link.filename!r}); refused")
        if isinstance(link, h5py.SoftLink):
            raise IntegrityError(f"{what}: {group.name.rstrip('/')}/{name} is a soft link; refused")
        obj = group[name]
        if isinstance(obj, h5py.Dataset):
            if obj.external or obj.is_virtual:
                raise IntegrityError(f"{what}: dataset {obj.name} keeps its data in other files; refused")
            yield obj.name, obj
        elif isinstance(obj, h5py.Group):
            yield obj.name, obj
            yield from walk_hdf5(obj, what, depth + 1)


def check_self_contained(path, what=None):
    """IntegrityError unless the HDF5 file at ``path`` reads no other file."""
    import h5py

    what = what or repr(os.fspath(path))
    try:
        with h5py.File(os.fspath(path), "r") as f:
            for _ in walk_hdf5(f, what):
                pass
    except IntegrityError:
        raise
    except Exception as err:  # noqa: BLE001 - any failure of HDF5 to read is a damaged file
        raise IntegrityError(f"{what}: not a readable netCDF-4/HDF5 file ({type(err).__name__}: {err})") from None
