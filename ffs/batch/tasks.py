"""Run many simulations: one runner and one rule for "finished?", used by every caller.

A :class:`Task` is one member run: a configuration, optionally the result file it goes to,
and the case and member index it belongs to. The runner :func:`run_tasks` takes a list of
tasks and gives back one :class:`Outcome` per task, in order. It runs the unfinished ones in
this process (``workers=0``) or on Dask distributed (:mod:`ffs.batch.cluster`): a
LocalCluster of ``workers`` single-threaded worker processes, an existing scheduler
(``scheduler=ADDRESS``) or a given ``distributed.Client``. ``ffs run``, ``ffs sweep``,
and ``ffs reproduce`` all go through it. A progress bar counts the runs
done, failed and left.

Member seeds and the configuration hash are the run's identity (:mod:`ffs.particles.run.seeds`).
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

Trajectories: a task with a path whose configuration sets ``trajectory_every`` writes the GSD
trajectory ``<stem>.gsd`` beside its file (:mod:`ffs.particles.run.trajectory`): as
``<stem>.gsd.part`` while it runs, renamed to ``<stem>.gsd`` after its last frame and before
the result file is written, so a finished result has its finished trajectory beside it; a
task whose trajectory is missing is not finished. ``trajectory_every`` is part of the
configuration hash (another K asks for another file).

Results do not depend on where they run (counter-based random numbers): serially, on one
or two local workers or on a remote cluster, files are identical apart from timing fields.
"""
from __future__ import annotations

import contextlib
import dataclasses
import functools
import json
import os
import warnings
from dataclasses import dataclass, field

from ffs.particles import SimulationConfig, SimulationResult, convert, simulate
from ffs.particles import files
from ffs.particles.files import is_intact, write_json
from ffs.particles.run.progress import progress_bar
from ffs.particles.run import checkpoint as checkpoint_io
from ffs.particles.run import trajectory as trajectory_io
from ffs.particles.run import seeds

from ..cases import table1_run_number
from .outputs import check_lease, lease, locked_outputs, remove_stale_temporaries, summary_path

__all__ = ["Task", "Outcome", "RunError", "package_version", "config_hash", "stored_identity", "stored_hash", "is_finished",
           "run_task", "run_tasks", "member_path", "ensemble_path", "summary_path", "member_tasks", "check_workers",
           "run_on_worker", "WorkerReply", "named_warnings"]


def package_version():
    """The ffs version that identifies result files (the ``ffs_version`` of their metadata)."""
    return files.package_version("ffs")


def config_hash(cfg):
    """:func:`~ffs.particles.run.seeds.config_hash` of ``cfg`` for :func:`package_version`:
    what identifies a finished result file."""
    return seeds.config_hash(cfg, package_version())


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
        the member's seed was drawn from (:func:`~ffs.particles.run.seeds.member_seed`).
    lease : str, optional
        The lease token of the run that holds the output folder (:func:`ffs.batch.outputs.lease`),
        set by :func:`run_tasks`: the file is written only while that run holds the folder.
    """
    config: SimulationConfig
    path: str | None = None
    case: str | None = None
    member: int | None = None
    base_seed: int | None = None
    lease: str | None = None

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
        return None if self.path is None else summary_path(self.path)

    @property
    def checkpoint_path(self):
        """``<stem>.checkpoint.npz`` beside the result file (:mod:`ffs.particles.run.checkpoint`)."""
        return None if self.path is None else os.path.splitext(self.path)[0] + ".checkpoint.npz"

    @property
    def trajectory_path(self):
        """``<stem>.gsd`` beside the result file when ``trajectory_every`` is set, else None."""
        if self.path is None or self.config.trajectory_every is None:
            return None
        return os.path.splitext(self.path)[0] + ".gsd"

    @property
    def name(self):
        """``CASE member K`` (or the label): how warnings of its run name the task."""
        return f"{self.case} member {self.member}" if self.case is not None else self.label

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
                and is_intact(task.path) and (task.trajectory_path is None or os.path.isfile(task.trajectory_path)))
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


def member_path(out_dir, stem, member):
    """``<out_dir>/<stem>_member<member>.nc``: the file of one member, whatever the number of members."""
    return os.path.join(os.fspath(out_dir), f"{stem}_member{int(member)}.nc")


def ensemble_path(out_dir, stem):
    """``<out_dir>/<stem>_ensemble.nc``: the mean and standard error over the members of a case."""
    return os.path.join(os.fspath(out_dir), f"{stem}_ensemble.nc")


def member_tasks(cfg, n_members, case=None, out_dir=None, stem=None):
    """The tasks of the ``n_members`` members of a case, with their files under ``out_dir``
    (:func:`member_path` of ``stem``) or, without ``out_dir``, kept in memory."""
    if out_dir is not None and not stem:
        raise ValueError("stem: give the file stem of the case's members")
    configs = seeds.ensemble_configs(cfg, n_members, case)
    return [Task(c, None if out_dir is None else member_path(out_dir, stem, k), case=case, member=k,
                 base_seed=cfg.seed) for k, c in enumerate(configs)]


def _stamp(res, task):
    """The task's identity in the result's metadata: case, member, how its seed was drawn, and
    the run of Table 1 a ``table1:N`` case is (the files' ``table1_run`` attribute)."""
    res.metadata.update(seeds.member_metadata(task.config, task.case, task.member, task.base_seed))
    run = table1_run_number(task.case)
    if run:
        res.metadata["table1_run"] = run


def _checkpoint(task, resume):
    """The checkpoint file the task goes on from and writes to (None without a path): with
    ``resume`` None one of another configuration or version, or not whole, is removed;
    False removes any; True keeps it (simulate refuses one that cannot continue the run)."""
    path = task.checkpoint_path
    if path is not None and os.path.exists(path) and resume is not True:
        if resume is False or checkpoint_io.identity_problem(path, task.config) is not None \
                or _trajectory_problem(task) is not None:
            checkpoint_io.remove(path)
    return path


def _trajectory_problem(task):
    """Why the trajectory left beside a task's checkpoint cannot go on with it, or None."""
    if task.trajectory_path is None:
        return None
    try:
        saved = checkpoint_io.load(task.checkpoint_path, task.config)
        trajectory_io.TrajectoryWriter.problem(task.trajectory_path, task.config, saved)
    except checkpoint_io.CheckpointError as err:
        return str(err)
    return None


@contextlib.contextmanager
def named_warnings(task):
    """Warnings raised inside as they are raised, their text led by the task's :attr:`Task.name`
    (a warning's ``text`` attribute, when it has one, is its message without the seed)."""
    with warnings.catch_warnings():
        shown = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            text = getattr(message, "text", None) or str(message)
            shown(f"{task.name}: {text}", category, filename, lineno, file, line)
        warnings.showwarning = show
        yield


def run_task(task, progress=False, resume=None):
    """Simulate one task; with a path, stamp the hash, case and member into the metadata and
    write the result file and its summary, then remove its checkpoint. Returns the result.

    A task with a path goes on from its checkpoint (:attr:`Task.checkpoint_path`) when there is
    one of its configuration and ffs version, and writes checkpoints there with
    ``checkpoint_every`` set; ``resume`` as :func:`run_tasks`. ``progress``: the run's own
    progress bar (:func:`~ffs.particles.run.simulate`)."""
    with named_warnings(task):
        res = simulate(task.config, progress=progress, checkpoint=_checkpoint(task, resume),
                       trajectory=task.trajectory_path)
    _stamp(res, task)
    if task.path is None:
        return res
    res.metadata["config_sha256"] = task.sha256
    summary = _with_identity(res.summary(), res.metadata)
    held = None if task.lease is None else functools.partial(check_lease, token=task.lease)
    res.to_netcdf(task.path, before_rename=held)
    write_json(task.summary_path, summary, before_rename=held)
    checkpoint_io.remove(task.checkpoint_path)
    return res


def run_on_worker(task, resume=None):
    """:func:`run_task` as a Dask task, returning a :class:`WorkerReply`: a task with a path
    writes its file (only the outcome and the warnings travel back), one without returns its
    result. The file is
    written with netCDF4 (:mod:`._ncgroup`), so no lock of the cluster's scheduler guards it
    (xarray's writer asked the scheduler for one per variable)."""
    with warnings.catch_warnings(record=True) as caught:   # the worker's filters
        res = run_task(task, resume=resume)
    return WorkerReply(res if task.path is None else None,
                       [(w.category, str(w.message)) for w in caught if issubclass(w.category, Warning)])


@dataclass(frozen=True)
class WorkerReply:
    """What :func:`run_on_worker` sends back: the result of a task without a path (else None)
    and its warnings, (category, message), shown again by the caller."""
    result: SimulationResult | None
    warnings: list


def _from_worker(finish):
    """``finish`` for replies of :func:`run_on_worker`: their warnings shown here, once each."""
    def done(i, reply, err):
        if err is None:
            for category, text in reply.warnings:
                if not issubclass(category, trajectory_io.TrajectorySizeWarning):   # stated before the run
                    try:
                        warnings.warn(text, category, stacklevel=2)
                    except TypeError:   # a category that is not made from its message alone
                        warnings.warn(text, UserWarning, stacklevel=2)
        finish(i, None if err is not None else reply.result, err)
    return done


def _run_serial(todo, finish, progress, resume):
    for i, t in todo:
        try:
            res = run_task(t, progress=progress, resume=resume)
        except Exception as err:  # noqa: BLE001 - collected by finish
            finish(i, None, err)
        else:
            finish(i, res, None)


def check_workers(workers):
    """The worker count ``workers`` (an integer >= 0; 0 runs in this process)."""
    try:
        return convert.integer("workers", workers, lo=0)
    except ValueError:
        raise ValueError(f"workers must be an integer >= 0 (0: in this process), got {workers!r}") from None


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
            if t.trajectory_path is not None:
                checkpoint_io.remove(trajectory_io.partial_path(t.trajectory_path))
            outcomes[i] = Outcome(t, "kept")
            if on_done is not None:
                on_done(outcomes[i])
        else:
            todo.append((i, t))
    todo.sort(key=lambda it: -it[1].cost)  # largest first: the workers end sooner
    return outcomes, todo


@locked_outputs
def run_tasks(tasks, workers=0, progress=None, force=False, keep_going=False, on_done=None, desc="ffs runs",
              scheduler=None, client=None, echo=None, resume=None):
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
    workers = check_workers(workers)
    if force and resume:
        raise ValueError("give force or resume, not both (force runs from the start)")
    resume = False if force else resume
    remove_stale_temporaries([p for t in tasks if isinstance(t, Task) and t.path is not None
                              for p in (t.checkpoint_path, t.trajectory_path and trajectory_io.partial_path(t.trajectory_path))
                              if p is not None])
    outcomes, todo = _split(tasks, force, on_done)
    todo = [(i, t if t.path is None else dataclasses.replace(t, lease=lease(t.path))) for i, t in todo]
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

            for _, t in todo:   # before the runs, here: the workers' warnings come back at their end
                if t.trajectory_path is not None:
                    with named_warnings(t):
                        trajectory_io.check_size(t.config, t.trajectory_path)
            run_on_dask(todo, functools.partial(run_on_worker, resume=resume), _from_worker(finish),
                        workers=workers, scheduler=scheduler, client=client, echo=echo)
    finally:
        bar.close()
    if failures:
        raise RunError(failures)
    return outcomes
