"""CF-1.10 attributes of the result files: the table lives in :mod:`ffs.theory.cf` (shared with
``ffs.kinetic``); here the attributes that need a run: its configuration, the ensemble's standard errors.
"""
from __future__ import annotations

import numpy as np

from ffs.theory.cf import CONVENTIONS, attrs_for, decorate

__all__ = ["CONVENTIONS", "attrs_for", "decorate", "run_attrs", "sem_attrs"]


def sem_attrs(sem, n_members):
    """The attributes of an ensemble's standard errors: each long_name prefixed (in place)."""
    for name in list(sem.data_vars):
        base = attrs_for(name).get("long_name") or sem[name].attrs.get("long_name", name)
        sem[name].attrs["long_name"] = f"standard error of the mean over {n_members} members of: {base}"
    return sem


def run_attrs(cfg, metadata):
    """Numeric root attributes: seed, tau_v, n_particles, diameter, volume_fraction and the
    Table-1 run number of the metadata (0 when it names none), with its case name as text."""
    return {"Conventions": CONVENTIONS, "case": str(metadata.get("case") or ""),
            "table1_run": np.int64(metadata.get("table1_run", 0)),
            "seed": np.int64(cfg.seed), "tau_v": float(cfg.tau_v), "n_particles": np.int64(cfg.n_particles),
            "diameter": float(cfg.diameter), "volume_fraction": float(cfg.phi)}
