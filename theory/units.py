"""Units: Stokes relaxation time, volume fraction, number density, Stokes number, and the
conversion between physical (SI) and wall units (Table 1, section 4).

Wall units: length nu/u*, time nu/u*^2, velocity u*, with nu the kinematic viscosity and u*
the friction velocity of the particle-free carrier phase. Physical quantities are SI
(metres, seconds, kg/m^3, m^2/s).
"""
import numpy as np

from .validation import finite, positive

RHO_AIR = 1.18  # kg/m^3, ambient air (the fluid of the paper)
RE_TAU = 52.7   # channel half-width delta in wall units (section 4)


def relaxation_time(rho_p, d, rho_f=RHO_AIR):
    """Stokes viscous relaxation time tau_v = (rho_p / rho_f) d^2 / 18 in wall units.

    Parameters
    ----------
    rho_p : float or array
        Particle density (any unit, the same as rho_f), > 0.
    d : float or array
        Particle diameter in wall units, > 0.
    rho_f : float
        Fluid density, default 1.18 (air, kg/m^3).

    Returns
    -------
    tau_v : array, in wall time units.

    Notes
    -----
    tau_v = rho_p d_p^2 / (18 rho_f nu) in seconds; times u*^2 / nu it is the form above with
    d = d_p u* / nu. Table 1 prints tau_v 0.15-0.26 % above this with d = 105.4 / (2 delta/d):
    see docs/theory.md.

    Examples
    --------
    >>> round(float(relaxation_time(2500.0, 1.377)), 1)  # Table 1, run 1
    223.2
    """
    return positive(rho_p, "rho_p") / positive(rho_f, "rho_f") * positive(d, "d") ** 2 / 18.0


def relaxation_time_si(rho_p, d_m, nu, rho_f=RHO_AIR):
    """Stokes relaxation time rho_p d_p^2 / (18 rho_f nu) in seconds (d_m in metres, nu in m^2/s).

    Examples
    --------
    >>> round(float(relaxation_time_si(2500.0, 39e-6, 1.5e-5)), 4)
    0.0119
    """
    return (positive(rho_p, "rho_p") * positive(d_m, "d_m") ** 2
            / (18.0 * positive(rho_f, "rho_f") * positive(nu, "nu")))


def stokes_number(tau_v, tau_f):
    """St = tau_v / tau_f (Table 1), tau_f the integral time of the fluid velocity fluctuations.

    Examples
    --------
    >>> round(float(stokes_number(223.2, 54.1)), 1)
    4.1
    """
    return positive(tau_v, "tau_v") / positive(tau_f, "tau_f")


def volume_fraction(n, d, lx, ly, lz):
    """Solid volume fraction phi = n (pi/6) d^3 / (lx ly lz) of n spheres of diameter d in a box.

    Examples
    --------
    >>> lx, ly, lz = paper_box()
    >>> round(float(volume_fraction(8000, 105.4 / 76.6, lx, ly, lz)), 7)  # Table 1, runs 1-5
    9.44e-05
    """
    n = positive(n, "n")
    d = positive(d, "d")
    vol = positive(lx, "lx") * positive(ly, "ly") * positive(lz, "lz")
    return n * np.pi / 6.0 * d ** 3 / vol


def number_density(phi, d):
    """Number of particles per unit volume, 6 phi / (pi d^3).

    Examples
    --------
    >>> round(float(number_density(np.pi / 6, 1.0)), 12)
    1.0
    """
    return 6.0 * positive(phi, "phi") / (np.pi * positive(d, "d") ** 3)


def paper_box(delta=RE_TAU):
    """The simulation box 10 pi delta x 2 delta x 4 pi delta (section 4), as (lx, ly, lz).

    Examples
    --------
    >>> [round(x, 1) for x in paper_box()]
    [1655.6, 105.4, 662.2]
    """
    delta = float(positive(delta, "delta"))
    return 10.0 * np.pi * delta, 2.0 * delta, 4.0 * np.pi * delta


def viscous_length(nu, u_star):
    """The wall unit of length nu / u* (metres)."""
    return positive(nu, "nu") / positive(u_star, "u_star")


def viscous_time(nu, u_star):
    """The wall unit of time nu / u*^2 (seconds)."""
    return positive(nu, "nu") / positive(u_star, "u_star") ** 2


def length_to_wall(length_m, nu, u_star):
    """A length in metres expressed in wall units, l u* / nu (e.g. a particle diameter).

    Examples
    --------
    >>> round(float(length_to_wall(39e-6, 1.5e-5, 0.39)), 4)
    1.014
    """
    return finite(length_m, "length_m") / viscous_length(nu, u_star)


def length_from_wall(length_plus, nu, u_star):
    """A length in wall units expressed in metres."""
    return finite(length_plus, "length_plus") * viscous_length(nu, u_star)


def diameter_to_wall(d_m, nu, u_star):
    """Particle diameter d_p in metres to wall units d = d_p u* / nu (> 0 required)."""
    return length_to_wall(positive(d_m, "d_m"), nu, u_star)


def time_to_wall(time_s, nu, u_star):
    """A time in seconds expressed in wall units, t u*^2 / nu."""
    return finite(time_s, "time_s") / viscous_time(nu, u_star)


def time_from_wall(time_plus, nu, u_star):
    """A time in wall units expressed in seconds."""
    return finite(time_plus, "time_plus") * viscous_time(nu, u_star)


def velocity_to_wall(velocity, u_star):
    """A velocity in m/s expressed in wall units, v / u*."""
    return finite(velocity, "velocity") / positive(u_star, "u_star")


def velocity_from_wall(velocity_plus, u_star):
    """A velocity in wall units expressed in m/s."""
    return finite(velocity_plus, "velocity_plus") * positive(u_star, "u_star")
