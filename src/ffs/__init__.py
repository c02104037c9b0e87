"""ffs: the fluctuating-force model of Goswami & Kumaran (2010), J. Fluid Mech. 646.

Three packages: ``ffs.theory`` (closed forms, the oracle), ``ffs.kinetic``
(finite-element Fokker-Planck solver) and ``ffs.particles`` (event-driven
fluctuating-force simulator); the application (``ffs.cli`` and its neighbours) sits on
top of them (docs/architecture.md).
"""
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("ffs")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
