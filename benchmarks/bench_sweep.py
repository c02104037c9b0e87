"""Sweeps on Dask: parallel efficiency on 1 and 2 local workers, per-task overhead, and the
projected wall time of all of Table 1 with 20 members per case.

Run:  python benchmarks/bench_sweep.py [--cases table1:1 table1:6 table1:13] [--ensembles 4]
      [--warmup-tau 4] [--sample-tau 4] [--workers 1 2] [--overhead-tasks 8]

For each worker count, a LocalCluster of that many single-threaded workers is started (its
start and the first task of each worker, which loads the numba cache, are timed apart), then
the fixed sweep (--cases x --ensembles members at full N, --warmup-tau + --sample-tau tau_v)
runs on it from empty folders. Parallel efficiency = (sum of the runs' step_seconds, the
time of their step loops) / (workers x wall time of the sweep). The per-task overhead is
measured on the warm one-worker cluster: --overhead-tasks runs of 40 particles for 20 steps,
(wall - sum of their step_seconds) / count, split into the run's set-up inside simulate
(its wall_seconds - step_seconds), Dask's own dispatch (as many empty tasks) and the rest
(writing the result file and the summary). The member files of the two worker counts are
compared array by array (they must be identical). The projection of Table 1 x 20 members x
8 tau_v (the 16 cases, warm-up and sampling of section 4) takes each case's particle-steps at
the step rate of the benchmarked case of its regime (a, b, c) on the smallest worker count,
divides by (cores x efficiency on the largest worker count) and adds the overhead of its 320
tasks. On a shared machine every figure is contended: compare them only within one run.
"""
import argparse
import glob
import json
import os
import tempfile
import time

import numpy as np

from ffs import cases as fcases
from ffs import particles
from ffs import sweep as fsweep
from ffs.batch import cluster
from ffs.batch import tasks as runner


def _warm(dask_worker=None):
    """Load the engine (numba cache) on a worker: one tiny run."""
    cfg = fcases.case_config("table1:13", n=40, warmup=5.0, sample=5.0)
    particles.simulate(cfg, progress=False)
    return os.getpid()


def _summaries(folder):
    return [json.load(open(p)) for p in sorted(glob.glob(os.path.join(folder, "*_member*.summary.json")))]


def _sweep_on(workers, args, out):
    t0 = time.perf_counter()
    with cluster.dask_client(workers=workers, echo=lambda line: None) as client:
        client.wait_for_workers(workers)
        t_start = time.perf_counter() - t0
        t1 = time.perf_counter()
        client.run(_warm)
        t_warm = time.perf_counter() - t1
        t2 = time.perf_counter()
        fsweep.run_sweep(args.cases, out, ensembles=args.ensembles, client=client, progress=False,
                         warmup_tau=args.warmup_tau, sample_tau=args.sample_tau)
        wall = time.perf_counter() - t2
        overhead = _overhead(client, args.overhead_tasks, out) if workers == 1 else None
    sums = _summaries(out)
    step = sum(s["step_seconds"] for s in sums)
    return {"workers": workers, "cluster_start_s": t_start, "first_task_s": t_warm, "wall_s": wall,
            "sum_step_s": step, "sum_simulate_s": sum(s["wall_seconds"] for s in sums),
            "efficiency": step / (workers * wall), "overhead_per_task_s": overhead, "runs": len(sums)}


def _overhead(client, count, out):
    cfg = fcases.case_config("table1:13", n=40, warmup=10.0, sample=10.0)
    folder = os.path.join(out, "overhead")
    os.makedirs(folder)
    tasks = runner.member_tasks(cfg, count, "table1:13", folder, "tiny")
    t0 = time.perf_counter()
    runner.run_tasks(tasks, client=client, progress=False)
    wall = time.perf_counter() - t0
    sums = _summaries(folder)
    step, simulate = sum(s["step_seconds"] for s in sums), sum(s["wall_seconds"] for s in sums)
    t1 = time.perf_counter()
    client.gather([client.submit(_nothing, k, pure=False) for k in range(count)])
    dispatch = (time.perf_counter() - t1) / count
    return {"per_task_s": (wall - step) / count, "run_set_up_s": (simulate - step) / count,
            "dask_dispatch_s": dispatch, "files_and_rest_s": (wall - simulate) / count - dispatch}


def _nothing(k):
    return k


def _same_files(a, b):
    for pa in sorted(glob.glob(os.path.join(a, "*_member*.nc"))):
        ra = particles.SimulationResult.from_netcdf(pa)
        rb = particles.SimulationResult.from_netcdf(os.path.join(b, os.path.basename(pa)))
        for da, db in ((ra.profiles, rb.profiles), (ra.final_state.to_dataset(), rb.final_state.to_dataset())):
            if any(not np.array_equal(da[v].values, db[v].values, equal_nan=True) for v in da.data_vars):
                return False
    return True


def _projection(args, rows, efficiency, overhead):
    """Wall seconds of Table 1 x 20 members x 8 tau_v on ``cores`` cores."""
    rate = {}
    for name in fcases.expand_cases(args.cases):
        run, _ = fcases.parse_case(name)
        regime = next(k for k, v in fcases.REGIMES.items() if run in v)
        sums = [s for s in rows if s.get("case") == name]
        rate[regime] = sum(s["particle_steps"] for s in sums) / sum(s["step_seconds"] for s in sums)
    core_s, steps = 0.0, 0.0
    for run in range(1, 17):
        row = fcases.table1_run(run)
        regime = next(k for k, v in fcases.REGIMES.items() if run in v)
        ps = 20 * row["n_particles"] * round(8 * row["tau_v"])
        steps += ps
        core_s += ps / rate.get(regime, np.mean(list(rate.values())))
    cores = max(args.workers)
    return {"particle_steps": steps, "core_seconds": core_s, "rates": rate,
            "wall_s": core_s / (cores * efficiency) + 320 * (overhead or 0.0) / cores, "cores": cores}


def main(argv=None):
    args = parser().parse_args(argv)
    results, identical, proj = measure(args, echo=print)
    print(f"files identical on {min(args.workers)} and {max(args.workers)} workers: {identical}")
    print(f"Table 1 x 20 members x 8 tau_v: {proj['particle_steps']:.3g} particle-steps, "
          f"{proj['core_seconds']:.0f} core-seconds at the measured rates {proj['rates']}; "
          f"projected wall time on {proj['cores']} workers {proj['wall_s']:.0f} s ({proj['wall_s'] / 60:.1f} min)")


def parser():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cases", nargs="+", default=["table1:1", "table1:6", "table1:13"])
    p.add_argument("--ensembles", type=int, default=4)
    p.add_argument("--warmup-tau", type=float, default=4.0)
    p.add_argument("--sample-tau", type=float, default=4.0)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--overhead-tasks", type=int, default=8)
    return p


def measure(args, echo=print):
    """(one dict per worker count, whether the member files are identical, the projection)."""
    results, folders = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        for w in args.workers:
            folders[w] = os.path.join(tmp, f"w{w}")
            results.append(_sweep_on(w, args, folders[w]))
            echo(json.dumps(results[-1]))
        ws = sorted(folders)
        identical = _same_files(folders[ws[0]], folders[ws[-1]])
        overhead = next((r["overhead_per_task_s"]["per_task_s"] for r in results if r["overhead_per_task_s"]), None)
        proj = _projection(args, _summaries(folders[ws[0]]), results[-1]["efficiency"], overhead)
    return results, identical, proj


if __name__ == "__main__":
    main()
