"""``ffs sweep``: many cases and ensemble members in parallel processes, resumable.

Each (case, member) is one task: member k of a case runs with seed = the case's seed + k and is
written to ``<out>/<stem>_seed<seed>.nc`` (:meth:`particles.SimulationResult.to_netcdf`, which
writes to a temporary name and renames, so a file with the final name is always complete),
with a ``.summary.json`` beside it. The file's metadata carry the case name and the SHA-256 of
the configuration TOML (:meth:`particles.SimulationConfig.to_toml`); a rerun skips a task whose
file exists and holds that hash, and reruns it when the configuration changed. Tasks run in a
``concurrent.futures`` process pool with the spawn context (numba's caches are shared through
``cache=True``), largest first; one failing task does not stop the others, and the sweep
raises :class:`SweepError` listing the failures at the end.

No physics here: configurations come from :mod:`ffs.cases`, runs from :func:`particles.simulate`.
"""
from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass

from . import __version__
from .cases import case_config, case_stem, expand_cases

#: Seconds before the default progress bar first shows (as particles.simulate.PROGRESS_DELAY).
PROGRESS_DELAY = 2.0

__all__ = ["Task", "SweepError", "config_hash", "plan_sweep", "run_sweep", "stored_hash", "register"]


class SweepError(RuntimeError):
    """Some tasks of a sweep failed; ``failures`` maps the output path to the error text."""

    def __init__(self, failures):
        self.failures = dict(failures)
        lines = "\n".join(f"  {p}: {e}" for p, e in self.failures.items())
        super().__init__(f"{len(self.failures)} task(s) failed:\n{lines}")


def config_hash(cfg):
    """SHA-256 (hex) of the configuration's TOML text and the package version: what
    identifies a result file (a file written by another version is stale and redone)."""
    return hashlib.sha256(f"{cfg.to_toml()}\n# ffs {__version__}\n".encode("utf-8")).hexdigest()


def stored_hash(path):
    """The configuration hash stored in a result file's metadata, or None (absent or unreadable)."""
    try:
        import h5netcdf

        with h5netcdf.File(path, "r") as f:
            meta = f.attrs.get("metadata_json")
        if meta is None:
            return None
        if isinstance(meta, bytes):
            meta = meta.decode("utf-8")
        return json.loads(meta).get("config_sha256")
    except Exception:  # a damaged or foreign file is simply redone
        return None


@dataclass(frozen=True)
class Task:
    """One simulation of a sweep: case name, member index, configuration and output file."""
    case: str
    member: int
    config: object
    path: str
    sha256: str

    @property
    def cost(self):
        c = self.config
        return c.n_particles * (c.warmup_steps + c.sample_steps)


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
    """
    if isinstance(ensembles, bool) or not isinstance(ensembles, int) or ensembles < 1:
        raise ValueError(f"ensembles must be an integer >= 1, got {ensembles!r}")
    names = expand_cases(cases)
    if not names:
        raise ValueError("cases: give at least one case")
    tasks = []
    for name in names:
        base = case_config(name, **dict(overrides))
        for k in range(ensembles):
            cfg = base.replace(seed=base.seed + k)
            path = os.path.join(os.fspath(out_dir), f"{case_stem(name)}_seed{cfg.seed}.nc")
            tasks.append(Task(name, k, cfg, path, config_hash(cfg)))
    return tasks


def _run_task(task):
    """Worker: simulate, stamp case and hash into the metadata, write atomically."""
    from ffs import particles
    from ffs.particles.results import write_json

    res = particles.simulate(task.config, progress=False)
    res.metadata["case"] = task.case
    res.metadata["member"] = task.member
    res.metadata["config_sha256"] = task.sha256
    res.to_netcdf(task.path)
    summary = res.summary()
    summary["case"] = task.case
    write_json(os.path.splitext(task.path)[0] + ".summary.json", summary)
    return task.path, summary["wall_seconds"]


def run_sweep(cases, out_dir, processes=1, ensembles=1, progress=None, force=False, **overrides):
    """Run every (case, member) whose result file is missing or stale; return all result paths.

    Parameters
    ----------
    cases, ensembles, **overrides
        As :func:`plan_sweep`.
    out_dir : str
        Output folder (created).
    processes : int
        Worker processes (spawn context); 1 runs in this process. Results do not depend on it.
    progress : bool, optional
        tqdm bar over tasks (default: when stderr is a terminal).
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
    todo = [t for t in tasks if force or not os.path.exists(t.path) or stored_hash(t.path) != t.sha256]
    todo.sort(key=lambda t: -t.cost)
    enabled = sys.stderr.isatty() if progress is None else bool(progress)
    bar = None
    if enabled and todo:
        from tqdm import tqdm

        bar = tqdm(total=sum(t.cost for t in todo), desc=f"ffs sweep ({len(todo)} runs)", unit="pstep",
                   unit_scale=True, dynamic_ncols=True, delay=PROGRESS_DELAY if progress is None else 0.0)
    failures = {}

    def done(task, err=None):
        if err is not None:
            failures[task.path] = f"{type(err).__name__}: {err}"
        if bar is not None:
            bar.update(task.cost)

    if processes == 1 or len(todo) <= 1:
        for t in todo:
            try:
                _run_task(t)
                done(t)
            except Exception as err:  # noqa: BLE001 - reported at the end
                done(t, err)
    else:
        with ProcessPoolExecutor(max_workers=min(processes, len(todo)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = {pool.submit(_run_task, t): t for t in todo}
            for fut in as_completed(futures):
                t = futures[fut]
                try:
                    fut.result()
                    done(t)
                except Exception as err:  # noqa: BLE001
                    done(t, err)
    if bar is not None:
        bar.close()
    if failures:
        raise SweepError(failures)
    return [t.path for t in tasks]


# ---------------------------------------------------------------------------- CLI
def _parse_overrides(items):
    """``key=value`` pairs (values parsed as TOML scalars) -> dict."""
    import tomllib

    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set expects key=value, got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value.strip()
    return out


def _cli(args):
    t0 = time.perf_counter()
    overrides = _parse_overrides(args.set)
    paths = run_sweep(args.cases, args.out, processes=args.processes, ensembles=args.ensembles,
                      progress=False if args.no_progress else None, force=args.force, **overrides)
    print(f"{len(paths)} result file(s) in {args.out} ({time.perf_counter() - t0:.1f} s)")


def register(subparsers):
    """Add ``ffs sweep`` to an argparse sub-parser collection."""
    p = subparsers.add_parser("sweep", help="run many cases (Table 1 runs, variants, TOML files) in parallel, "
                                            "skipping finished ones")
    p.add_argument("cases", nargs="+", help="table1:N[:laminar|:dxx0], groups table1:all|a|b|c|N-M[:variant], "
                                            "or TOML files")
    p.add_argument("--out", default="results/sweep", help="output folder (default: %(default)s)")
    p.add_argument("--processes", type=int, default=1, help="worker processes (default: 1)")
    p.add_argument("--ensembles", type=int, default=1, help="independent seeds per case (default: 1)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a configuration field for every case (e.g. warmup_tau=2, n=2000); repeatable")
    p.add_argument("--force", action="store_true", help="redo finished cases too")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cli)
    return p
