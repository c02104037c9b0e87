"""Results of a simulation: profiles and histograms (xarray, built when first read), summary, configuration, metadata.

A :class:`SimulationResult` round-trips through one netCDF-4 file (written with netCDF4 in
xarray's layout by :mod:`._ncgroup`, read with xarray and h5netcdf): the
profiles are the root group, the histograms the group ``histograms``, the final particle
state (when kept) the group ``final_state`` (layout of :meth:`ffs.particles.State.save`); the
configuration is stored as TOML text and the summary and metadata as JSON text in root attributes, the
flow it ran with as its tables in the group ``flow`` (so that reading a result opens no other
file), and the SHA-256 of the whole payload in the root attribute ``payload_sha256``, checked
on reading (``_integrity``). Files are written to a temporary name in the same folder and
renamed, so that a file with the final name is always complete. :class:`EnsembleResult` holds several results from independent
seeds and gives means and standard errors. Variable names are listed in
docs/configuration.md. Wall units throughout.
"""
from __future__ import annotations

import copy
import datetime
import json
import math
import os

import numpy as np

from ffs.particles._files import cf as _cf
from ffs.particles._files import integrity as _integrity
from ffs.particles._files import ncgroup as _ncgroup
from ffs.particles._files.ncgroup import Group
from ffs.particles._files.io import atomic_write, package_version, write_json
from .config import SimulationConfig
from ffs.flow.profiles import COMPONENTS, as_flow
from ffs.flow.tensor import KEYS as MOMENT_KEYS
from ffs.particles.engine.state import State, read_state_file

__all__ = ["SimulationResult", "EnsembleResult", "SUMMARY_KEYS", "atomic_write", "write_json"]

FORMAT = "ffs.SimulationResult/1"
#: netCDF group of a result file that holds the final particle state.
STATE_GROUP = "final_state"
#: netCDF group of a result file that holds the flow's tables (table_knots, table_coef).
FLOW_GROUP = "flow"
#: Variables every result file holds, by group (None: the root); a file without one is refused.
REQUIRED_VARIABLES = {
    None: ("y", "y_edge", "concentration", "density", "counts", "mean_vx", "mean_vy", "mean_vz", "fluid_U",
           *(f"moment_{k}" for k in MOMENT_KEYS), "time", *(f"core_moment_{k}" for k in MOMENT_KEYS), "core_mean_vx",
           "collisions_pp", "collisions_pw", "concentration_wall_lower", "concentration_wall_upper"),
    "histograms": ("vx", "vy", "vz", "vr", *(f"pdf_{c}" for c in ("vx", "vy", "vz", "vr", "vr_2d")),
                   *(f"counts_{c}" for c in ("vx", "vy", "vz", "vr")), "outside", "core_samples"),
}
#: The summary keys of the public contract (API.md); summary() may hold more.
SUMMARY_KEYS = ("core_moments", "mean_velocity_core", "shear_rate_core", "collisions", "collision_times",
                "particle_steps", "wall_seconds", "min_gap_over_d")


class _Dataset:
    """An attribute given as a Group or an xarray.Dataset and read as a Dataset: a Group is
    turned into one at the first read (a run itself imports no xarray); assignable."""

    def __set_name__(self, owner, name):
        self.slot = "_" + name

    def __get__(self, obj, owner=None):
        if obj is None:
            return self
        data = getattr(obj, self.slot)
        if isinstance(data, Group):
            data = data.to_xarray()
            setattr(obj, self.slot, data)
        return data

    def __set__(self, obj, data):
        setattr(obj, self.slot, data)


class SimulationResult:
    """Everything one :func:`ffs.particles.run.simulate` call produced.

    Attributes
    ----------
    config : SimulationConfig
    profiles : xarray.Dataset
        Over the wall-normal bin centres ``y``: counts, concentration, density, mean_vx/vy/vz,
        moment_xx ... moment_yz, fluid_U (docs/configuration.md).
    histograms : xarray.Dataset
        Core velocity distributions pdf_vx, pdf_vy, pdf_vz, pdf_vr (own dimensions).
    metadata : dict
        ffs version, seed, wall time, date, library versions.
    final_state : particles.State or None
        The particle state at the end of the run (None for files written without it):
        ``simulate(cfg.replace(warmup=0.0), initial_state=res.final_state)`` continues the run.

    ``profiles`` and ``histograms`` may be given as :class:`~ffs.particles._files.ncgroup.Group`
    (as ``simulate`` does): they become Datasets when first read.
    """

    profiles = _Dataset()
    histograms = _Dataset()

    def __init__(self, config, profiles, histograms, summary, metadata, final_state=None):
        if not isinstance(config, SimulationConfig):
            raise TypeError(f"config must be a SimulationConfig, got {type(config).__name__}")
        missing = [k for k in SUMMARY_KEYS if k not in summary]
        if missing:
            raise ValueError(f"summary lacks the keys {missing}")
        self.config = config
        self.profiles = profiles
        self.histograms = histograms
        self._summary = copy.deepcopy(summary)
        self.metadata = dict(metadata)
        if final_state is not None:
            if not isinstance(final_state, State):
                raise TypeError(f"final_state must be a particles.State, got {type(final_state).__name__}")
            if final_state.n != config.n_particles:
                raise ValueError(f"final_state has {final_state.n} particles, the configuration "
                                 f"{config.n_particles}")
        self.final_state = final_state

    def summary(self) -> dict:
        """Plain JSON-serialisable dict: the API.md keys and more (docs/configuration.md)."""
        return copy.deepcopy(self._summary)

    def __repr__(self):
        s, c = self._summary, self.config
        T = ", ".join(f"T_{k}={_fmt(s['core_moments'].get(k))}" for k in ("xx", "yy", "xy"))
        eq = s.get("equilibrated")
        flag = "" if eq is None else f", equilibrated={eq}"
        case = self.metadata.get("case")
        return (f"SimulationResult({f'{case}, ' if case else ''}N={c.n_particles}, tau_v={c.tau_v:g}, "
                f"seed={c.seed}, {T}{flag})")

    # ------------------------------------------------------------------ files
    def to_netcdf(self, path, final_state=True, before_rename=None):
        """Write one netCDF file (netCDF4, :mod:`ffs.particles._files.ncgroup`) atomically; returns
        the path. ``final_state=False`` leaves the final particle state (6 float64 per particle)
        out of the file; ``before_rename(path)`` is called once the file is whole, before it
        takes its name: if it raises, nothing is written under ``path``."""
        groups = self._groups(final_state)

        def write(tmp):
            _ncgroup.write(tmp, groups)
            _integrity.seal(tmp)
        return atomic_write(path, write, before_rename)

    def _groups(self, final_state=True):
        """{group name: Group} of the file, "" the root."""
        root = _cf.decorate(Group.of(self._profiles).copy())
        root.attrs = {
            **_cf.run_attrs(self.config, self.metadata),
            "format": FORMAT,
            "config_toml": self.config.to_toml(),
            "summary_json": json.dumps(self._summary, allow_nan=False),
            "metadata_json": json.dumps(self.metadata),
        }
        hist = _cf.decorate(Group.of(self._histograms).copy())
        hist.attrs.setdefault("Conventions", _cf.CONVENTIONS)
        groups = {"": root, "histograms": hist}
        if final_state and self.final_state is not None:
            groups[STATE_GROUP] = self.final_state.to_group()
        groups[FLOW_GROUP] = _flow_group(self.config.flow)
        return groups

    @classmethod
    def from_netcdf(cls, path) -> "SimulationResult":
        """Read a file written by :meth:`to_netcdf`; it reads this file only.

        The payload checksum is checked first and the configuration is validated again with
        the flow stored in the file. A damaged file, a foreign one, or one that refers to other
        files raises a ValueError naming the file.
        """
        path = os.fsdecode(os.fspath(path))    # a bytes path is a path, not the file's content
        where = repr(path)
        fmt = _integrity.root_attribute(path, "format", where)
        if fmt != FORMAT:
            raise _integrity.IntegrityError(f"{where} is not an ffs simulation result (format {fmt!r})")
        _integrity.verify(path, where)
        try:
            return cls._read(os.fspath(path), where)
        except (OSError, KeyError, TypeError, ValueError) as err:
            if isinstance(err, ValueError) and where in str(err):
                raise
            raise _integrity.IntegrityError(f"{where}: not a readable ffs simulation result "
                                            f"({type(err).__name__}: {err})") from None

    @classmethod
    def _read(cls, path, where):
        import xarray as xr

        with xr.open_dataset(path, engine="h5netcdf") as ds:
            root = ds.load()
        attrs = dict(root.attrs)
        if attrs.get("format") != FORMAT:
            raise ValueError(f"{where} is not an ffs simulation result (format {attrs.get('format')!r})")
        groups = _groups(path)
        with xr.open_dataset(path, engine="h5netcdf", group="histograms") as ds:
            hist = ds.load()
        if FLOW_GROUP not in groups:
            raise ValueError(f"{where} holds no flow tables (group {FLOW_GROUP!r}); write it again")
        with xr.open_dataset(path, engine="h5netcdf", group=FLOW_GROUP) as ds:
            flow = as_flow((ds["table_knots"].values, ds["table_coef"].values))
        for group, ds in ((None, root), ("histograms", hist)):
            missing = [name for name in REQUIRED_VARIABLES[group] if name not in ds.variables]
            if missing:
                inside = f" of the group {group!r}" if group else ""
                raise _integrity.IntegrityError(f"{where}: the variable {missing[0]!r}{inside} is missing; not a "
                                                "whole ffs simulation result")
        root.attrs = {}
        config = SimulationConfig.from_toml_text(attrs["config_toml"], flow=flow)
        state = None
        if STATE_GROUP in groups:  # a file written with final_state=False has none
            state = read_state_file(path, group=STATE_GROUP)[0]
        return cls(config, root, hist, json.loads(attrs["summary_json"]), json.loads(attrs["metadata_json"]),
                   final_state=state)


def _fmt(x):
    return "None" if x is None else f"{x:.4g}"


def _groups(path):
    import h5netcdf

    with h5netcdf.File(path, "r") as f:
        return set(f.groups)


def _flow_group(flow):
    """The flow's tables as the group FLOW_GROUP (the layout of a State file's)."""
    knots, coef = flow.tables()
    g = Group({"table_fields": ", ".join(COMPONENTS)})
    g.add("table_knots", "knot", knots, fill=False)
    return g.add("table_coef", ("interval", "table_field", "power"), coef, fill=False)


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            out[key] = v
    return out


def _unflatten(flat):
    out = {}
    for key, v in flat.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = v
    return out


class EnsembleResult:
    """Results of independent seeds: mean and standard error of the mean per quantity.

    The standard error is the sample standard deviation over the K members (ddof = 1)
    divided by sqrt(K); K >= 2.
    """

    def __init__(self, results):
        results = list(results)
        if len(results) < 2:
            raise ValueError(f"an ensemble needs at least two results, got {len(results)}")
        self.results = results

    @property
    def n_ensembles(self):
        return len(self.results)

    def __repr__(self):
        c = self.results[0].config
        return (f"EnsembleResult({self.n_ensembles} members, seeds {[r.config.seed for r in self.results]}, "
                f"N={c.n_particles}, tau_v={c.tau_v:g})")

    def _stack(self):
        import xarray as xr

        return xr.concat([r.profiles for r in self.results], dim="ensemble")

    @property
    def profiles_mean(self):
        return self._stack().mean("ensemble")

    @property
    def profiles_sem(self):
        return self._stack().std("ensemble", ddof=1) / math.sqrt(self.n_ensembles)

    def summary(self) -> dict:
        """{"n_ensembles", "seeds", "mean": {...}, "sem": {...}} over the numeric summary entries
        (null where a member has no value, e.g. no collision seen)."""
        flats = [_flatten(r.summary()) for r in self.results]
        keys = [k for k in flats[0] if all(k in f and f[k] is not None for f in flats)]
        mean, sem = {}, {}
        for k in keys:
            x = np.array([f[k] for f in flats], dtype=float)
            mean[k] = float(x.mean())
            sem[k] = float(x.std(ddof=1) / math.sqrt(x.size))
        return {"n_ensembles": self.n_ensembles, "seeds": [r.config.seed for r in self.results],
                "mean": _unflatten(mean), "sem": _unflatten(sem)}

    def to_netcdf(self, path):
        """One file with the mean profiles (root) and their standard errors (group 'sem');
        root attributes format, summary_json, config_toml (first member) and metadata_json
        (ffs version, seeds, the members' ffs versions, UTC date)."""
        groups = self._groups()

        def write(tmp):
            _ncgroup.write(tmp, groups)
            _integrity.seal(tmp)
        return atomic_write(path, write)

    def _groups(self):
        """{group name: Group} of the file, "" the root."""
        mean, sem = _cf.decorate(self.profiles_mean), _cf.sem_attrs(_cf.decorate(self.profiles_sem), self.n_ensembles)
        cfg = self.results[0].config
        sem.attrs = {"Conventions": _cf.CONVENTIONS, "title": "standard errors of the ensemble mean"}
        metadata = {"ffs_version": package_version("ffs"), "seeds": [r.config.seed for r in self.results],
                    "member_ffs_versions": [r.metadata.get("ffs_version") for r in self.results],
                    "case": self.results[0].metadata.get("case"),
                    "members": [r.metadata.get("member") for r in self.results],
                    "seed_scheme": self.results[0].metadata.get("seed_scheme"),
                    "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
        run = _cf.run_attrs(cfg, self.results[0].metadata)
        run["seed"] = np.array([r.config.seed for r in self.results], dtype=np.int64)   # one per member
        mean.attrs = {**run, "n_members": np.int64(self.n_ensembles),
                      "format": "ffs.EnsembleResult/1", "summary_json": json.dumps(self.summary(), allow_nan=False),
                      "config_toml": self.results[0].config.to_toml(), "metadata_json": json.dumps(metadata)}
        return {"": Group.from_xarray(mean), "sem": Group.from_xarray(sem)}
