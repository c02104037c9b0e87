"""Doctests of the packages, collected under their installed names.

The folders theory/, flow/, kinetic/, particles/ and ffs/ are the packages ffs.theory, ffs.flow,
ffs.kinetic, ffs.particles and ffs (pyproject's package-dir). pytest's --doctest-modules would
import theory/gaussian.py as a top-level ``theory.gaussian``, a second copy of the module outside
the namespace; here each file's doctests are collected from the module ``import ffs.…`` gives.
Doctests are collected from these folders only, not from tests/.
"""
import importlib
import pathlib

import pytest
from _pytest.doctest import DoctestModule

ROOT = pathlib.Path(__file__).resolve().parent
PACKAGES = {"theory": "ffs.theory", "flow": "ffs.flow", "kinetic": "ffs.kinetic",
            "particles": "ffs.particles", "ffs": "ffs"}


def module_name(path):
    """The installed name of a source file under one of PACKAGES, or None."""
    try:
        rel = pathlib.Path(path).resolve().relative_to(ROOT)
    except ValueError:
        return None
    if len(rel.parts) < 2 or rel.parts[0] not in PACKAGES:
        return None
    parts = [PACKAGES[rel.parts[0]], *rel.parts[1:-1]]
    if rel.stem != "__init__":
        parts.append(rel.stem)
    return ".".join(parts)


class InstalledDoctestModule(DoctestModule):
    """A DoctestModule whose module is imported by its installed name."""

    def _getobj(self):
        return importlib.import_module(module_name(self.path))


@pytest.hookimpl(wrapper=True)
def pytest_collect_file(file_path, parent):
    collected = yield
    out = []
    for node in collected or []:
        if type(node) is DoctestModule:
            if module_name(file_path) is None:
                continue                      # tests/, benchmarks/, docs/: no doctests
            node = InstalledDoctestModule.from_parent(parent, path=file_path)
        out.append(node)
    return out
