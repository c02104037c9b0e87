"""Closed forms of the fluctuating-force model (Goswami & Kumaran 2010): the oracle.

Plain NumPy/SciPy; imports nothing else of the project. Wall units throughout
(length nu/u*, time nu/u*^2, velocity u*) unless a function says otherwise.

Argument order, the same in ffs.theory and ffs.kinetic: the physical parameters always come in
the order tau_v, D (or T, T_xx), the initial state (initial_mean, initial_covariance),
shear_rate, and a density is always ``number_density`` (particles per unit volume). A closed
form evaluated at points takes the points first (``gaussian_pdf(v, T)``,
``radial_pdf(v_r, T_xx, eps)``, ``ou_covariance(t, tau_v, D, initial_covariance, shear_rate)``);
a solver takes its output grid after the initial state
(``kinetic.solve_transient(tau_v, D, initial_covariance, times, shear_rate)``). Every argument
has the same name in both, so keyword calls never depend on the order; a matrix where tau_v
belongs (the solver order given to a closed form) is refused with a message.
"""
from .esbgk import (
    ESBGK_B, enskog_chi, esbgk_homogeneous, esbgk_relaxation_rate, hard_sphere_collision_frequency,
)
from .gaussian import gaussian_pdf, temperature
from .ou import ou_covariance, ou_mean, ou_step_covariance, propagator, shear_temperature
from .radial import (
    collision_frequency, collision_parameter, radial_gaussian_pdf, radial_influx, radial_loss_rate,
    radial_mean_square, radial_mean_square_forced, radial_mean_square_small_eps, radial_outflux, radial_pdf,
    radial_pdf_large_v, radial_pdf_small_v,
)
from .scaling import (
    crossstream_sources, f_factor, fig22_streamwise_temperature, load_table, rounding_interval,
    streamwise_sources, table_comments, table_rounding,
)
from .units import (
    RE_TAU, RHO_AIR, diameter_to_wall, length_from_wall, length_to_wall, number_density, paper_box,
    relaxation_time, relaxation_time_si, stokes_number, time_from_wall, time_to_wall, velocity_from_wall,
    velocity_to_wall, viscous_length, viscous_time, volume_fraction,
)

__all__ = [
    "ESBGK_B", "enskog_chi", "esbgk_homogeneous", "esbgk_relaxation_rate", "hard_sphere_collision_frequency",
    "gaussian_pdf", "temperature",
    "ou_covariance", "ou_mean", "ou_step_covariance", "propagator", "shear_temperature",
    "collision_frequency", "collision_parameter", "radial_gaussian_pdf", "radial_influx", "radial_loss_rate",
    "radial_mean_square", "radial_mean_square_forced", "radial_mean_square_small_eps", "radial_outflux",
    "radial_pdf", "radial_pdf_large_v", "radial_pdf_small_v",
    "crossstream_sources", "f_factor", "fig22_streamwise_temperature", "load_table", "rounding_interval",
    "streamwise_sources", "table_comments", "table_rounding",
    "RE_TAU", "RHO_AIR", "diameter_to_wall", "length_from_wall", "length_to_wall", "number_density", "paper_box",
    "relaxation_time", "relaxation_time_si", "stokes_number", "time_from_wall", "time_to_wall",
    "velocity_from_wall", "velocity_to_wall", "viscous_length", "viscous_time", "volume_fraction",
]
