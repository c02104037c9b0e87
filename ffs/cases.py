"""The sixteen runs of Table 1 as simulation configurations, and their variants.

A case name is ``table1:N`` (run N of Table 1, N = 1 ... 16) optionally followed by a variant:

- ``table1:N`` or ``table1:N:turbulent``: the run as in section 4;
- ``table1:N:laminar``: the same run without the fluctuating force (turbulence = false),
  the second member of each pair of F in eq. (4.1), figs. 19-20;
- ``table1:N:dxx0``: D_xx = 0 (D_scale xx = 0, which also removes D_xy), the runs of
  fig. 21 (T_xx / (tau_v D_yy) against St_gamma^2);
- ``table1:N:nocoll``: without particle-particle collisions (collisions = false), the case that
  ``ffs.kinetic.solve_channel`` solves deterministically.
- ``table1:N:x1000``: 1000 times the particles (8e6 for run 13) at the same phi, d and tau_v,
  the box grown by sqrt(1000) in x and z, two threads: the particle count of the 4 cm
  channel that section 4 sets aside.

Groups expand to several names: ``table1:all`` (1-16), ``table1:a``, ``table1:b``,
``table1:c`` (the regimes of Table 1: runs 1-5, 6-9, 10-16), ``table1:1-5`` (a range),
each optionally with a variant (``table1:a:laminar``). ``default`` is an alias of ``table1:13``
(the run of the packaged example). Anything else is read as the path of a TOML configuration
file.

Overrides (``ffs run/sweep/reproduce --set key=value``) go through one function,
:func:`apply_overrides`: SimulationConfig fields, plus ``warmup_tau`` and ``sample_tau``
(warm-up and sampling in units of tau_v).

Every configuration comes from ffs/theory/data/table1_runs.csv (a copy of Table 1, read through
:func:`ffs.theory.load_table`): the box 10 pi delta x 2 delta x 4 pi delta of section 4
(particles.couette.LX, LY, LZ), N and tau_v from the table, d = 105.4 / (2 delta / d), the
embedded Couette flow, walls, hard-sphere collisions, dt = 1 and seed = N; warm-up 4 tau_v and sampling 3 tau_v
(section 4: three to five tau_v to reach the steady state, then three tau_v of sampling).
Wall units throughout.
"""
from __future__ import annotations

import math
import os
import re

import numpy as np

from ffs import theory

__all__ = ["VARIANTS", "REGIMES", "ALIASES", "WARMUP_TAU", "SAMPLE_TAU", "table1_run", "table1_run_number", "case_config",
           "apply_overrides", "expand_cases", "parse_case", "case_stem", "canonical_case", "modified_fields"]

#: Case names that stand for another.
ALIASES = {"default": "table1:13"}

#: Variant -> changes to the configuration.
VARIANTS = {
    "turbulent": {},
    "laminar": {"turbulence": False},
    "dxx0": {"D_scale": {"xx": 0.0}},
    "nocoll": {"collisions": False},
    "x1000": {"threads": 2},
}
#: Variant -> factor on N, with the box grown by its square root in x and z (phi kept).
SCALED = {"x1000": 1000}
#: Regimes of Table 1 (a: tau_v < tau_c_pp, b: tau_v < tau_c_pw, c: tau_c_pp < tau_v).
REGIMES = {"a": tuple(range(1, 6)), "b": tuple(range(6, 10)), "c": tuple(range(10, 17))}
WARMUP_TAU = 4.0   #: default warm-up, in units of tau_v (section 4)
SAMPLE_TAU = 3.0   #: default sampling time, in units of tau_v (section 4)
_RUNS = tuple(range(1, 17))
_NAME = re.compile(r"^table1:(?P<sel>[^:]+)(?::(?P<variant>[a-z0-9_-]+))?$")


def table1_run(run):
    """Row ``run`` (1-16) of Table 1 as a dict of plain numbers (NaN where not printed).

    Examples
    --------
    >>> r = table1_run(13)
    >>> r["n_particles"], r["tau_v"], r["channel_over_d"]
    (8000, 1018.5, 39.3)
    """
    if isinstance(run, bool) or not isinstance(run, (int, np.integer)) or not 1 <= run <= 16:
        raise ValueError(f"run must be an integer from 1 to 16 (Table 1), got {run!r}")
    t = theory.load_table("table1")
    i = int(np.flatnonzero(t["run"] == run)[0])
    row = {k: (str(v[i]) if v.dtype.kind in "US" else float(v[i])) for k, v in t.items()}
    row["run"] = int(run)
    row["n_particles"] = int(round(row["n_particles"]))
    return row


def canonical_case(name):
    """The case an alias stands for (``default`` -> ``table1:13``); other names unchanged."""
    if isinstance(name, os.PathLike):
        return name
    return ALIASES.get(str(name).strip(), name)


def table1_run_number(case):
    """The run number N of a case named ``table1:N[:variant]``, else 0 (the ``table1_run``
    attribute of result files)."""
    m = re.match(r"table1:(\d+)(?::|$)", str(case or ""))
    return int(m.group(1)) if m else 0


def parse_case(name):
    """Split a single case name into (run, variant); a group or a path raises ValueError."""
    m = _NAME.match(str(canonical_case(name)).strip())
    if not m or not m.group("sel").isdigit():
        raise ValueError(f"case name must look like 'table1:N' or 'table1:N:variant' with N in 1-16, got {name!r}")
    run = int(m.group("sel"))
    variant = m.group("variant") or "turbulent"
    if not 1 <= run <= 16:
        raise ValueError(f"case {name!r}: Table 1 has runs 1 to 16, got {run}")
    if variant not in VARIANTS:
        raise ValueError(f"case {name!r}: unknown variant {variant!r} (allowed: {', '.join(VARIANTS)})")
    return run, variant


def case_config(name, **overrides):
    """The :class:`ffs.particles.SimulationConfig` of a case name, with fields overridden.

    Parameters
    ----------
    name : str
        ``table1:N[:variant]`` (module notes), or the path of a TOML configuration file.
    **overrides
        SimulationConfig fields to change (e.g. ``n=500, warmup=100.0``). ``warmup_tau`` and
        ``sample_tau`` set warm-up and sampling in units of tau_v instead.

    Returns
    -------
    SimulationConfig

    Notes
    -----
    d = 2 delta / (2 delta / d) with 2 delta = 105.4 (Table 1); with it N (pi/6) d^3 / (lx ly lz)
    reproduces the printed phi and (rho_p / 1.18) d^2 / 18 the printed tau_v (to 0.3 %,
    docs/theory.md); tau_v is taken as printed.

    Examples
    --------
    >>> cfg = case_config("table1:13")
    >>> cfg.n_particles, round(cfg.diameter, 3), cfg.tau_v, cfg.warmup, cfg.sample
    (8000, 2.682, 1018.5, 4074.0, 3055.5)
    >>> case_config("table1:3:dxx0").D_scale["xx"]
    0.0
    """
    from ffs import particles  # lazily: ``ffs --help`` does not need numba
    from ffs.flow.couette import LX, LY, LZ

    name = canonical_case(name)
    if isinstance(name, os.PathLike) or not str(name).startswith("table1:"):
        path = os.fspath(name)
        if not os.path.isfile(path):
            raise ValueError(f"case {name!r} is neither 'table1:N[:variant]', 'default' nor an existing TOML file")
        return apply_overrides(particles.SimulationConfig.from_toml_file(path), **overrides)
    run, variant = parse_case(name)
    row = table1_run(run)
    tau = overrides.get("tau_v", row["tau_v"])   # the section-4 times follow an overridden tau_v
    tau = tau if isinstance(tau, (int, float)) and not isinstance(tau, bool) else row["tau_v"]
    fields = dict(lx=LX, ly=LY, lz=LZ, y_boundary="walls", n=row["n_particles"],
                  diameter=LY / row["channel_over_d"], collisions=True, tau_v=row["tau_v"],
                  profile="couette", dt=1.0, seed=run, warmup=WARMUP_TAU * tau, sample=SAMPLE_TAU * tau)
    fields.update(VARIANTS[variant])
    if variant in SCALED:
        grow = float(np.sqrt(SCALED[variant]))
        fields.update(n=SCALED[variant] * fields["n"], lx=LX * grow, lz=LZ * grow)
    if "tau_v" in overrides:
        fields["tau_v"] = overrides.pop("tau_v")
    return apply_overrides(particles.SimulationConfig(**fields), **overrides)


def apply_overrides(cfg, **overrides):
    """``cfg`` with fields changed: any SimulationConfig field (``n=500``, ``warmup=100.0``), and
    ``warmup_tau`` / ``sample_tau``, warm-up and sampling in units of the (new) tau_v. Bad
    values raise ValueError naming the key.

    Examples
    --------
    >>> cfg = apply_overrides(case_config("table1:13"), warmup_tau=2, n=500)
    >>> cfg.warmup, cfg.n_particles
    (2037.0, 500)
    """
    overrides = dict(overrides)
    scaled = {key: overrides.pop(f"{key}_tau", None) for key in ("warmup", "sample")}
    for key, val in scaled.items():
        if val is not None and (isinstance(val, bool) or not isinstance(val, (int, float)) or not val >= 0):
            raise ValueError(f"{key}_tau must be a number >= 0, got {val!r}")
    tau_v = overrides.get("tau_v", cfg.tau_v)
    if not isinstance(tau_v, (int, float)) or isinstance(tau_v, bool):
        raise ValueError(f"tau_v must be a number, got {tau_v!r}")
    for key, val in scaled.items():
        if val is not None and key not in overrides:
            overrides[key] = float(val) * tau_v
    return cfg.replace(**overrides) if overrides else cfg


#: Fields whose change makes a case a different physical problem from its Table-1 run.
_PHYSICS = ("lx", "ly", "lz", "y_boundary", "n_particles", "diameter", "collisions", "tau_v", "profile",
            "turbulence", "D_scale", "shear_rate", "D", "restitution")


def modified_fields(name, cfg):
    """[(field, value, Table-1 value, physical)] where ``cfg`` differs from the case's own
    configuration (``table1:N[:variant]``); [] for other names. ``physical`` is True for
    the fields that make the numbers not comparable with the paper's (box, N, d, tau_v,
    flow); False for seed, time step, warm-up, sampling and output settings."""
    try:
        parse_case(name)
    except ValueError:
        return []
    ref = case_config(name)
    out = []
    for key in ("n_particles", "diameter", "tau_v", "lx", "ly", "lz", "y_boundary", "collisions", "turbulence",
                "D_scale", "profile", "dt", "warmup", "sample", "seed"):
        a, b = getattr(cfg, key, None), getattr(ref, key, None)
        if key == "seed" or a == b or (isinstance(a, float) and isinstance(b, float) and math.isclose(a, b)):
            continue
        out.append((key, a, b, key in _PHYSICS))
    return out


def expand_cases(names):
    """Expand groups (``table1:all``, ``table1:a``, ``table1:2-5``, each ``[:variant]``) into names.

    Returns the list of single case names (and TOML paths) in order, without duplicates.

    Examples
    --------
    >>> expand_cases(["table1:b:laminar", "table1:3"])
    ['table1:6:laminar', 'table1:7:laminar', 'table1:8:laminar', 'table1:9:laminar', 'table1:3']
    """
    if isinstance(names, (str, os.PathLike)):
        names = [names]
    out = []
    for name in names:
        s = os.fspath(name) if isinstance(name, os.PathLike) else str(canonical_case(str(name).strip()))
        m = _NAME.match(s)
        if not s.startswith("table1:"):
            items = [s]
        elif not m:
            raise ValueError(f"case name must look like 'table1:N[:variant]', got {name!r}")
        else:
            sel, variant = m.group("sel"), m.group("variant")
            if variant is not None and variant not in VARIANTS:
                raise ValueError(f"case {name!r}: unknown variant {variant!r} (allowed: {', '.join(VARIANTS)})")
            if sel == "all":
                runs = _RUNS
            elif sel in REGIMES:
                runs = REGIMES[sel]
            elif re.fullmatch(r"\d+-\d+", sel):
                lo, hi = map(int, sel.split("-"))
                if not (1 <= lo <= hi <= 16):
                    raise ValueError(f"case {name!r}: a range must lie within 1-16 and be increasing")
                runs = tuple(range(lo, hi + 1))
            elif sel.isdigit():
                parse_case(s)
                runs = (int(sel),)
            else:
                raise ValueError(f"case {name!r}: select runs by N, N-M, all, a, b or c")
            suffix = "" if variant in (None, "turbulent") else f":{variant}"
            items = [f"table1:{r}{suffix}" for r in runs]
        for it in items:
            if it not in out:
                out.append(it)
    return out


def case_stem(name):
    """A file-name stem for a case: ``table1:13:laminar`` -> ``table1_13_laminar``."""
    name = canonical_case(name)
    s = os.path.splitext(os.path.basename(os.fspath(name)))[0] if not str(name).startswith("table1:") else str(name)
    if s.endswith(":turbulent"):
        s = s[: -len(":turbulent")]
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", s)
