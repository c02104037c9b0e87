"""``ffs run``: one configuration, or an ensemble of members, through the particles runner.

A configuration is a TOML file, ``default`` (an alias of ``table1:13``) or a
Table-1 case (``table1:13``, ``table1:13:laminar``; :mod:`ffs.cases`). Member k goes to
``<out>/<stem>_member<k>.nc`` (k = 0 for a single run), with the seed drawn from (the
configuration's seed, the case name, k) (:func:`ffs.particles.run.seeds.member_seed`); with
``ensembles`` K >= 2 their mean and standard error go to ``<out>/<stem>_ensemble.nc``. Each
``.nc`` has a ``.summary.json`` beside it. These are the files and seeds of ``ffs sweep``, so
either command keeps the members the other finished
(:func:`ffs.batch.tasks.is_finished`).

A member whose configuration sets ``[run] checkpoint_every`` writes checkpoints to
``<out>/<stem>_member<k>.checkpoint.npz``; a rerun goes on from them by itself (one of
another configuration or version is discarded), ``resume=True`` (``--resume``) insists (a
checkpoint that cannot continue its member is an error), and ``force`` starts afresh. The
result is that of a run never stopped, bit for bit.
"""
from __future__ import annotations

import os

from ffs import particles
from ffs.batch import outputs
from ffs.batch import tasks as runner
from ffs.particles import convert
from ffs.particles.files import write_json

from .cases import apply_overrides, canonical_case, case_config, case_stem
from .sweep import case_name, stop_names

__all__ = ["resolve_config", "run_config"]


def resolve_config(name, **overrides):
    """(SimulationConfig, file stem) of a TOML path, ``default`` (= ``table1:13``) or a
    ``table1:N[:variant]`` case, with ``--set`` overrides (:func:`ffs.cases.apply_overrides`)."""
    if name.startswith("table1:") or name == "default":
        return case_config(name, **overrides), case_stem(name)
    cfg = apply_overrides(particles.SimulationConfig.from_toml_file(name), **overrides)
    return cfg, os.path.splitext(os.path.basename(name))[0]


def _report(outcome, echo):
    t = outcome.task
    if outcome.status == "kept":
        echo(f"kept {t.path} (same configuration and ffs version; --force reruns it)")
    elif outcome.status == "ran":
        echo(f"wrote {t.path}")
        echo(f"wrote {t.summary_path}")
        if t.trajectory_path is not None:
            echo(f"wrote {t.trajectory_path}")


def run_config(config, out_dir, ensembles=1, workers=0, seed=None, force=False, progress=None, echo=print,
               scheduler=None, overrides=None, resume=None):
    """Run a configuration (or an ensemble of it) into ``out_dir``; returns the files written or kept.

    Parameters
    ----------
    config : str
        TOML path, ``default`` or a Table-1 case name (:func:`resolve_config`).
    out_dir : str
        Output folder (created once the configuration is valid).
    ensembles : int
        Members, >= 1.
    workers : int
        0 (default): in this process; N >= 1: a Dask LocalCluster of N workers. Results do not
        depend on it.
    seed : int, optional
        Replaces the configuration's seed (the base seed of the members).
    force : bool
        Rerun members whose file is finished, and every member from the start.
    progress : bool, optional
        Progress bar (default: on a terminal).
    echo : callable
        Called with one line per file written or kept.
    scheduler : str, optional
        Address of a running Dask scheduler to submit to.
    overrides : dict, optional
        Configuration fields to change (``--set``; :func:`ffs.cases.apply_overrides`).
    resume : bool, optional
        Checkpoints: None (default) continues each unfinished member from its checkpoint when
        it is of the same configuration and ffs version (others are discarded); True
        continues from every checkpoint and refuses one that cannot continue its member
        (``--resume``); False starts afresh (:func:`ffs.batch.tasks.run_tasks`).

    Returns
    -------
    list of str
    """
    cfg, stem = resolve_config(config, **(overrides or {}))  # a bad file stops here, before any output
    if seed is not None:
        cfg = cfg.replace(seed=seed)
    ensembles = convert.count("--ensembles", ensembles)
    workers = runner.check_workers(workers)
    out_dir = os.fspath(out_dir)
    case = case_name(canonical_case(config))
    tasks = runner.member_tasks(cfg, ensembles, case, out_dir, stem)
    ens_paths = [runner.ensemble_path(out_dir, stem)]
    ens_paths.append(runner.summary_path(ens_paths[0]))
    with outputs.output_lock([t.path for t in tasks] + (ens_paths if ensembles > 1 else [])), \
            stop_names(case, tasks):  # checks, locks
        outcomes = runner.run_tasks(tasks, workers=workers, progress=progress, force=force, scheduler=scheduler,
                                    on_done=lambda o: _report(o, echo), desc="ffs run", resume=resume)
        paths = [t.path for t in tasks]
        if ensembles > 1:
            ens = particles.EnsembleResult([o.result() for o in outcomes])
            paths.append(ens.to_netcdf(ens_paths[0]))
            echo(f"wrote {paths[-1]}")
            paths.append(write_json(ens_paths[1], ens.summary()))
            echo(f"wrote {paths[-1]}")
    return paths

