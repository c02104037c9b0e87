"""Run many simulations: one runner and one rule for "finished?", used by every caller.

A :class:`Task` is one member run: a configuration, optionally the result file it goes to,
and the case and member index it belongs to. The runner :func:`run_tasks` takes a list of
tasks and gives back one :class:`Outcome` per task, in order. It runs the unfinished ones in
this process (``workers=0``) or on Dask distributed (:mod:`ffs.batch.cluster`): a
LocalCluster of ``workers`` single-threaded worker processes, an existing scheduler
(``scheduler=ADDRESS``) or a given ``distributed.Client``. ``ffs run``, ``ffs sweep``,
``ffs reproduce`` and :func:`run_ensemble` all go through it. A progress bar counts the runs
done, failed and left.

Member seeds (scheme :data:`SEED_SCHEME`): member k of a case runs with the seed drawn by
``numpy.random.SeedSequence([base seed, case key, k])``, the case key being the first 8
bytes of the SHA-256 of the case name (:func:`case_key`); so two cases, or two members,
never share a random stream, and member 0 is the same whatever the number of members.
Member k of a case with file stem S is written to ``<out>/S_member<k>.nc``
(:func:`member_path`), the ensemble aggregate to ``<out>/S_ensemble.nc``.

The rule for "finished": a task with a path is finished when that file exists, its payload
checksum holds, and the configuration hash stored in its metadata equals :func:`config_hash`
of the task's configuration, the SHA-256 of the configuration's TOML text, of the flow's
tables (so a changed profile file is a changed configuration) and of the package version. A
file of another configuration, of another version, a damaged one or one that cannot be read
is redone; a missing or damaged ``.summary.json`` beside a finished file is written again
from the file. Files are written by :meth:`SimulationResult.to_netcdf` (temporary name, then
rename), so a file with the final name is always complete. While :func:`run_tasks` runs, it
holds the lock of each output folder (:mod:`ffs.batch.outputs`).
On Dask, the worker that ran a task writes its file, so the output folder must be shared by
the machines; a task without a path returns its result to the caller.

Checkpoints: a task with a path whose configuration sets ``checkpoint_every`` writes
checkpoints to ``<stem>.checkpoint.npz`` beside its file (:mod:`ffs.particles.run.checkpoint`);
a rerun goes on from there (``resume`` of :func:`run_tasks`), with the result of a run never
stopped, bit for bit, and the checkpoint is removed once the result file is written.
``checkpoint_every`` is left out of the configuration hash: it changes no result.

Results do not depend on where they run (counter-based random numbers): serially, on one
or two local workers or on a remote cluster, files are identical apart from timing fields.
"""
from __future__ import annotations

import functools
import hashlib
import json
import os
from dataclasses import dataclass, field

import numpy as np

from ffs.particles._files import integrity as _integrity
from ffs.particles.run import checkpoint as checkpoint_io
from ffs.particles.run.config import SimulationConfig
from .outputs import locked_outputs, remove_stale_temporaries
from ffs.particles._files.io import package_version as _package_version
from ffs.particles.run.progress import progress_bar
from ffs.particles.engine.params import SEED_LIMIT
from ffs.particles.run.results import EnsembleResult, SimulationResult, write_json
from ffs.particles.run.simulate import simulate

__all__ = ["Task", "Outcome", "RunError", "config_hash", "stored_identity", "stored_hash", "is_finished",
           "run_task", "run_tasks", "run_members", "ensemble_configs", "run_ensemble", "case_key", "member_seed",
           "member_path", "ensemble_path", "member_tasks", "resolve_workers", "run_on_worker", "SEED_SCHEME",
           "METADATA_VERSION"]

#: How member seeds are drawn; stored in every member file's metadata as ``seed_scheme``.
SEED_SCHEME = "ffs.member-seed/1: SeedSequence([base_seed, case_key, member]), first uint64 >> 1"
#: Version of the metadata of member files: 2 adds case_key, member, base_seed and seed_scheme
#: (1: member k ran with seed base_seed + k).
METADATA_VERSION = 2


def package_version():
    """The ffs version that identifies result files (the ``ffs_version`` of their metadata)."""
    return _package_version("ffs")


def config_hash(cfg):
    """SHA-256 (hex) of the configuration's TOML text (``checkpoint_every`` left out: results
    do not depend on it), its flow's tables (the content of a profile file, not only its path)
    and the package version: what identifies a finished result file."""
    return checkpoint_io.config_hash(cfg, package_version())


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
        with ``member``, the index of the member within its case, and ``base_seed``, the seed
        the member's seed was drawn from (:func:`member_seed`).
    """
    config: SimulationConfig
    path: str | None = None
    case: str | None = None
    member: int | None = None
    base_seed: int | None = None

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
    def checkpoint_path(self):
        """``<stem>.checkpoint.npz`` beside the result file (:mod:`ffs.particles.run.checkpoint`)."""
        return None if self.path is None else os.path.splitext(self.path)[0] + ".checkpoint.npz"

    @property
    def label(self):
        if self.path is not None:
            return self.path
        return f"{self.case} member {self.member}" if self.case is not None else f"seed {self.config.seed}"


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
    return _with_identity(summary, meta)


def _with_identity(summary, meta):
    """The summary of a result file: the result's summary with the case and member of its
    metadata (the file's .summary.json)."""
    if meta.get("case") is not None:
        summary.update(case=meta["case"], member=meta.get("member"))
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


def case_key(case):
    """The stable 64-bit integer key of a case name: the first 8 bytes (big-endian) of the
    SHA-256 of its UTF-8 text; the same on every machine and in every Python run."""
    if not isinstance(case, str) or not case:
        raise ValueError(f"case must be a non-empty string, got {case!r}")
    return int.from_bytes(hashlib.sha256(case.encode("utf-8")).digest()[:8], "big")


def member_seed(base_seed, case, member):
    """The seed of member ``member`` of case ``case`` (scheme :data:`SEED_SCHEME`): the first
    64-bit word of ``SeedSequence([base_seed, case_key(case), member])``, halved into [0, 2**63)."""
    if isinstance(base_seed, bool) or not isinstance(base_seed, (int, np.integer)) or not 0 <= base_seed < SEED_LIMIT:
        raise ValueError(f"base_seed must be an integer in [0, 2**63), got {base_seed!r}")
    if isinstance(member, bool) or not isinstance(member, (int, np.integer)) or member < 0:
        raise ValueError(f"member must be an integer >= 0, got {member!r}")
    words = np.random.SeedSequence([int(base_seed), case_key(case), int(member)]).generate_state(1, dtype=np.uint64)
    return int(words[0]) >> 1


def _key_name(cfg, case):
    """The text a case key is drawn from: the case name, or for an unnamed configuration its
    TOML text with the seed set to 0."""
    return case if case is not None else cfg.replace(seed=0).to_toml()


def member_path(out_dir, stem, member):
    """``<out_dir>/<stem>_member<member>.nc``: the file of one member, whatever the number of members."""
    return os.path.join(os.fspath(out_dir), f"{stem}_member{int(member)}.nc")


def ensemble_path(out_dir, stem):
    """``<out_dir>/<stem>_ensemble.nc``: the mean and standard error over the members of a case."""
    return os.path.join(os.fspath(out_dir), f"{stem}_ensemble.nc")


def ensemble_configs(cfg: SimulationConfig, n_ensembles: int, case=None) -> list:
    """The member configurations of a case: member k gets :func:`member_seed` (cfg.seed, case, k).

    ``case`` names the case (``table1:13``, a TOML file's stem); None keys the members on the
    configuration's TOML text with the seed set to 0.
    """
    if not isinstance(cfg, SimulationConfig):
        raise TypeError(f"cfg must be a SimulationConfig, got {type(cfg).__name__}")
    if isinstance(n_ensembles, bool) or not isinstance(n_ensembles, int) or n_ensembles < 1:
        raise ValueError(f"n_ensembles must be an integer >= 1, got {n_ensembles!r}")
    name = _key_name(cfg, case)
    return [cfg.replace(seed=member_seed(cfg.seed, name, k)) for k in range(n_ensembles)]


def member_tasks(cfg, n_members, case=None, out_dir=None, stem=None):
    """The tasks of the ``n_members`` members of a case, with their files under ``out_dir``
    (:func:`member_path` of ``stem``) or, without ``out_dir``, kept in memory."""
    if out_dir is not None and not stem:
        raise ValueError("stem: give the file stem of the case's members")
    configs = ensemble_configs(cfg, n_members, case)
    return [Task(c, None if out_dir is None else member_path(out_dir, stem, k), case=case, member=k,
                 base_seed=cfg.seed) for k, c in enumerate(configs)]


def _stamp(res, task):
    """The task's identity in the result's metadata: case, member and how its seed was drawn."""
    if task.case is not None:
        res.metadata["case"] = task.case
    if task.member is not None and task.base_seed is not None:
        res.metadata.update(member=int(task.member), base_seed=int(task.base_seed),
                            case_key=case_key(_key_name(task.config, task.case)), seed_scheme=SEED_SCHEME,
                            metadata_version=METADATA_VERSION)


def _checkpoint(task, resume):
    """The checkpoint file the task goes on from and writes to (None without a path): with
    ``resume`` None one of another configuration or version, or not whole, is removed;
    False removes any; True keeps it (simulate refuses one that cannot continue the run)."""
    path = task.checkpoint_path
    if path is not None and os.path.exists(path) and resume is not True:
        if resume is False or checkpoint_io.identity_problem(path, task.config) is not None:
            checkpoint_io.remove(path)
    return path


def run_task(task, progress=False, resume=None):
    """Simulate one task; with a path, stamp the hash, case and member into the metadata and
    write the result file and its summary, then remove its checkpoint. Returns the result.

    A task with a path goes on from its checkpoint (:attr:`Task.checkpoint_path`) when there is
    one of its configuration and ffs version, and writes checkpoints there with
    ``checkpoint_every`` set; ``resume`` as :func:`run_tasks`. ``progress``: the run's own
    progress bar (:func:`~ffs.particles.run.simulate`)."""
    res = simulate(task.config, progress=progress, checkpoint=_checkpoint(task, resume))
    _stamp(res, task)
    if task.path is None:
        return res
    res.metadata["config_sha256"] = task.sha256
    summary = _with_identity(res.summary(), res.metadata)
    res.to_netcdf(task.path)
    write_json(task.summary_path, summary)
    checkpoint_io.remove(task.checkpoint_path)
    return res


def run_on_worker(task, resume=None):
    """:func:`run_task` as a Dask task: a task with a path writes its file and returns None
    (nothing but the outcome travels back), one without returns its result. The file is
    written with netCDF4 (:mod:`._ncgroup`), so no lock of the cluster's scheduler guards it
    (xarray's writer asked the scheduler for one per variable)."""
    res = run_task(task, resume=resume)
    return res if task.path is None else None


def _run_serial(todo, finish, progress, resume):
    for i, t in todo:
        try:
            res = run_task(t, progress=progress, resume=resume)
        except Exception as err:  # noqa: BLE001 - collected by finish
            finish(i, None, err)
        else:
            finish(i, res, None)


def resolve_workers(workers=0, processes=None):
    """The worker count of ``workers`` (>= 0; 0 runs in this process), or of the older
    ``processes`` (>= 1; 1 runs in this process) when that is given."""
    if processes is not None:
        if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
            raise ValueError(f"processes must be an integer >= 1, got {processes!r}")
        workers = 0 if processes == 1 else processes
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise ValueError(f"workers must be an integer >= 0 (0: in this process), got {workers!r}")
    return workers


class _RunBar:
    """One progress bar over the runs, with the counts done, failed and left."""

    def __init__(self, n, progress, desc):
        self.done, self.failed, self.left = 0, 0, n
        self.bar = progress_bar(n, progress if n else False, f"{desc} ({n} runs)", unit="run")
        self._show()

    def update(self, failed):
        self.left -= 1
        self.failed += bool(failed)
        self.done += not failed
        if self.bar is not None:
            self._show()
            self.bar.update(1)

    def _show(self):
        if self.bar is not None:
            self.bar.set_postfix_str(f"done {self.done}, failed {self.failed}, left {self.left}", refresh=False)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _split(tasks, force, on_done):
    """(outcomes with the finished tasks kept (their checkpoints removed), the (index, task)
    pairs to run, largest first)."""
    outcomes, todo = [None] * len(tasks), []
    for i, t in enumerate(tasks):
        if not isinstance(t, Task):
            raise TypeError(f"tasks must hold Task objects, got {type(t).__name__}")
    for i, t in enumerate(tasks):
        if not force and is_finished(t):
            checkpoint_io.remove(t.checkpoint_path)
            outcomes[i] = Outcome(t, "kept")
            if on_done is not None:
                on_done(outcomes[i])
        else:
            todo.append((i, t))
    todo.sort(key=lambda it: -it[1].cost)  # largest first: the workers end sooner
    return outcomes, todo


@locked_outputs
def run_tasks(tasks, workers=0, progress=None, force=False, keep_going=False, on_done=None, desc="ffs runs",
              scheduler=None, client=None, processes=None, echo=None, resume=None):
    """Run every task that is not finished; one Outcome per task, in the order of ``tasks``.

    Parameters
    ----------
    tasks : sequence of Task
    workers : int
        0 (default): in this process. N >= 1: on a Dask LocalCluster of N single-threaded
        worker processes (:func:`ffs.batch.cluster.dask_client`), when more than one task
        is to run (one runs in this process). Results do not depend on it.
    progress : bool, optional
        Progress bars (default: on a terminal, after 2 s): one over the runs when more than one
        is to run, and in this process one over the particle steps of the run under way.
    force : bool
        Run finished tasks too, from the start (their checkpoints removed).
    keep_going : bool
        When a task fails: False raises its error at once (no new task starts); True runs
        the others and raises :class:`RunError` listing the failures at the end.
    on_done : callable, optional
        Called as ``on_done(outcome)`` when a task is kept, has run, or failed.
    desc : str
        Label of the progress bar.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``) to submit to instead.
    client : distributed.Client, optional
        A connected client to submit to instead (it is left open).
    processes : int, optional
        The older form of ``workers`` (1: in this process, P > 1: P workers).
    echo : callable, optional
        Called with the line that names a started LocalCluster and its dashboard (default: stderr).
    resume : bool, optional
        Checkpoints (:attr:`Task.checkpoint_path`): None (default) goes on from the checkpoint of
        a task when it is of the task's configuration and ffs version and removes any other;
        True goes on from every checkpoint and fails a task whose checkpoint cannot continue it
        (:class:`~ffs.particles.run.checkpoint.CheckpointError`); False starts every task afresh.
        A task without a checkpoint starts from the beginning; results are the same either way.

    Returns
    -------
    list of Outcome
    """
    tasks = list(tasks)
    workers = resolve_workers(workers, processes)
    if force and resume:
        raise ValueError("give force or resume, not both (force runs from the start)")
    resume = False if force else resume
    remove_stale_temporaries([t.checkpoint_path for t in tasks if isinstance(t, Task) and t.path is not None])
    outcomes, todo = _split(tasks, force, on_done)
    bar = _RunBar(len(todo), progress if len(todo) > 1 else False, desc)
    failures = {}

    def finish(i, res, err):
        t = tasks[i]
        if err is not None:
            if not keep_going:
                raise err
            failures[t.label] = f"{type(err).__name__}: {err}"
        outcomes[i] = Outcome(t, "failed" if err is not None else "ran",
                              None if err is None else failures[t.label], res)
        bar.update(err is not None)
        if on_done is not None:
            on_done(outcomes[i])

    try:
        local = scheduler is None and client is None
        if local and (workers == 0 or len(todo) == 1):  # one run alone needs no cluster
            _run_serial(todo, finish, progress, resume)
        elif todo:
            from .cluster import run_on_dask

            run_on_dask(todo, functools.partial(run_on_worker, resume=resume), finish, workers=workers,
                        scheduler=scheduler, client=client, echo=echo)
    finally:
        bar.close()
    if failures:
        raise RunError(failures)
    return outcomes


def run_members(configs, workers: int = 0, progress=None, on_result=None, processes=None, **where) -> list:
    """Simulate several configurations (nothing written); the results in the order of ``configs``.

    ``on_result(index, result)`` is called as each one is done. ``workers``, ``processes`` and
    ``where`` (``scheduler``, ``client``) as :func:`run_tasks`.
    """
    tasks = [Task(c) for c in configs]
    index = {id(t): i for i, t in enumerate(tasks)}

    def done(outcome):
        if on_result is not None:
            on_result(index[id(outcome.task)], outcome.result())

    return [o.result() for o in run_tasks(tasks, workers=workers, progress=progress, on_done=done,
                                          desc="ffs members", processes=processes, **where)]


def run_ensemble(cfg: SimulationConfig, n_ensembles: int, workers: int = 0, progress=None, case=None,
                 processes=None, **where) -> EnsembleResult:
    """Run ``n_ensembles`` independent members of a configuration (seeds of :func:`ensemble_configs`).

    Parameters
    ----------
    cfg : SimulationConfig
        Its seed is the base seed of the members.
    n_ensembles : int
        Number of members, >= 2 (the standard error needs two).
    workers : int
        0 (default): in this process; N: a Dask LocalCluster of N workers. Results do not depend on it.
    progress : bool, optional
        Progress bar (default: when stderr is a terminal).
    case : str, optional
        Case name the member seeds are keyed on (``table1:13`` gives the members of
        ``ffs run table1:13 --ensembles K``); None keys them on the configuration.
    processes, **where
        ``processes`` (the older form of ``workers``), ``scheduler``, ``client``: as :func:`run_tasks`.

    Returns
    -------
    EnsembleResult
        ``.results`` in member order, ``.profiles_mean``, ``.profiles_sem``, ``.summary()``.
    """
    if isinstance(n_ensembles, bool) or not isinstance(n_ensembles, int) or n_ensembles < 2:
        raise ValueError(f"n_ensembles must be an integer >= 2, got {n_ensembles!r}")
    tasks = member_tasks(cfg, n_ensembles, case)
    outcomes = run_tasks(tasks, workers=workers, progress=progress, desc="ffs members", processes=processes, **where)
    return EnsembleResult([o.result() for o in outcomes])
