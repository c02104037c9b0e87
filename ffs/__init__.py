"""ffs: the fluctuating-force model of Goswami & Kumaran (2010), J. Fluid Mech. 646.

Three packages: ``ffs.theory`` (closed forms, the oracle), ``ffs.kinetic``
(finite-element Fokker-Planck solver) and ``ffs.particles`` (event-driven
fluctuating-force simulator); the application (``ffs.cli`` and its neighbours) sits on
top of them (docs/architecture.md).
"""
__version__ = "0.6.0"   # the one source of the version (pyproject.toml reads it)
