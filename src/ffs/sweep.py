"""``ffs sweep``: many cases and ensemble members, resumable.

Each (case, member) is one :class:`ffs.particles.runner.Task`: member k of a case runs with seed =
the case's seed + k (:func:`ffs.particles.ensemble_configs`) and is written to
``<out>/<stem>_seed<seed>.nc`` with a ``.summary.json`` beside it; the file's metadata carry
the case name. The runner (:func:`ffs.particles.runner.run_tasks`) skips the tasks whose file is
finished (same configuration hash and package version) and reruns the others; one failing
task does not stop the others, and the sweep raises :class:`SweepError` listing the failures
at the end.

No physics here: configurations come from :mod:`ffs.cases`, runs from the particles runner.
"""
from __future__ import annotations

import os

from ffs.particles import runner

from .cases import case_config, case_stem, expand_cases

__all__ = ["Task", "SweepError", "config_hash", "plan_sweep", "run_sweep", "stored_hash"]

#: One simulation of a sweep (the runner's task).
Task = runner.Task
#: Some tasks of a sweep failed; ``failures`` maps the output path to the error text.
SweepError = runner.RunError
config_hash = runner.config_hash
stored_hash = runner.stored_hash


def plan_sweep(cases, out_dir, ensembles=1, **overrides):
    """The tasks of a sweep (all of them, finished or not), validated before any work starts.

    Parameters
    ----------
    cases : str or list of str
        Case names or groups (:func:`ffs.cases.expand_cases`) or TOML paths.
    out_dir : str
        Output folder.
    ensembles : int
        Members per case (seeds seed, seed + 1, ...), >= 1.
    **overrides
        Passed to :func:`ffs.cases.case_config` for every case.

    Returns
    -------
    list of particles.runner.Task
    """
    if isinstance(ensembles, bool) or not isinstance(ensembles, int) or ensembles < 1:
        raise ValueError(f"ensembles must be an integer >= 1, got {ensembles!r}")
    names = expand_cases(cases)
    if not names:
        raise ValueError("cases: give at least one case")
    tasks = []
    for name in names:
        base = case_config(name, **dict(overrides))
        members = [base] if ensembles == 1 else runner.ensemble_configs(base, ensembles)
        for k, cfg in enumerate(members):
            path = os.path.join(os.fspath(out_dir), f"{case_stem(name)}_seed{cfg.seed}.nc")
            tasks.append(Task(cfg, path, case=name, member=k))
    return tasks


def run_sweep(cases, out_dir, processes=1, ensembles=1, progress=None, force=False, **overrides):
    """Run every (case, member) whose result file is not finished; return all result paths.

    Parameters
    ----------
    cases, ensembles, **overrides
        As :func:`plan_sweep`.
    out_dir : str
        Output folder (created).
    processes : int
        Worker processes (spawn context); 1 runs in this process. Results do not depend on it.
    progress : bool, optional
        Progress bar over the particle steps (default: when stderr is a terminal).
    force : bool
        Redo finished tasks too.

    Returns
    -------
    list of str
        The result files of all tasks, in plan order.

    Raises
    ------
    SweepError
        After all other tasks finished, when some failed.
    """
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
        raise ValueError(f"processes must be an integer >= 1, got {processes!r}")
    tasks = plan_sweep(cases, out_dir, ensembles, **overrides)
    os.makedirs(out_dir, exist_ok=True)
    runner.run_tasks(tasks, processes=processes, progress=progress, force=force, keep_going=True,
                     desc="ffs sweep")
    return [t.path for t in tasks]
