"""Run configuration of the fluctuating-force simulator: one flat frozen dataclass.

The TOML file users write has the sections ``[box]``, ``[particles]``, ``[fluid]``,
``[run]`` and ``[output]`` (schema in docs/configuration.md); :class:`SimulationConfig`
holds the keys of all sections as flat keyword fields and validates every one of them on
construction, raising :class:`ConfigError` (a ``ValueError``) that names the field as
``[section] key`` and says why. Building the configuration also builds and checks the flow
(``cfg.flow``): a profile that does not cover [0, ly] or a D that is not positive
semi-definite at some y is a configuration error, found before any simulation work.

Wall units throughout (length nu/u*, time nu/u*^2, velocity u*).
"""
from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
from dataclasses import dataclass, field

import numpy as np

from ffs.theory import paper_box
from ffs.flow.tensor import KEYS as D_KEYS
from ffs.flow.tensor import from_matrix
from ffs.particles import convert
from ffs.particles.errors import SECTION_OF, SECTIONS, ConfigError, ParameterError, config_error
from ffs.flow import Flow
from ffs.flow.couette import couette_profile
from ffs.particles.engine.params import (BOUNDS, MIN_PERIOD_DIAMETERS, SCHEMES, Y_BOUNDARIES, EngineParams, check_channel,
                     check_choice, check_euler, check_placement, check_seed)

__all__ = ["ConfigError", "SimulationConfig", "SECTIONS", "D_KEYS"]

#: The paper's box 10 pi delta x 2 delta x 4 pi delta (section 4): the default box.
_PAPER_LX, _PAPER_LY, _PAPER_LZ = paper_box()


def _rule(check, *args, name=None):
    """Apply a rule of ``params``; its error becomes a ConfigError naming ``[section] key``
    (``name``, or the field the rule names)."""
    try:
        return check(*args)
    except ParameterError as err:
        raise config_error(name or err.field, err) from None


class FrozenDict(dict):
    """A read-only dict (components of D and D_scale); pickles and compares like a dict."""

    def _readonly(self, *args, **kwargs):
        raise TypeError("this mapping is read-only; build a new SimulationConfig instead")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _readonly

    def __reduce__(self):
        return (type(self), (dict(self),))

    def __hash__(self):
        return hash(tuple(sorted(self.items())))


def _converted(convert_fn, name, x, **bounds):
    """``convert_fn(name, x, **bounds)`` (:mod:`ffs.particles.convert`), its error as ``[section] key``."""
    try:
        return convert_fn(name, x, **bounds)
    except ParameterError as err:
        raise config_error(name, err) from None


def _real(name, x, **bounds):
    return _converted(convert.real, name, x, **bounds)


def _int(name, x, *, lo, hi=None):
    return _converted(convert.integer, name, x, lo=lo, hi=hi, bound=hi is not None)


def _bool(name, x):
    return _converted(convert.flag, name, x)


#: Units of a wall-time checkpoint_every, in seconds.
_TIME_UNITS = {"s": 1.0, "min": 60.0, "h": 3600.0}
_CHECKPOINT_TIME = re.compile(r"([0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?)\s*(s|min|h)")


def _checkpoint_every(x):
    """None, a number of steps in [1, 1e12], or a wall time "<number><s|min|h>" > 0 (stripped)."""
    name = "checkpoint_every"
    if x is None or convert.is_integer(x):
        return x if x is None else _int(name, x, lo=1, hi=BOUNDS["steps"])
    m = _CHECKPOINT_TIME.fullmatch(x.strip()) if isinstance(x, str) else None
    if m is None or not 0.0 < float(m.group(1)) < math.inf:
        raise config_error(name, "must be a number of steps >= 1 (e.g. 5000) or a wall time > 0 in s, min or h "
                                 f"(e.g. \"600s\", \"10min\", \"2h\"), got {x!r}")
    return x.strip()


def _choice(name, x, options):
    if x not in options:
        raise config_error(name, f"must be one of {', '.join(repr(o) for o in options)}, got {x!r}")
    return x


def _components(name, x, default):
    """A mapping over (a subset of) D_KEYS, or a symmetric (3, 3) array -> FrozenDict of six floats."""
    if not isinstance(x, dict) and name == "D":
        try:
            a = np.asarray(x, dtype=float)
        except (TypeError, ValueError):
            a = None
        if a is not None and a.shape == (3, 3):
            if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * max(float(np.max(np.abs(a))), 1e-300)):
                raise config_error(name, f"a (3, 3) D must be symmetric, got {a.tolist()}")
            x = from_matrix(a)
    if not isinstance(x, dict):
        raise config_error(name, f"must be a table like {{ xx = ..., yy = ... }} with keys {', '.join(D_KEYS)}, "
                                 f"got {x!r}")
    out = dict.fromkeys(D_KEYS, default)
    for k, v in x.items():
        if k not in D_KEYS:
            raise config_error(name, f"unknown component {k!r} (allowed: {', '.join(D_KEYS)})")
        if not convert.is_real(v) or not math.isfinite(float(v)):
            raise config_error(name, f"component {k} must be a finite number, got {v!r}")
        if abs(float(v)) > BOUNDS["magnitude"]:
            raise config_error(name, f"component {k} must lie in [-1e100, 1e100] (docs/configuration.md, "
                                     f"Bounds), got {v!r}")
        out[k] = float(v)
    return FrozenDict(out)


@dataclass(frozen=True, slots=True)
class SimulationConfig:
    """All parameters of one simulation (the TOML keys of every section, flat).

    Parameters
    ----------
    lx, ly, lz : float
        Box lengths: streamwise (periodic), wall-normal, spanwise (periodic). Defaults are the
        paper's box 10 pi delta x 2 delta x 4 pi delta with delta = 52.7 (section 4).
    y_boundary : {"walls", "periodic", "lees-edwards"}
        Smooth walls at y = 0 and y = ly (contact at d/2), periodic, or Lees-Edwards images
        carrying the mean-velocity jump shear_rate * ly (uniform flow only).
    n, volume_fraction : int or float
        Exactly one of the two. n = round(volume_fraction * lx ly lz / (pi d^3 / 6)).
    diameter : float
        Particle diameter d > 0.
    collisions : bool
        Hard-sphere particle-particle collisions on or off (walls always act).
    restitution, wall_restitution : float
        Normal coefficients of restitution in [0, 1] for pairs and for walls.
    tau_v : float
        Viscous relaxation time > 0 (eq. 2.5).
    profile : str or path, optional
        "couette" (the embedded default flow, ffs.flow.couette) or the path of a CSV or
        netCDF file with y, U, D_xx, D_yy, D_zz, D_xy (optional D_xz, D_yz). Not with D.
    shear_rate : float
        Uniform flow only: U = shear_rate * (y - ly/2).
    D : mapping or (3, 3) array, optional
        Uniform flow only: constant diffusion tensor components keyed as :data:`D_KEYS`
        (missing ones are 0), or the symmetric matrix. Must be symmetric positive semi-definite (eq. 2.6).
    turbulence : bool
        False sets D = 0 (drag only; the runs of eq. 4.1).
    D_scale : mapping, optional
        Factors for the fluctuating force. A diagonal key s_ii scales the fluid velocity
        fluctuation u'_i by sqrt(s_ii), so D_ij -> sqrt(s_ii s_jj) D_ij (positive
        semi-definiteness is kept: {xx = 0} removes D_xx and D_xy, D_xz, the fig. 21 runs);
        an off-diagonal key multiplies that component directly.
    dt : float
        Time step > 0.
    warmup, sample : float, optional
        Simulated time before and during sampling; default 4 tau_v and 3 tau_v (section 4).
        Both are rounded to whole steps; sample must be at least one step.
    seed : int
        Seed of the counter-based random numbers, in [0, 2**63) (params.SEED_LIMIT).
    scheme : {"exact", "euler"}
        Stochastic update: exact OU step or eqs. (2.10)-(2.11).
    threads : int
        Threads of the engine's kicks (results do not depend on it).
    sample_every : int
        Sample the particles every this many steps (warm-up and sampling).
    checkpoint_every : int or str, optional
        Write a checkpoint (:mod:`ffs.particles.run.checkpoint`) at the first chunk boundary after
        this many steps (an integer >= 1), or after this much wall time (a text: a number
        and ``s``, ``min`` or ``h``, e.g. ``"600s"``, ``"10min"``); None (default): none.
        Results do not depend on it.
    bins : int
        Wall-normal bins of the profiles over [0, ly].
    core_bins : int
        Bins over the centre core (y/delta in [0.8, 1.2] with walls, else [0, ly]) used for
        the core moments, mean velocity and shear rate.
    hist_bins, hist_width : int, float
        Bins of each core velocity histogram and its half-width in standard deviations.
    trajectory_every : int, optional
        Steps between the frames of a GSD trajectory of the sampling period
        (:mod:`ffs.particles.run.trajectory`; ``simulate(cfg, trajectory=PATH)``); None
        (default): no trajectory.

    Examples
    --------
    >>> cfg = SimulationConfig(n=100, diameter=1.0, tau_v=10.0, D={"xx": 1e-3, "yy": 1e-3, "zz": 1e-3})
    >>> cfg.n_particles, cfg.warmup, cfg.sample
    (100, 40.0, 30.0)
    """

    lx: float = _PAPER_LX
    ly: float = _PAPER_LY
    lz: float = _PAPER_LZ
    y_boundary: str = "walls"
    n: int | None = None
    volume_fraction: float | None = None
    diameter: float | None = None
    collisions: bool = True
    restitution: float = 1.0
    wall_restitution: float = 1.0
    tau_v: float | None = None
    profile: str | None = None
    shear_rate: float = 0.0
    D: dict | None = None
    turbulence: bool = True
    D_scale: dict | None = None
    dt: float = 1.0
    warmup: float | None = None
    sample: float | None = None
    seed: int = 0
    scheme: str = "exact"
    threads: int = 1
    sample_every: int = 10
    checkpoint_every: int | str | None = None
    bins: int = 40
    core_bins: int = 8
    hist_bins: int = 60
    hist_width: float = 6.0
    trajectory_every: int | None = None
    _profile_path: str | None = field(default=None, init=False, repr=False, compare=False)
    _base_dir: str | None = field(default=None, init=False, repr=False, compare=False)
    _flow: object = field(default=None, init=False, repr=False, compare=False)
    _params: object = field(default=None, init=False, repr=False, compare=False)

    # ------------------------------------------------------------------ validation
    def __init__(self, *, flow=None, base_dir=None, **fields):
        """The fields as keywords (an unknown one is a ConfigError naming it, as an unknown key
        of a TOML file), and two that are not fields: ``base_dir``, the folder a relative
        ``profile`` path is taken relative to (default: the working folder), and ``flow``, the
        :class:`ffs.flow.Flow` this configuration ran with (D_scale and turbulence applied), as
        a result file stores it: with a profile file it is the configuration's flow and the file
        is not opened."""
        known = {f.name: f for f in dataclasses.fields(self) if f.init}
        unknown = sorted(set(fields) - set(known))
        if unknown:
            raise config_error(unknown[0], f"unknown field (the fields are {', '.join(sorted(known))})")
        for f in dataclasses.fields(self):
            self._set(f.name, fields.get(f.name, f.default) if f.init else f.default)
        if flow is not None and not isinstance(flow, Flow):
            raise TypeError(f"flow must be an ffs.flow.Flow, got {type(flow).__name__}")
        self._set("_base_dir", os.path.abspath(os.getcwd() if base_dir is None else os.fspath(base_dir)))
        self._check_box()
        self._check_particles()
        self._check_fluid()
        self._check_run()
        self._check_output()
        self._build(flow)

    def _set(self, name, value):
        object.__setattr__(self, name, value)

    def _check_box(self):
        for name in ("lx", "ly", "lz"):
            self._set(name, _real(name, getattr(self, name), lo=0.0, lo_open=True, hi=BOUNDS["length"]))
        _rule(check_choice, "y_boundary", self.y_boundary, Y_BOUNDARIES)

    def _check_particles(self):
        if self.diameter is None:
            raise config_error("diameter", "is required")
        d = _real("diameter", self.diameter, lo=0.0, lo_open=True)
        self._set("diameter", d)
        longest = max(self.lx, self.ly, self.lz)
        if d < BOUNDS["diameter_ratio"] * longest:
            raise config_error("diameter", f"must be at least 1e-9 of the longest box length {longest:g} "
                                           f"(docs/configuration.md, Bounds), got {d!r}")
        for name, length in (("lx", self.lx), ("lz", self.lz)) + ((("ly", self.ly),) if self.y_boundary != "walls" else ()):
            if not length > MIN_PERIOD_DIAMETERS * d:
                raise config_error(name, f"a periodic length must exceed two diameters (the engine's cells "
                                         f"need 2 d (1 + 1e-6) = {MIN_PERIOD_DIAMETERS * d:.9g}), got {length:g}")
        _rule(check_channel, d, self.ly, self.y_boundary)
        if (self.n is None) == (self.volume_fraction is None):
            raise config_error("n", "give exactly one of n and volume_fraction" + (
                " (both were given)" if self.n is not None else " (neither was given)"))
        if self.n is not None:
            self._set("n", _int("n", self.n, lo=1, hi=BOUNDS["particles"]))
        else:
            self._set("volume_fraction", _real("volume_fraction", self.volume_fraction, lo=0.0, lo_open=True,
                                               hi=1.0, hi_open=True))
            if self.n_particles < 1:
                raise config_error("volume_fraction", f"{self.volume_fraction:g} gives no particle in this box")
            if self.n_particles > BOUNDS["particles"]:
                raise config_error("volume_fraction", f"{self.volume_fraction:g} gives {self.n_particles:.3g} "
                                                      "particles, more than 1e8 (docs/configuration.md, Bounds)")
        _rule(check_placement, self.n_particles, d, self.lx, self.ly, self.lz, self.y_boundary,
              name="n" if self.n is not None else "volume_fraction")
        self._set("collisions", _bool("collisions", self.collisions))
        self._set("restitution", _real("restitution", self.restitution, lo=0.0, hi=1.0))
        self._set("wall_restitution", _real("wall_restitution", self.wall_restitution, lo=0.0, hi=1.0))

    def _check_fluid(self):
        if self.tau_v is None:
            raise config_error("tau_v", "is required")
        self._set("tau_v", _real("tau_v", self.tau_v, lo=0.0, lo_open=True))
        lo, hi = BOUNDS["tau_v"]
        _real("tau_v", self.tau_v, lo=lo, hi=hi)
        self._set("shear_rate", _real("shear_rate", self.shear_rate))
        if abs(self.shear_rate) * self.ly > 2.0 * BOUNDS["magnitude"]:
            raise config_error("shear_rate", f"|shear_rate| ly / 2 must be <= 1e100 (docs/configuration.md, "
                                             f"Bounds), got {self.shear_rate!r}")
        self._set("turbulence", _bool("turbulence", self.turbulence))
        if isinstance(self.profile, os.PathLike):
            self._set("profile", os.fspath(self.profile))
        if self.profile is not None:
            if not isinstance(self.profile, str) or not self.profile:
                raise config_error("profile", "must be 'couette' or the path of a CSV/netCDF file, "
                                              f"got {self.profile!r}")
            try:    # a path of bytes that are not UTF-8 (os.fsdecode's surrogates) has no TOML text
                self.profile.encode("utf-8")
            except UnicodeEncodeError:
                raise config_error("profile", f"the path is not UTF-8 text: {ascii(self.profile)}; "
                                              "rename the file") from None
            if self.profile != "couette":  # kept as given; read from the path it names from base_dir
                self._set("_profile_path", os.path.normpath(os.path.join(self._base_dir, self.profile)))
            if self.D is not None:
                raise config_error("D", "give either profile or the uniform form (shear_rate, D), not both")
            if self.shear_rate != 0.0:
                raise config_error("shear_rate", "give either profile or the uniform form (shear_rate, D), not both")
            if self.y_boundary == "lees-edwards":
                raise config_error("y_boundary", "'lees-edwards' needs the uniform form (shear_rate, D), not a profile")
        else:
            if self.D is None:
                raise config_error("D", "give the uniform diffusion tensor D = { xx = ..., ... } or a profile")
            self._set("D", _components("D", self.D, 0.0))
            if self.y_boundary == "periodic" and self.shear_rate != 0.0:
                raise config_error("shear_rate", "a mean shear with y_boundary = 'periodic' makes U jump at the "
                                                 "periodic boundary; use y_boundary = 'lees-edwards'")
        self._set("D_scale", _components("D_scale", {} if self.D_scale is None else self.D_scale, 1.0))
        for k in D_KEYS[:3]:
            if self.D_scale[k] < 0:
                raise config_error("D_scale", f"diagonal factor {k} must be >= 0, got {self.D_scale[k]!r}")

    def _check_run(self):
        dt = _real("dt", self.dt, lo=0.0, lo_open=True)
        self._set("dt", dt)
        self._set("warmup", 4.0 * self.tau_v if self.warmup is None else _real("warmup", self.warmup, lo=0.0))
        self._set("sample", 3.0 * self.tau_v if self.sample is None
                  else _real("sample", self.sample, lo=0.0, lo_open=True))
        for name in ("warmup", "sample"):   # as floats first: warmup / dt may overflow
            if not getattr(self, name) / dt <= BOUNDS["steps"]:
                raise config_error("dt", f"{name} / dt = {getattr(self, name) / dt:.3g} time steps, more than 1e12 "
                                         f"(docs/configuration.md, Bounds)")
        if self.sample_steps < 1:
            raise config_error("sample", f"must be at least one time step dt = {dt:g}, got {self.sample:g}")
        self._set("seed", _rule(check_seed, self.seed))
        _rule(check_choice, "scheme", self.scheme, SCHEMES)
        _rule(check_euler, self.scheme, dt, self.tau_v)
        self._set("threads", _int("threads", self.threads, lo=1, hi=BOUNDS["threads"]))
        self._set("sample_every", _int("sample_every", self.sample_every, lo=1, hi=BOUNDS["steps"]))
        self._set("checkpoint_every", _checkpoint_every(self.checkpoint_every))

    def _check_output(self):
        self._set("bins", _int("bins", self.bins, lo=1, hi=BOUNDS["bins"]))
        self._set("core_bins", _int("core_bins", self.core_bins, lo=2, hi=BOUNDS["bins"]))
        self._set("hist_bins", _int("hist_bins", self.hist_bins, lo=2, hi=BOUNDS["bins"]))
        self._set("hist_width", _real("hist_width", self.hist_width, lo=0.0, lo_open=True, hi=BOUNDS["hist_width"]))
        if self.trajectory_every is not None:
            self._set("trajectory_every", _int("trajectory_every", self.trajectory_every, lo=1, hi=BOUNDS["steps"]))

    def _build(self, stored):
        """The flow (validated at every y; ``stored``, the flow of a result file, as is) and the
        engine parameters."""
        try:
            self._set("_flow", flow_of(self) if stored is None or self.profile in (None, "couette")
                      else stored)
        except ConfigError:
            raise
        except (ValueError, OSError) as err:
            raise config_error("profile" if self.profile is not None else "D", str(err)) from None
        self._set("_params", _rule(lambda: EngineParams(
            lx=self.lx, ly=self.ly, lz=self.lz, diameter=self.diameter, tau_v=self.tau_v, dt=self.dt,
            y_boundary=self.y_boundary, shear_rate=self.shear_rate if self.y_boundary == "lees-edwards" else 0.0,
            collisions=self.collisions, restitution=self.restitution, wall_restitution=self.wall_restitution,
            scheme=self.scheme, seed=self.seed, threads=self.threads)))

    # ------------------------------------------------------------------ derived
    @property
    def n_particles(self) -> int:
        """Number of particles: n, or round(volume_fraction lx ly lz / (pi d^3 / 6))."""
        if self.n is not None:
            return int(self.n)
        return int(round(self.volume_fraction * self.lx * self.ly * self.lz / (math.pi * self.diameter ** 3 / 6.0)))

    @property
    def phi(self) -> float:
        """Volume fraction N (pi/6) d^3 / (lx ly lz), as in Table 1."""
        return self.n_particles * math.pi * self.diameter ** 3 / 6.0 / (self.lx * self.ly * self.lz)

    @property
    def warmup_steps(self) -> int:
        return int(round(self.warmup / self.dt))

    @property
    def sample_steps(self) -> int:
        return int(round(self.sample / self.dt))

    @property
    def checkpoint_interval(self) -> tuple:
        """(steps, seconds) between checkpoints: one of the two set, or (None, None) for none."""
        x = self.checkpoint_every
        if x is None or convert.is_integer(x):
            return x, None
        number, unit = _CHECKPOINT_TIME.fullmatch(x).groups()
        return None, float(number) * _TIME_UNITS[unit]

    @property
    def core(self) -> tuple[float, float]:
        """The centre core: y/delta in [0.8, 1.2] with walls (delta = ly/2), else [0, ly]."""
        if self.y_boundary == "walls":
            delta = 0.5 * self.ly
            return (0.8 * delta, 1.2 * delta)
        return (0.0, self.ly)

    @property
    def flow(self):
        """The validated :class:`ffs.flow.profiles.Flow` (D_scale and turbulence applied)."""
        return self._flow

    @property
    def profile_path(self) -> str | None:
        """The absolute path of the profile file (None for "couette" or the uniform form): the
        ``profile`` as given, taken relative to the folder of the TOML file it came from (or the
        working folder of its construction)."""
        return self._profile_path

    @property
    def engine_params(self) -> EngineParams:
        """The :class:`~ffs.particles.engine.params.EngineParams` of this configuration."""
        return self._params

    def replace(self, **changes) -> "SimulationConfig":
        """A copy with some fields changed (validated again; a relative profile is taken from
        the same folder)."""
        return SimulationConfig(**{**self.to_dict(), **changes}, base_dir=self._base_dir)

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict:
        """Flat dict of the fields (plain types; D and D_scale as dicts)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name.startswith("_"):
                continue
            v = getattr(self, f.name)
            out[f.name] = dict(v) if isinstance(v, dict) else v
        return out

    def to_toml(self) -> str:
        """TOML text that :meth:`from_toml` reads back to an equal configuration."""
        values = self.to_dict()
        lines = ["# ffs simulation configuration (wall units)"]
        for section, keys in SECTIONS.items():
            lines.append(f"\n[{section}]")
            for k in keys:
                v = values[k]
                if v is None:
                    continue
                if k == "D_scale" and all(x == 1.0 for x in v.values()):
                    continue
                lines.append(f"{k} = {_toml_value(v)}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, source) -> "SimulationConfig":
        """Read a configuration from a TOML file path or TOML text.

        A path-like object is a file; a str is TOML text when it holds a line break or starts
        with ``[`` (every configuration has a section header), else the path of a file
        (so ``run=1.toml`` is a file). :meth:`from_toml_file` and :meth:`from_toml_text`
        say which explicitly. A relative ``profile`` path in a file is taken relative to the
        file's folder. Unknown sections or keys raise :class:`ConfigError` naming ``[section] key``.
        """
        if isinstance(source, str) and ("\n" in source or source.lstrip().startswith("[")):
            return cls.from_toml_text(source)
        if isinstance(source, (str, os.PathLike)):
            return cls.from_toml_file(source)
        raise ConfigError(f"from_toml needs a path or TOML text, got {type(source).__name__}")

    @classmethod
    def from_toml_file(cls, path) -> "SimulationConfig":
        """Read a configuration from a TOML file (UTF-8); errors name the file."""
        path = os.fspath(path)
        try:
            with open(path, "rb") as fh:
                raw = fh.read(_MAX_TOML_BYTES + 1)
        except OSError as err:
            raise ConfigError(f"cannot read the configuration file {path!r}: {err.strerror or err}") from None
        if len(raw) > _MAX_TOML_BYTES:
            raise ConfigError(f"configuration file {path!r}: larger than {_MAX_TOML_BYTES} bytes")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as err:
            raise ConfigError(f"configuration file {path!r}: not UTF-8 text (byte {err.start})") from None
        return cls.from_mapping(_parse_toml(text, f"configuration file {path!r}"),
                                base_dir=os.path.dirname(os.path.abspath(path)))

    @classmethod
    def from_toml_text(cls, text, *, flow=None) -> "SimulationConfig":
        """Read a configuration from TOML text (a relative ``profile`` is taken relative to the
        working folder).

        ``flow``: the :class:`~ffs.flow.profiles.Flow` this configuration ran with (D_scale
        and turbulence applied), as a result file stores it. With a profile file it is taken
        as the configuration's flow and the file is not opened.
        """
        if not isinstance(text, str):
            raise ConfigError(f"from_toml_text needs TOML text (str), got {type(text).__name__}")
        return cls.from_mapping(_parse_toml(text, "configuration text"), flow=flow)

    @classmethod
    def from_mapping(cls, data: dict, base_dir=None, flow=None) -> "SimulationConfig":
        """Build from the nested {section: {key: value}} mapping of a parsed TOML file
        (``base_dir`` and ``flow`` as the constructor)."""
        kwargs = {}
        for section, table in data.items():
            if section not in SECTIONS:
                raise ConfigError(f"[{section}]: unknown section (allowed: {', '.join(SECTIONS)})")
            if not isinstance(table, dict):
                raise ConfigError(f"[{section}]: must be a table, got {table!r}")
            for key, value in table.items():
                if key not in SECTIONS[section]:
                    where = SECTION_OF.get(key)
                    hint = f" (it belongs in [{where}])" if where else ""
                    raise ConfigError(f"[{section}] {key}: unknown key{hint}")
                kwargs[key] = value
        return cls(**kwargs, base_dir=base_dir, flow=flow)




#: The largest configuration file read (a configuration is a few hundred bytes).
_MAX_TOML_BYTES = 1 << 20


def _parse_toml(text, where):
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"invalid TOML in the {where}: {err}") from None
    except RecursionError:
        raise ConfigError(f"invalid TOML in the {where}: nested too deeply") from None


_TOML_ESCAPE = re.compile(r'["\\\x00-\x1f\x7f]')
_TOML_ESCAPES = {'"': '\\"', "\\": "\\\\", "\t": "\\t", "\n": "\\n"}


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if convert.is_integer(v):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):   # a TOML basic string: characters as they are, control ones escaped
        return '"' + _TOML_ESCAPE.sub(lambda m: _TOML_ESCAPES.get(m[0], f"\\u{ord(m[0]):04x}"), v) + '"'
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} as TOML")


def flow_of(cfg):
    """The :class:`ffs.flow.Flow` a configuration describes, with ``D_scale`` and ``turbulence`` applied."""
    if cfg.profile is None:
        flow = Flow.uniform(cfg.ly, cfg.shear_rate, cfg.D)
    elif cfg.profile == "couette":
        p = couette_profile(cfg.tau_v)
        cols = {k: p[k] for k in ("y", "U") + tuple(f"D_{k}" for k in D_KEYS) if k in p}
        flow = Flow.from_arrays(**cols, ly=cfg.ly, source="profile 'couette'")
    else:
        flow = Flow.from_file(cfg.profile_path, ly=cfg.ly)
    if not cfg.turbulence:
        return flow.scaled({"xx": 0.0, "yy": 0.0, "zz": 0.0})
    if any(v != 1.0 for v in cfg.D_scale.values()):
        try:
            flow = flow.scaled(cfg.D_scale)
        except ValueError as err:   # an off-diagonal factor broke PSD: D_scale's fault
            raise config_error("D_scale", str(err)) from None
    return flow
