"""Finite-element Fokker-Planck solver in velocity space (eq. 2.3 with the shear term of eq. 2.1).

Built on scikit-fem; ffs.theory is its oracle. Wall units throughout.

>>> from ffs import kinetic
>>> sol = kinetic.solve_steady(2.0, [[0.5, 0.1], [0.1, 0.3]])
>>> round(sol.mass(), 12)
1.0
"""
from .channel import ChannelSolution, channel_solution, solve_channel
from .collisions import HardSpheres
from .mesh import VelocityMesh, build_mesh
from .radial import RadialSolution, solve_radial
from .solution import KineticSolution
from .steady import solve_steady
from .transient import solve_transient

__all__ = ["VelocityMesh", "build_mesh", "KineticSolution", "solve_steady", "solve_transient",
           "RadialSolution", "solve_radial", "ChannelSolution", "channel_solution", "solve_channel",
           "HardSpheres"]
