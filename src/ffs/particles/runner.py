"""Run many simulations: one runner and one rule for "finished?", used by every caller.

A :class:`Task` is one configuration and, optionally, the result file it goes to. The runner
:func:`run_tasks` takes a list of tasks and gives back one :class:`Outcome` per task, in
order, running the unfinished ones in this process or in worker processes; a progress bar
counts particle steps. ``ffs run``, ``ffs sweep``, ``ffs reproduce`` and
:func:`run_ensemble` all go through it.

The rule for "finished": a task with a path is finished when that file exists, its payload
checksum holds, and the configuration hash stored in its metadata equals :func:`config_hash`
of the task's configuration, the SHA-256 of the configuration's TOML text, of the flow's
tables (so a changed profile file is a changed configuration) and of the package version. A
file of another configuration, of another version, a damaged one or one that cannot be read
is redone; a missing or damaged ``.summary.json`` beside a finished file is written again
from the file. Files are written by :meth:`SimulationResult.to_netcdf` (temporary name, then
rename), so a file with the final name is always complete. While :func:`run_tasks` runs, it
holds the lock of each output folder (:mod:`ffs.particles.outputs`).

Results do not depend on the number of processes (counter-based random numbers). Worker
processes use the spawn context; numba's caches are shared through ``cache=True``.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
from dataclasses import dataclass, field

from . import _integrity
from .config import SimulationConfig
from .outputs import locked_outputs
from ._io import package_version as _package_version
from ._progress import progress_bar
from .params import SEED_LIMIT
from .results import EnsembleResult, SimulationResult, write_json
from .simulate import simulate

__all__ = ["Task", "Outcome", "RunError", "config_hash", "stored_identity", "stored_hash", "is_finished",
           "run_task", "run_tasks", "run_members", "ensemble_configs", "run_ensemble"]


def package_version():
    """The ffs version that identifies result files (the ``ffs_version`` of their metadata)."""
    return _package_version("ffs")


def config_hash(cfg):
    """SHA-256 (hex) of the configuration's TOML text, its flow's tables (the content of a
    profile file, not only its path) and the package version: what identifies a finished
    result file."""
    h = hashlib.sha256(f"{cfg.to_toml()}\n# ffs {package_version()}\n".encode("utf-8"))
    for table in cfg.flow.tables():
        h.update(repr(table.shape).encode("ascii") + table.astype("<f8").tobytes())
    return h.hexdigest()


def stored_identity(path):
    """(configuration hash, ffs version) stored in a result file's metadata, read without
    loading the file; (None, None) when the file is absent, damaged or not a result."""
    try:
        import h5py

        with h5py.File(os.fspath(path), "r") as f:
            meta = f.attrs.get("metadata_json")
        if isinstance(meta, bytes):
            meta = meta.decode("utf-8")
        meta = json.loads(meta) if meta is not None else {}
        return meta.get("config_sha256"), meta.get("ffs_version")
    except Exception:  # noqa: BLE001 - a damaged or foreign file is simply redone
        return None, None


def stored_hash(path):
    """The configuration hash stored in a result file's metadata, or None."""
    return stored_identity(path)[0]


@dataclass(frozen=True)
class Task:
    """One simulation: its configuration, and where its result goes.

    Attributes
    ----------
    config : SimulationConfig
    path : str, optional
        Result file (``.nc``); a ``.summary.json`` is written beside it. None: the result is
        returned, nothing is written and nothing is kept.
    case : str, optional
        A case name stored in the file's metadata and summary (``ffs report`` groups by it),
        with ``member``, the index of the member within its case.
    """
    config: SimulationConfig
    path: str | None = None
    case: str | None = None
    member: int | None = None

    def __post_init__(self):
        if not isinstance(self.config, SimulationConfig):
            raise TypeError(f"config must be a SimulationConfig, got {type(self.config).__name__}")
        if self.path is not None:
            object.__setattr__(self, "path", os.fspath(self.path))

    @functools.cached_property
    def sha256(self):
        """:func:`config_hash` of the configuration."""
        return config_hash(self.config)

    @property
    def cost(self):
        """Particle steps, warm-up included."""
        c = self.config
        return c.n_particles * (c.warmup_steps + c.sample_steps)

    @property
    def summary_path(self):
        return None if self.path is None else os.path.splitext(self.path)[0] + ".summary.json"

    @property
    def label(self):
        return self.path if self.path is not None else f"seed {self.config.seed}"


def is_finished(task):
    """The one "finished?" rule: the task's file exists, holds the task's :func:`config_hash`
    and its payload checksum holds. A finished file's summary is written again when it is
    missing or differs from the one stored in the file."""
    finished = (task.path is not None and os.path.isfile(task.path) and stored_hash(task.path) == task.sha256
                and _integrity.is_intact(task.path))
    if finished:
        _repair_summary(task)
    return finished


def _stored_summary(path):
    """The summary a result file's ``.summary.json`` holds: the file's summary_json, with its
    case when it has one (as :func:`run_task` writes it)."""
    import h5py

    with h5py.File(path, "r") as f:
        summary = json.loads(f.attrs["summary_json"])
        meta = json.loads(f.attrs["metadata_json"])
    if meta.get("case") is not None:
        summary["case"] = meta["case"]
    return summary


def _repair_summary(task):
    expected = _stored_summary(task.path)
    try:
        with open(task.summary_path) as fh:
            if json.load(fh) == expected:
                return
    except (OSError, ValueError):
        pass
    write_json(task.summary_path, expected)


@dataclass
class Outcome:
    """What became of one task: ``status`` is "kept" (finished before), "ran" or "failed"."""
    task: Task
    status: str
    error: str | None = None
    _result: SimulationResult | None = field(default=None, repr=False)

    def result(self):
        """The SimulationResult (read from the task's file when it is not in memory)."""
        if self._result is None:
            if self.status == "failed" or self.task.path is None:
                raise RuntimeError(f"{self.task.label}: no result ({self.error})")
            self._result = SimulationResult.from_netcdf(self.task.path)
        return self._result


class RunError(RuntimeError):
    """Some tasks failed; ``failures`` maps each task's label (its path) to the error text."""

    def __init__(self, failures):
        self.failures = dict(failures)
        lines = "\n".join(f"  {p}: {e}" for p, e in self.failures.items())
        super().__init__(f"{len(self.failures)} task(s) failed:\n{lines}")


def run_task(task):
    """Simulate one task; with a path, stamp the hash (and case) into the metadata and write the
    result file and its summary. Returns the result (in worker processes: None when written)."""
    res = simulate(task.config, progress=False)
    if task.path is None:
        return res
    res.metadata["config_sha256"] = task.sha256
    summary = res.summary()
    if task.case is not None:
        res.metadata["case"] = task.case
        res.metadata["member"] = task.member
        summary["case"] = task.case
    res.to_netcdf(task.path)
    write_json(task.summary_path, summary)
    return res


def _run_in_worker(task):
    res = run_task(task)
    return res if task.path is None else None


def _run_serial(todo, finish):
    for i, t in todo:
        try:
            res = run_task(t)
        except Exception as err:  # noqa: BLE001 - collected by finish
            finish(i, None, err)
        else:
            finish(i, res, None)


def _run_pool(todo, processes, finish):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=min(processes, len(todo)),
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(_run_in_worker, t): i for i, t in todo}
        try:
            for fut in as_completed(futures):
                err = fut.exception()
                finish(futures[fut], None if err else fut.result(), err)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


@locked_outputs
def run_tasks(tasks, processes=1, progress=None, force=False, keep_going=False, on_done=None, desc="ffs runs"):
    """Run every task that is not finished; one Outcome per task, in the order of ``tasks``.

    Parameters
    ----------
    tasks : sequence of Task
    processes : int
        Worker processes (spawn context); 1 runs in this process. Results do not depend on it.
    progress : bool, optional
        Progress bar over the particle steps to run (default: on a terminal, after 2 s).
    force : bool
        Run finished tasks too.
    keep_going : bool
        When a task fails: False raises its error at once (no new task starts); True runs
        the others and raises :class:`RunError` listing the failures at the end.
    on_done : callable, optional
        Called as ``on_done(outcome)`` when a task is kept, has run, or failed.
    desc : str
        Label of the progress bar.

    Returns
    -------
    list of Outcome
    """
    tasks = list(tasks)
    for t in tasks:
        if not isinstance(t, Task):
            raise TypeError(f"tasks must hold Task objects, got {type(t).__name__}")
    if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
        raise ValueError(f"processes must be an integer >= 1, got {processes!r}")
    outcomes = [None] * len(tasks)
    todo = []
    for i, t in enumerate(tasks):
        if not force and is_finished(t):
            outcomes[i] = Outcome(t, "kept")
            if on_done is not None:
                on_done(outcomes[i])
        else:
            todo.append((i, t))
    todo.sort(key=lambda it: -it[1].cost)  # largest first: the pool ends sooner
    bar = progress_bar(sum(t.cost for _, t in todo), progress if todo else False,
                        f"{desc} ({len(todo)} runs)", unit="pstep")
    failures = {}

    def finish(i, res, err):
        t = tasks[i]
        if err is not None:
            if not keep_going:
                raise err
            failures[t.label] = f"{type(err).__name__}: {err}"
        outcomes[i] = Outcome(t, "failed" if err is not None else "ran",
                              None if err is None else failures[t.label], res)
        if bar is not None:
            bar.update(t.cost)
        if on_done is not None:
            on_done(outcomes[i])

    try:
        if processes == 1 or len(todo) <= 1:
            _run_serial(todo, finish)
        else:
            _run_pool(todo, processes, finish)
    finally:
        if bar is not None:
            bar.close()
    if failures:
        raise RunError(failures)
    return outcomes


def run_members(configs, processes: int = 1, progress=None, on_result=None) -> list:
    """Simulate several configurations (nothing written); the results in the order of ``configs``.

    ``on_result(index, result)`` is called as each one is done. See :func:`run_tasks`.
    """
    tasks = [Task(c) for c in configs]
    index = {id(t): i for i, t in enumerate(tasks)}

    def done(outcome):
        if on_result is not None:
            on_result(index[id(outcome.task)], outcome.result())

    return [o.result() for o in run_tasks(tasks, processes=processes, progress=progress,
                                          on_done=done, desc="ffs members")]


def ensemble_configs(cfg: SimulationConfig, n_ensembles: int) -> list:
    """The member configurations of an ensemble: seeds cfg.seed, cfg.seed + 1, ..."""
    if not isinstance(cfg, SimulationConfig):
        raise TypeError(f"cfg must be a SimulationConfig, got {type(cfg).__name__}")
    if isinstance(n_ensembles, bool) or not isinstance(n_ensembles, int) or n_ensembles < 2:
        raise ValueError(f"n_ensembles must be an integer >= 2, got {n_ensembles!r}")
    if cfg.seed + n_ensembles > SEED_LIMIT:
        raise ValueError(f"n_ensembles: seeds {cfg.seed} .. {cfg.seed + n_ensembles - 1} reach {SEED_LIMIT}")
    return [cfg.replace(seed=cfg.seed + k) for k in range(n_ensembles)]


def run_ensemble(cfg: SimulationConfig, n_ensembles: int, processes: int = 1, progress=None) -> EnsembleResult:
    """Run ``n_ensembles`` independent simulations with seeds cfg.seed, cfg.seed + 1, ...

    Parameters
    ----------
    cfg : SimulationConfig
    n_ensembles : int
        Number of members, >= 2 (the standard error needs two).
    processes : int
        Worker processes (1: run in this process). Results do not depend on it.
    progress : bool, optional
        Progress bar (default: when stderr is a terminal).

    Returns
    -------
    EnsembleResult
        ``.results`` in seed order, ``.profiles_mean``, ``.profiles_sem``, ``.summary()``.
    """
    return EnsembleResult(run_members(ensemble_configs(cfg, n_ensembles), processes=processes, progress=progress))
