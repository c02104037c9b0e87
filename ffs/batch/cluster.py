"""Dask distributed for the runner: a LocalCluster of single-threaded worker processes, an
existing scheduler, or a given client; the runner's tasks submitted to it, one per member run.

Only :mod:`ffs.batch.tasks` calls this module, and only when a run goes to Dask, so that
``import ffs.particles`` does not import distributed. Each worker runs one task at a time
(one thread) with numba on one thread; the serial kernels load from numba's on-disk cache on
the first task of a worker process. A worker killed during a task (its nanny starts a new
one) has the task rerun elsewhere or on the new process, up to Dask's
``distributed.scheduler.allowed-failures`` times (default 3); a task that raises is
reported with its error and the others go on.
"""
from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
import uuid

from ffs.particles.run import interrupt

__all__ = ["WORKER_ENV", "dask_client", "run_on_dask", "default_workers"]

#: Environment of LocalCluster worker processes: one thread for numba and the BLAS libraries.
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "MKL_NUM_THREADS": "1"}

#: Imported by each LocalCluster worker at its start (Dask preload): SIGINT ignored there.
WORKER_PRELOAD = "ffs.batch.worker_signals"


def default_workers():
    """One worker per core (the cores this process may use)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _echo_stderr(line):
    print(line, file=sys.stderr, flush=True)


@contextlib.contextmanager
def dask_client(workers=None, scheduler=None, echo=None):
    """A ``distributed.Client``: connected to ``scheduler`` (an address such as
    ``tcp://host:8786``) when given, else to a new LocalCluster of ``workers`` (default: one
    per core) single-threaded worker processes, whose dashboard address goes to ``echo``
    (default: stderr). The cluster is closed on exit."""
    from distributed import Client, LocalCluster

    from .plugins import WarmKernels

    echo = _echo_stderr if echo is None else echo
    if scheduler:
        with Client(scheduler, timeout="30s") as client:
            client.register_plugin(WarmKernels())
            yield client
        return
    n = default_workers() if not workers else int(workers)
    # While the cluster starts a signal is recorded and acted on once it stands, so that it is
    # closed. Its workers ignore SIGINT from their start-up on (WORKER_PRELOAD): a Ctrl-C reaches
    # the whole process group, and this process stops their runs (_stop_runs).
    with interrupt.handling_signals(reraise=False):
        try:
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                                   silence_logs=logging.ERROR, env=dict(WORKER_ENV), preload=[WORKER_PRELOAD])
        except Exception:
            interrupt.check()    # a worker that a Ctrl-C ended in its start-up: the stop, not the failure
            raise
    with cluster:
        with interrupt.handling_signals(reraise=False):
            client = Client(cluster)
        with client:
            interrupt.check()
            has_board = "dashboard" in cluster.scheduler.services
            board = cluster.dashboard_link if has_board else "off (install bokeh for the Dask dashboard)"
            echo(f"Dask LocalCluster {cluster.scheduler_address}: {n} single-threaded worker(s); dashboard {board}")
            client.register_plugin(WarmKernels())
            yield client


def _key(task):
    """A readable, unique Dask key: the file (or case) name and a random suffix."""
    name = os.path.basename(task.path) if task.path is not None else (task.case or "run")
    return f"ffs-{name}-{uuid.uuid4().hex[:12]}"


def _submit_all(client, todo, work, finish):
    from distributed import as_completed

    futures = {client.submit(_stoppable, work, t, key=_key(t), pure=False, priority=len(todo) - rank): i
               for rank, (i, t) in enumerate(todo)}
    try:
        for fut in as_completed(futures):
            i = futures[fut]
            if fut.status == "error":
                finish(i, None, fut.exception())
            else:
                finish(i, fut.result(), None)
            fut.release()
    except BaseException as err:
        if isinstance(err, KeyboardInterrupt) or isinstance(err, interrupt.Interrupted):
            _stop_runs(client, [f for f in futures if not f.done()], getattr(err, "signum", signal.SIGINT))
        raise
    finally:
        client.cancel([f for f in futures if not f.done()])


class RunStopped(RuntimeError):
    """A run on a worker stopped when this process was stopped (its checkpoint, if any, is kept)."""


def _stoppable(work, task):
    """``work(task)`` on a worker; a stop asked for by the client ends it as an error of the task
    (Interrupted is a BaseException, which Dask takes for the worker's failure)."""
    try:
        return work(task)
    except interrupt.Interrupted as err:
        raise RunStopped(str(err)) from None


#: Seconds the runs on the workers get to write their last checkpoint when this process is stopped.
STOP_WAIT = 1.0


def _stop_runs(client, running, signum):
    """Ask the runs under way on the workers to stop as on ``signum`` (each writes a last
    checkpoint when it writes checkpoints) and wait for them, at most STOP_WAIT seconds."""
    from distributed import wait
    try:
        client.run(interrupt.request_stop, signum)
        wait(running, timeout=STOP_WAIT)
    except Exception:  # noqa: BLE001 - stopping: what did not end in time ends with the cluster
        pass
    try:
        client.run(interrupt.clear)   # workers that go on (a cluster of the caller's) run new tasks
    except Exception:  # noqa: BLE001
        pass


def run_on_dask(todo, work, finish, workers=None, scheduler=None, client=None, echo=None):
    """Submit ``work(task)`` for each (index, task) of ``todo`` (in that priority order) and
    call ``finish(index, value, error)`` as each one ends, in the order of completion.

    ``client`` (left open) is used when given; else :func:`dask_client` (``workers``,
    ``scheduler``, ``echo``) is opened for the call and closed after it.
    """
    if client is not None:
        _submit_all(client, todo, work, finish)
        return
    with dask_client(workers=min(workers or default_workers(), len(todo)) if not scheduler else None,
                     scheduler=scheduler, echo=echo) as c:
        _submit_all(c, todo, work, finish)
