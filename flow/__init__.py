"""The fluid the particles see: mean velocity U(y) and diffusion tensor D_ij(y) across the channel.

:class:`Flow` holds the two profiles (analytic plane Couette, eq. 2.1 and section 3, or a
tabulated profile); both the simulator (:mod:`ffs.particles`) and the kinetic channel solver
(:mod:`ffs.kinetic`) take one. It imports :mod:`ffs.theory` only.
"""
from .profiles import COMPONENTS, Flow, as_flow

__all__ = ["Flow", "COMPONENTS", "as_flow"]
