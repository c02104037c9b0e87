"""Independent members of one configuration, in this process or on any executor.

Member k of a case gets the seed :func:`~ffs.particles.run.seeds.member_seed` (base seed, case,
k) and the identity of :func:`~ffs.particles.run.seeds.member_metadata` in its metadata. The
members run one after the other in this process, or on any :class:`concurrent.futures.Executor`
(a ``ProcessPoolExecutor``, or a Dask ``Client.get_executor()``); results do not depend on where
they run (counter-based random numbers). Files, folders and clusters are the application's
(:mod:`ffs.batch`).
"""
from __future__ import annotations

import concurrent.futures

from ffs.particles import convert
from .config import SimulationConfig
from .results import EnsembleResult
from .seeds import ensemble_configs, member_metadata
from .simulate import simulate

__all__ = ["run_member", "run_members", "run_ensemble"]


def run_member(cfg, case=None, member=None, base_seed=None, progress=False):
    """:func:`simulate` of one member, its identity (case, member, seed scheme) in the metadata."""
    res = simulate(cfg, progress=progress)
    res.metadata.update(member_metadata(cfg, case, member, base_seed))
    return res


def run_members(configs, executor=None, progress=None, on_result=None) -> list:
    """Simulate several configurations (nothing written); the results in the order of ``configs``.

    Parameters
    ----------
    configs : sequence of SimulationConfig
    executor : concurrent.futures.Executor, optional
        Where the members run (``executor.submit``); None: one after the other in this process.
    progress : bool, optional
        In this process: each run's progress bar (default: on a terminal, after 2 s).
    on_result : callable, optional
        Called as ``on_result(index, result)`` as each one is done.
    """
    return _run_all([(c, {}) for c in configs], executor, progress, on_result)


def _run_all(jobs, executor, progress, on_result=None):
    """The results of :func:`run_member` over ``jobs``, (config, identity) pairs, in order."""
    for c, _ in jobs:
        if not isinstance(c, SimulationConfig):
            raise TypeError(f"configs must hold SimulationConfig objects, got {type(c).__name__}")
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise TypeError(f"executor must be a concurrent.futures.Executor (with submit), got {type(executor).__name__}")
    results = [None] * len(jobs)

    def done(i, res):
        results[i] = res
        if on_result is not None:
            on_result(i, res)

    if executor is None:
        for i, (c, identity) in enumerate(jobs):
            done(i, run_member(c, progress=progress, **identity))
        return results
    futures = {executor.submit(run_member, c, **identity): i for i, (c, identity) in enumerate(jobs)}
    try:
        for fut in concurrent.futures.as_completed(futures):
            done(futures[fut], fut.result())
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    return results


def run_ensemble(cfg: SimulationConfig, n_ensembles: int, executor=None, progress=None, case=None) -> EnsembleResult:
    """Run ``n_ensembles`` independent members of a configuration (seeds of :func:`ensemble_configs`).

    Parameters
    ----------
    cfg : SimulationConfig
        Its seed is the base seed of the members.
    n_ensembles : int
        Number of members, >= 2 (the standard error needs two).
    executor : concurrent.futures.Executor, optional
        Where the members run; None (default): in this process. Results do not depend on it.
    progress : bool, optional
        Progress bars in this process (default: on a terminal).
    case : str, optional
        Case name the member seeds are keyed on (``table1:13`` gives the members of
        ``ffs run table1:13 --ensembles K``); None keys them on the configuration.

    Returns
    -------
    EnsembleResult
        ``.results`` in member order, ``.profiles_mean``, ``.profiles_sem``, ``.summary()``.
    """
    n_ensembles = convert.count("n_ensembles", n_ensembles, lo=2)
    configs = ensemble_configs(cfg, n_ensembles, case)
    jobs = [(c, dict(case=case, member=k, base_seed=cfg.seed)) for k, c in enumerate(configs)]
    return EnsembleResult(_run_all(jobs, executor, progress))
