"""Parameters of the particle engine and the rules they obey, each written once.

:class:`EngineParams` validates itself with the rules below; :class:`~ffs.particles.SimulationConfig`
applies the same rules and reports a broken one as ``[section] key`` (the rule raises a
:class:`~ffs.particles.errors.ParameterError` naming the field).

Rules with one home here:

* the allowed boundary conditions in y (:data:`Y_BOUNDARIES`) and kick schemes (:data:`SCHEMES`);
* the seed bound :data:`SEED_LIMIT` = 2**63: the counter-based generator takes 64-bit keys,
  and TOML integers (the configuration file) are signed 64-bit, so 2**63 is the bound that
  every seed can be written and read back under;
* the stability of the euler scheme, dt < 2 tau_v (eq. 2.10: the decay factor 1 - dt/tau_v
  must lie in (-1, 1));
* the walls: the channel is wider than one diameter (contact at d/2 from each wall);
* the random initial placement: at most :data:`PLACEMENT_LIMIT` of the volume available to
  the centres and :data:`RANDOM_FILL_LIMIT` of the box;
* the bounds of :data:`BOUNDS` (docs/configuration.md, "Bounds"): ranges outside of which a
  number overflows, underflows or asks for more memory or time than any run can have, and
  the smallest periodic length the engine's cells accept (:data:`MIN_PERIOD_DIAMETERS`).

Wall units throughout.

Examples
--------
>>> p = EngineParams(lx=50.0, ly=20.0, lz=50.0, diameter=1.0, tau_v=10.0, dt=0.5)
>>> p.y_boundary, Y_BOUNDARIES[p.y_boundary]
('walls', 0)
>>> EngineParams(lx=50.0, ly=20.0, lz=50.0, diameter=1.0, tau_v=0.2, dt=0.5, scheme="euler")
Traceback (most recent call last):
...
ffs.particles.errors.ParameterError: dt: must be < 2 tau_v = 0.4 with scheme = 'euler' (eq. 2.10 is unstable otherwise), got 0.5
"""
import math
from dataclasses import dataclass

from ffs.flow.profiles import BOUNDS as FLOW_BOUNDS
from ffs.particles._kernels.records import LEES_EDWARDS, PERIODIC, WALLS
from ffs.particles import convert
from ffs.particles.errors import ParameterError

__all__ = ["EngineParams", "Y_BOUNDARIES", "SCHEMES", "SEED_LIMIT", "PLACEMENT_LIMIT", "RANDOM_FILL_LIMIT",
           "MIN_PERIOD_DIAMETERS", "BOUNDS", "check_choice", "check_channel", "check_seed", "check_euler", "check_placement"]

#: Boundary conditions in y and the code the kernels know each by.
Y_BOUNDARIES = {"walls": WALLS, "periodic": PERIODIC, "lees-edwards": LEES_EDWARDS}
#: Kick schemes: the exact Ornstein-Uhlenbeck step, or eqs. (2.10)-(2.11).
SCHEMES = ("exact", "euler")
#: Seeds lie in [0, SEED_LIMIT).
SEED_LIMIT = 2 ** 63
#: Random sequential addition of hard spheres jams at a volume fraction of about 0.38 of the
#: volume available to their centres, but with the 2000 trials per sphere of the initial
#: placement it stops near 0.30 (measured: 0.301-0.306 in periodic boxes of 12 and 20 d,
#: 0.30 of the centres' volume between walls 20 d apart); the placement refuses more than 0.29.
PLACEMENT_LIMIT = 0.29
#: The most of the whole box the random initial placement fills (the same bound: the
#: volume available to the centres is never smaller than the box's).
RANDOM_FILL_LIMIT = 0.29
#: A periodic length must exceed this many diameters: the engine's cells are at least one
#: inflated diameter d (1 + 1e-9) wide and a period needs two of them (``_window``).
MIN_PERIOD_DIAMETERS = 2.0 * (1.0 + 1e-6)
#: Bounds of the configuration fields (docs/configuration.md, "Bounds"), each with its reason.
BOUNDS = {
    **FLOW_BOUNDS,            # length (box lengths <= 1e9), magnitude, profile_rows: ffs.flow's
    "diameter_ratio": 1e-9,   # d >= 1e-9 of the longest box length (d^3, gaps and positions resolve)
    "particles": 10 ** 8,     # n <= 1e8 (6 float64 of state and the cells per particle: ~10 GB)
    "tau_v": (1e-6, 1e9),     # D = K / tau_v^2 (eq. 3.1) and the decay exp(-dt/tau_v) stay finite
    "steps": 10 ** 12,        # warm-up plus sampling steps
    "bins": 10 ** 5,          # bins, core_bins and hist_bins: the accumulators' arrays
    "hist_width": 1e3,        # half-width of the histograms in standard deviations
    "threads": 1024,
}


def check_choice(field, value, allowed):
    """``value`` one of ``allowed`` (a tuple, or the keys of a dict)."""
    return convert.choice(field, value, allowed)


def check_channel(diameter, ly, y_boundary):
    """Between walls the channel must be wider than one diameter."""
    if y_boundary == "walls" and not diameter < ly:
        raise ParameterError("ly", f"the channel must be wider than one diameter d = {diameter:g}, got {ly:g}")


def check_seed(seed):
    """An integer in [0, SEED_LIMIT); returned as int."""
    if not convert.is_integer(seed) or not 0 <= int(seed) < SEED_LIMIT:
        raise ParameterError("seed", f"must be an integer >= 0 and < 2**63, got {seed!r}")
    return int(seed)


def check_euler(scheme, dt, tau_v):
    """The euler scheme (eq. 2.10) is stable for dt < 2 tau_v only."""
    if scheme == "euler" and not dt < 2.0 * tau_v:
        raise ParameterError("dt", f"must be < 2 tau_v = {2.0 * tau_v:g} with scheme = 'euler' (eq. 2.10 is "
                                   f"unstable otherwise), got {dt:g}")


def check_placement(n, diameter, lx, ly, lz, y_boundary):
    """n spheres of this diameter can be placed at random in the box (field "n")."""
    filled = n * math.pi * diameter ** 3 / 6.0
    phi = filled / (lx * ly * lz)
    centres_ly = ly - diameter if y_boundary == "walls" else ly
    phi_free = filled / (lx * centres_ly * lz)
    if phi_free > PLACEMENT_LIMIT:
        raise ParameterError("n", f"{n} particles of diameter {diameter:g} (volume_fraction {phi:.3g}) fill "
                                  f"{phi_free:.3g} of the volume available to their centres; random placement "
                                  f"cannot exceed about {PLACEMENT_LIMIT}")
    if phi > RANDOM_FILL_LIMIT:
        raise ParameterError("n", f"{n} particles of diameter {diameter:g} fill {phi:.3g} of the box "
                                  f"(volume_fraction); random placement fills at most {RANDOM_FILL_LIMIT}")


@dataclass(frozen=True, slots=True)
class EngineParams:
    """Numerical and physical parameters of the engine (validated on construction).

    Parameters
    ----------
    lx, ly, lz : float
        Box lengths (x streamwise periodic, y wall-normal, z spanwise periodic).
    diameter : float
        Particle diameter d; walls are met at y = d/2 and ly - d/2.
    tau_v : float
        Viscous relaxation time of eq. (2.9).
    dt : float
        Time step.
    y_boundary : {"walls", "periodic", "lees-edwards"}
    shear_rate : float
        Lees-Edwards only: the image above (y + ly) moves faster by shear_rate*ly.
    collisions : bool
        Hard-sphere particle-particle collisions on/off (walls always act).
    restitution, wall_restitution : float in [0, 1]
    scheme : {"exact", "euler"}
        Kick: exact OU step for frozen U, D, or eq. (2.10) with the force of eq. (2.11).
    seed : int in [0, 2**63)
    threads : int >= 1
        prange threads for the kicks, the end-of-step pass, the containment flags of
        the flight and the window build's box pass and pair scan (results do not depend
        on it; the first call with more than one thread compiles the parallel kernels,
        benchmarks/cold_start.py --threads 2).

    Raises
    ------
    ParameterError
        A ValueError naming the field and the reason.
    """
    lx: float
    ly: float
    lz: float
    diameter: float
    tau_v: float
    dt: float
    y_boundary: str = "walls"
    shear_rate: float = 0.0
    collisions: bool = True
    restitution: float = 1.0
    wall_restitution: float = 1.0
    scheme: str = "exact"
    seed: int = 0
    threads: int = 1

    def __post_init__(self):
        s = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731
        for name in ("lx", "ly", "lz", "diameter", "tau_v", "dt"):
            s(name, convert.positive(name, getattr(self, name)))
        check_choice("y_boundary", self.y_boundary, Y_BOUNDARIES)
        check_channel(self.diameter, self.ly, self.y_boundary)
        g = convert.real("shear_rate", self.shear_rate)
        if g != 0.0 and self.y_boundary != "lees-edwards":
            raise ParameterError("shear_rate", "applies to y_boundary='lees-edwards' only "
                                               f"(got shear_rate={g} with y_boundary={self.y_boundary!r})")
        s("shear_rate", g)
        s("collisions", convert.flag("collisions", self.collisions))
        s("restitution", convert.unit_interval("restitution", self.restitution))
        s("wall_restitution", convert.unit_interval("wall_restitution", self.wall_restitution))
        check_choice("scheme", self.scheme, SCHEMES)
        check_euler(self.scheme, self.dt, self.tau_v)
        s("seed", check_seed(self.seed))
        s("threads", convert.count("threads", self.threads))
