"""``ffs run``: one configuration, or an ensemble of seeds, through the particles runner.

A configuration is a TOML file, ``default`` (the packaged example, run 13 of Table 1) or a
Table-1 case (``table1:13``, ``table1:13:laminar``; :mod:`ffs.cases`). One run is written to
``<out>/<stem>.nc``; with ``ensembles`` K >= 2 the members go to ``<out>/<stem>_seed<seed>.nc``
(seeds seed, seed + 1, ...) and their mean and standard error to ``<out>/<stem>_ensemble.nc``.
Each ``.nc`` has a ``.summary.json`` beside it. Members whose file is finished are kept
(:func:`ffs.particles.runner.is_finished`, the rule ``ffs sweep`` uses too).
"""
from __future__ import annotations

import os

from ffs import particles
from ffs.particles import runner
from ffs.particles.results import write_json

from .cases import apply_overrides, canonical_case, case_config, case_stem

__all__ = ["resolve_config", "run_config"]


def resolve_config(name, **overrides):
    """(SimulationConfig, file stem) of a TOML path, ``default`` (= ``table1:13``) or a
    ``table1:N[:variant]`` case, with ``--set`` overrides (:func:`ffs.cases.apply_overrides`)."""
    if name.startswith("table1:") or name == "default":
        return case_config(name, **overrides), case_stem(name)
    cfg = apply_overrides(particles.SimulationConfig.from_toml(name), **overrides)
    return cfg, os.path.splitext(os.path.basename(name))[0]


def _report(outcome, echo):
    t = outcome.task
    if outcome.status == "kept":
        echo(f"kept {t.path} (same configuration and ffs version; --force reruns it)")
    elif outcome.status == "ran":
        echo(f"wrote {t.path}")
        echo(f"wrote {t.summary_path}")


def run_config(config, out_dir, ensembles=1, processes=1, seed=None, force=False, progress=None, echo=print,
               overrides=None):
    """Run a configuration (or an ensemble of it) into ``out_dir``; returns the files written or kept.

    Parameters
    ----------
    config : str
        TOML path, ``default`` or a Table-1 case name (:func:`resolve_config`).
    out_dir : str
        Output folder (created once the configuration is valid).
    ensembles : int
        Members (seeds seed, seed + 1, ...), >= 1.
    processes : int
        Worker processes, >= 1. Results do not depend on it.
    seed : int, optional
        Replaces the configuration's seed.
    force : bool
        Rerun members whose file is finished.
    progress : bool, optional
        Progress bar (default: on a terminal).
    echo : callable
        Called with one line per file written or kept.

    Returns
    -------
    list of str
    """
    cfg, stem = resolve_config(config, **(overrides or {}))  # a bad file stops here, before any output
    case = canonical_case(config)
    if seed is not None:
        cfg = cfg.replace(seed=seed)
    if ensembles < 1:
        raise ValueError(f"--ensembles must be >= 1, got {ensembles}")
    if processes < 1:
        raise ValueError(f"--processes must be >= 1, got {processes}")
    out_dir = os.fspath(out_dir)
    if ensembles == 1:
        tasks = [runner.Task(cfg, os.path.join(out_dir, stem + ".nc"), case=case, member=0)]
    else:
        tasks = [runner.Task(m, os.path.join(out_dir, f"{stem}_seed{m.seed}.nc"), case=case, member=k)
                 for k, m in enumerate(runner.ensemble_configs(cfg, ensembles))]
    os.makedirs(out_dir, exist_ok=True)
    outcomes = runner.run_tasks(tasks, processes=processes, progress=progress, force=force,
                                on_done=lambda o: _report(o, echo), desc="ffs run")
    paths = [t.path for t in tasks]
    if ensembles > 1:
        ens = particles.EnsembleResult([o.result() for o in outcomes])
        paths.append(ens.to_netcdf(os.path.join(out_dir, stem + "_ensemble.nc")))
        echo(f"wrote {paths[-1]}")
        paths.append(write_json(os.path.join(out_dir, stem + "_ensemble.summary.json"), ens.summary()))
        echo(f"wrote {paths[-1]}")
    return paths
