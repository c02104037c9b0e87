"""``ffs sweep``: many cases and ensemble members, resumable, on Dask distributed.

Each (case, member) is one :class:`ffs.batch.tasks.Task`. Member k of a case runs with the
seed drawn from (the case's seed, the case name, k) by :func:`ffs.particles.run.seeds.member_seed`
and is written to ``<out>/<stem>_member<k>.nc`` with a ``.summary.json`` beside it, for one
member as for many (the files of ``ffs run``); the file's metadata carry the case name and the
member index. The case name is ``table1:N[:variant]`` for a Table-1 case and the file stem for
a TOML file. The runner (:func:`ffs.batch.tasks.run_tasks`) skips the tasks whose file is
finished (same configuration hash and package version) and runs the others in this process
(``workers=0``, the default here), on a Dask LocalCluster (``workers=N``) or on a running
scheduler (``scheduler=ADDRESS``); one failing task does not stop the others, and the sweep
raises :class:`ffs.batch.tasks.RunError` listing the failures at the end.

No physics here: configurations come from :mod:`ffs.cases`, runs from the particles runner.
"""
from __future__ import annotations

import contextlib
import os

from ffs.batch import tasks as runner
from ffs.particles import convert

from .cases import case_config, case_stem, expand_cases

__all__ = ["case_name", "plan_sweep", "run_sweep", "stop_names"]


def case_name(name):
    """The name a case's members are stored and seeded under: ``table1:N[:variant]`` (without
    ``:turbulent``), or the stem of a TOML file (``runs/hot.toml`` -> ``hot``)."""
    s = os.fspath(name) if isinstance(name, os.PathLike) else str(name).strip()
    if s.startswith("table1:"):
        return s[: -len(":turbulent")] if s.endswith(":turbulent") else s
    return case_stem(s)


def plan_sweep(cases, out_dir, ensembles=1, **overrides):
    """The tasks of a sweep (all of them, finished or not), validated before any work starts.

    Parameters
    ----------
    cases : str or list of str
        Case names or groups (:func:`ffs.cases.expand_cases`) or TOML paths.
    out_dir : str
        Output folder.
    ensembles : int
        Members per case (:func:`ffs.particles.run.seeds.member_seed`), >= 1.
    **overrides
        Passed to :func:`ffs.cases.case_config` for every case.

    Returns
    -------
    list of particles.runner.Task
    """
    ensembles = convert.count("ensembles", ensembles)
    names = expand_cases(cases)
    if not names:
        raise ValueError("cases: give at least one case")
    tasks, seen = [], {}
    for name in names:
        stem = case_stem(name)
        if stem in seen:
            raise ValueError(f"cases: {name!r} and {seen[stem]!r} would write the same files ({stem}_member*.nc)")
        seen[stem] = name
        base = case_config(name, **dict(overrides))
        tasks += runner.member_tasks(base, ensembles, case_name(name), out_dir, stem)
    return tasks


def run_sweep(cases, out_dir, workers=0, ensembles=1, progress=None, force=False, scheduler=None, client=None,
              **overrides):
    """Run every (case, member) whose result file is not finished; return all result paths.

    Parameters
    ----------
    cases, ensembles, **overrides
        As :func:`plan_sweep`.
    out_dir : str
        Output folder (created); shared by all machines when the workers are remote.
    workers : int
        0 (default): in this process; N >= 1: a Dask LocalCluster of N single-threaded workers.
        Results do not depend on it.
    progress : bool, optional
        Progress bar over the runs (default: when stderr is a terminal).
    force : bool
        Redo finished tasks too.
    scheduler : str, optional
        Address of a running Dask scheduler to submit to (``tcp://host:8786``).
    client : distributed.Client, optional
        A connected client to submit to (left open).

    Returns
    -------
    list of str
        The result files of all tasks, in plan order.

    Raises
    ------
    ffs.batch.tasks.RunError
        After all other tasks finished, when some failed.
    """
    workers = runner.check_workers(workers)
    tasks = plan_sweep(cases, out_dir, ensembles, **overrides)
    os.makedirs(out_dir, exist_ok=True)
    with stop_names(" ".join(expand_cases(cases)), tasks):
        runner.run_tasks(tasks, workers=workers, progress=progress, force=force, keep_going=True,
                         desc="ffs sweep", scheduler=scheduler, client=client)
    return [t.path for t in tasks]


@contextlib.contextmanager
def stop_names(case, tasks):
    """A stop by a signal (KeyboardInterrupt, or Interrupted of ffs.particles.run.interrupt)
    leaves with ``case`` and ``checkpoints``, the checkpoint files of ``tasks`` a rerun goes on from."""
    try:
        yield
    except BaseException as err:
        if isinstance(err, KeyboardInterrupt) or hasattr(err, "signum"):
            err.case = case
            err.checkpoints = [t.checkpoint_path for t in tasks
                               if t.checkpoint_path is not None and os.path.exists(t.checkpoint_path)]
        raise
