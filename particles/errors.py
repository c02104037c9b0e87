"""The error types of ffs.particles and the naming of a configuration field.

* :class:`ParameterError`: a rule of the parameters (:mod:`ffs.particles.engine.params`) is broken;
  it carries the name of the field and the reason.
* :class:`ConfigError`: a configuration value is wrong; the message reads
  ``[section] key: reason`` (:func:`config_error`), the sections being those of the TOML
  file (:data:`SECTIONS`).
* :class:`EngineError`: the dynamics could not continue.

Examples
--------
>>> str(config_error("dt", "must be > 0, got 0.0"))
'[run] dt: must be > 0, got 0.0'
>>> str(config_error("dt", ParameterError("dt", "must be < 2 tau_v")))
'[run] dt: must be < 2 tau_v'
"""

__all__ = ["ConfigError", "ParameterError", "EngineError", "SECTIONS", "SECTION_OF", "config_error", "field_location"]

#: TOML section of every configuration field, in the order they are written.
SECTIONS = {
    "box": ("lx", "ly", "lz", "y_boundary"),
    "particles": ("n", "volume_fraction", "diameter", "collisions", "restitution", "wall_restitution"),
    "fluid": ("tau_v", "profile", "shear_rate", "D", "turbulence", "D_scale"),
    "run": ("dt", "warmup", "sample", "seed", "scheme", "threads", "sample_every", "checkpoint_every"),
    "output": ("bins", "core_bins", "hist_bins", "hist_width", "trajectory_every"),
}
#: The section of each configuration field.
SECTION_OF = {k: s for s, keys in SECTIONS.items() for k in keys}


class ConfigError(ValueError):
    """A configuration value is wrong; the message names ``[section] key`` and the reason."""


class ParameterError(ValueError):
    """A rule of the parameters is broken: ``field`` names the field, ``reason`` says why.

    The message is ``"field: reason"``; :func:`config_error` turns it into the
    ``[section] key: reason`` of a configuration.
    """

    def __init__(self, field, reason):
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


class EngineError(RuntimeError):
    """The dynamics could not continue (inelastic collapse, box too small for the speeds)."""


def field_location(name):
    """``"[section] name"`` for a configuration field (the name alone for any other)."""
    return f"[{SECTION_OF[name]}] {name}" if name in SECTION_OF else name


def config_error(name, reason):
    """A :class:`ConfigError` naming ``[section] name``; ``reason`` a text or a
    :class:`ParameterError` (its reason is used)."""
    if isinstance(reason, ParameterError):
        reason = reason.reason
    return ConfigError(f"{field_location(name)}: {reason}")
