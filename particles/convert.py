"""Converters of the scalar inputs of ffs.particles and the application: one notion of each kind.

Every converter takes the field's name and its value, returns the value as a plain Python
``int``, ``float`` or ``bool``, and raises :class:`~ffs.particles.errors.ParameterError` naming
the field and the reason otherwise (:func:`~ffs.particles.errors.config_error` turns it into
``[section] key: reason``).

* an **integer** is an ``int`` or a NumPy integer, never a ``bool`` (nor ``np.bool_``), a float
  or a string;
* a **real** is an integer or a float (Python or NumPy), finite, never a ``bool`` or a string;
* a **positive** real is a real > 0; a number in the **unit interval** a real in [0, 1];
* a **flag** is a ``bool`` or ``np.bool_``.

Bounds are inclusive unless ``lo_open`` / ``hi_open``; a bound from
:data:`~ffs.particles.engine.params.BOUNDS` is named as such in the message (``bound=True``).

Examples
--------
>>> integer("n", np.int64(40), lo=1)
40
>>> integer("n", True)
Traceback (most recent call last):
...
ffs.particles.errors.ParameterError: n: must be an integer, got True
>>> real("dt", float("nan"))
Traceback (most recent call last):
...
ffs.particles.errors.ParameterError: dt: must be finite, got nan
"""
import math
import numbers

import numpy as np

from .errors import ParameterError

__all__ = ["is_integer", "is_real", "integer", "count", "real", "positive", "unit_interval", "flag", "choice"]

_BOUNDS_NOTE = " (docs/configuration.md, Bounds)"


def is_integer(x):
    """Whether ``x`` is an integer in the sense of this module (int or np.integer, not bool)."""
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def is_real(x):
    """Whether ``x`` is a real number in the sense of this module (finite or not)."""
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def _bounded(name, x, lo, hi, lo_open, hi_open, bound, shown):
    if lo is not None and (x <= lo if lo_open else x < lo):
        raise ParameterError(name, f"must be {'>' if lo_open else '>='} {lo}, got {shown!r}")
    if hi is not None and (x >= hi if hi_open else x > hi):
        raise ParameterError(name, f"must be {'<' if hi_open else '<='} {hi}{_BOUNDS_NOTE if bound else ''}, "
                                   f"got {shown!r}")
    return x


def integer(name, x, *, lo=None, hi=None, bound=False):
    """``x`` as an ``int``, checked to be an integer in [lo, hi]."""
    if not is_integer(x):
        raise ParameterError(name, f"must be an integer, got {x!r}")
    return _bounded(name, int(x), lo, hi, False, False, bound, int(x))


def count(name, x, *, lo=1, hi=None, bound=False):
    """``x`` as an ``int`` >= ``lo`` (default 1): a number of things."""
    return integer(name, x, lo=lo, hi=hi, bound=bound)


def real(name, x, *, lo=None, hi=None, lo_open=False, hi_open=False, bound=False):
    """``x`` as a finite ``float`` in the interval given by ``lo``, ``hi``."""
    if not is_real(x):
        raise ParameterError(name, f"must be a number, got {x!r}")
    v = float(x)
    if not math.isfinite(v):
        raise ParameterError(name, f"must be finite, got {v!r}")
    return _bounded(name, v, lo, hi, lo_open, hi_open, bound, v)


def positive(name, x, *, hi=None, bound=False):
    """``x`` as a finite ``float`` > 0 (and <= ``hi``)."""
    return real(name, x, lo=0.0, lo_open=True, hi=hi, bound=bound)


def unit_interval(name, x):
    """``x`` as a ``float`` in [0, 1]."""
    return real(name, x, lo=0.0, hi=1.0)


def flag(name, x):
    """``x`` as a ``bool``: true or false only (not 0, 1 or a string)."""
    if not isinstance(x, (bool, np.bool_)):
        raise ParameterError(name, f"must be true or false, got {x!r}")
    return bool(x)


def choice(name, x, options):
    """``x``, checked to be one of ``options`` (a tuple, or the keys of a dict)."""
    options = tuple(options)
    if not isinstance(x, str) or x not in options:
        raise ParameterError(name, f"must be one of {', '.join(repr(o) for o in options)}, got {x!r}")
    return x
