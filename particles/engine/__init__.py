"""The public engine layer of the fluctuating-force simulator: parameters, state, time steps.

Use it to drive the time steps directly (examples, benchmarks, custom sampling);
:func:`ffs.particles.simulate` runs a whole configured simulation on top of it. It imports
the kernels (:mod:`ffs.particles._kernels`) and :mod:`ffs.flow`, nothing of the run layer.

=========================  ==============================================================
:class:`EngineParams`      numerical and physical parameters, validated (:mod:`.params`)
:class:`Flow`              mean velocity U(y) and diffusion tensor D_ij(y) (:mod:`ffs.flow`)
:class:`State`             positions, velocities, step counter; ``save`` / ``load``
:func:`initial_state`      random non-overlapping placement, local Gaussian velocities
:func:`advance`            ``nsteps`` time steps (pure: the same inputs, the same bits)
:class:`Stepper`           :func:`advance` for many calls with the same parameters
:func:`min_gap_over_d`     smallest centre distance over d (overlap check)
:func:`read_state_file`    (state, params, flow) of a state file
:func:`kick_steps`         the kicks alone, positions frozen (a throughput reference)
:class:`EngineError`       the dynamics could not continue
=========================  ==============================================================
"""
from ffs.flow import Flow

from ..errors import EngineError, ParameterError
from .params import SCHEMES, Y_BOUNDARIES, EngineParams
from .state import State, read_state_file
from .stepping import Stepper, advance, initial_state, kick_steps, min_gap_over_d

__all__ = ["EngineParams", "Flow", "State", "Stepper", "initial_state", "advance", "min_gap_over_d",
           "read_state_file", "kick_steps", "EngineError", "ParameterError", "Y_BOUNDARIES", "SCHEMES"]
