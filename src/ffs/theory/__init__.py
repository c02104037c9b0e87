"""Closed forms of the fluctuating-force model (Goswami & Kumaran 2010): the oracle.

Plain NumPy/SciPy; imports nothing else of the project. Wall units throughout
(length nu/u*, time nu/u*^2, velocity u*) unless a function says otherwise.
"""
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
