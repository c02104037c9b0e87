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
from ffs.particles import outputs, runner
from ffs.particles.results import write_json

from .cases import case_config, case_stem

__all__ = ["resolve_config", "run_config"]


def resolve_config(name):
    """(SimulationConfig, file stem) of a TOML path, ``default`` or a ``table1:N[:variant]`` case."""
    if name.startswith("table1:"):
        return case_config(name), case_stem(name)
    if name == "default":
        return particles.SimulationConfig.from_toml(particles.default_config_path()), "default"
    return particles.SimulationConfig.from_toml_file(name), os.path.splitext(os.path.basename(name))[0]


def _report(outcome, echo):
    t = outcome.task
    if outcome.status == "kept":
        echo(f"kept {t.path} (same configuration and ffs version; --force reruns it)")
    elif outcome.status == "ran":
        echo(f"wrote {t.path}")
        echo(f"wrote {t.summary_path}")


def run_config(config, out_dir, ensembles=1, processes=1, seed=None, force=False, progress=None, echo=print):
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
    cfg, stem = resolve_config(config)  # a bad file stops here, before any output
    if seed is not None:
        cfg = cfg.replace(seed=seed)
    if ensembles < 1:
        raise ValueError(f"--ensembles must be >= 1, got {ensembles}")
    if processes < 1:
        raise ValueError(f"--processes must be >= 1, got {processes}")
    out_dir = os.fspath(out_dir)
    if ensembles == 1:
        tasks = [runner.Task(cfg, os.path.join(out_dir, stem + ".nc"))]
    else:
        tasks = [runner.Task(m, os.path.join(out_dir, f"{stem}_seed{m.seed}.nc"))
                 for m in runner.ensemble_configs(cfg, ensembles)]
    ens_paths = [os.path.join(out_dir, stem + s) for s in ("_ensemble.nc", "_ensemble.summary.json")]
    with outputs.output_lock([t.path for t in tasks] + (ens_paths if ensembles > 1 else [])):  # checks, locks
        outcomes = runner.run_tasks(tasks, processes=processes, progress=progress, force=force,
                                    on_done=lambda o: _report(o, echo), desc="ffs run")
        paths = [t.path for t in tasks]
        if ensembles > 1:
            ens = particles.EnsembleResult([o.result() for o in outcomes])
            paths.append(ens.to_netcdf(ens_paths[0]))
            echo(f"wrote {paths[-1]}")
            paths.append(write_json(ens_paths[1], ens.summary()))
            echo(f"wrote {paths[-1]}")
    return paths
