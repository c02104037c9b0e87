"""The engine layer: parameters, state, random numbers and the time steps (:mod:`.stepping`).

Use it to drive the time steps directly (examples, benchmarks, custom sampling);
:func:`ffs.particles.simulate` runs a whole configured simulation on top of it.
It imports the kernels below it and nothing above.
"""
from ffs.flow import Flow

from ..errors import EngineError, ParameterError
from .params import SCHEMES, Y_BOUNDARIES, EngineParams
from .state import State, load_checkpoint
from .stepping import Stepper, advance, initial_state, kick_steps, min_gap_over_d

__all__ = ["EngineParams", "Flow", "State", "Stepper", "initial_state", "advance", "min_gap_over_d",
           "load_checkpoint", "kick_steps", "EngineError", "ParameterError", "Y_BOUNDARIES", "SCHEMES"]
