"""Cold start of the particle engine: the compile time of each kernel with an empty numba cache.

Run:  python benchmarks/cold_start.py [--top 25] [--threads 1] [--json FILE]

In a child process with a fresh NUMBA_CACHE_DIR (a temporary directory set here) it imports
ffs.particles and runs what ``ffs run table1:13`` compiles: simulate() of run 13's set-up
(walls, the embedded Couette flow, collisions, the sampling) with 200 particles for 40 steps.
numba's ``numba:compile`` events give each kernel's compile time in CPU seconds, inclusive
(with the kernels it compiles on the way) and exclusive (its own), and the ``numba:llvm_lock``
events the part of its own time spent in LLVM (optimising its module with every callee
linked in, and emitting machine code). A second child with the same, now warm,
cache times the warm overhead: the import and the same run, loaded from the cache, and the
writing of its result file, and lists which of the heavier libraries they imported. These
children compile in-process (FFS_COMPILE_WORKERS=1), kernel by kernel.

Then the whole command: ``ffs run table1:13`` with 200 particles, 40 steps, from an empty
cache, compiled in-process (FFS_COMPILE_WORKERS=1) and with the parallel compile (default:
one process per CPU), each followed by the same command on its now warm cache; CPU seconds
are those of the command's processes, the compile's share being cold less warm. Last, the
first task of a fresh one-worker Dask LocalCluster (its start-up plugin loads the cache).
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
c0 = time.process_time()
from numba.core import event
from ffs.particles import SimulationConfig, simulate
t_import = time.perf_counter() - t0
c_import = time.process_time() - c0
threads = int(sys.argv[1])
stack, rows, llvm = [], {}, [0, 0.0]
class Rec(event.Listener):
    def on_start(self, ev):
        stack.append([time.process_time(), 0.0, 0.0])
    def on_end(self, ev):
        t_start, inner, own_llvm = stack.pop()
        incl = time.process_time() - t_start
        if stack:
            stack[-1][1] += incl
        d = ev.data["dispatcher"]
        name = f"{d.py_func.__module__}.{d.py_func.__qualname__}"
        r = rows.setdefault(name, [0.0, 0.0, 0, [], 0.0])
        r[0] += incl; r[1] += incl - inner; r[2] += 1; r[4] += own_llvm
        r[3].append(str(ev.data["args"]))
class Llvm(event.Listener):     # LLVM's share of the innermost compile (outermost lock only)
    def on_start(self, ev):
        llvm[0] += 1
        if llvm[0] == 1:
            llvm[1] = time.process_time()
    def on_end(self, ev):
        llvm[0] -= 1
        if llvm[0] == 0 and stack:
            stack[-1][2] += time.process_time() - llvm[1]
event.register("numba:compile", Rec())
event.register("numba:llvm_lock", Llvm())
cfg = SimulationConfig(n=200, diameter=105.4 / 39.3, tau_v=1018.5, profile="couette", warmup=20.0,
                       sample=20.0, seed=13, threads=threads)
t1 = time.perf_counter()
c1 = time.process_time()
res = simulate(cfg, progress=False)
t_run = time.perf_counter() - t1
c_run = time.process_time() - c1
t2 = time.perf_counter()
res.to_netcdf(sys.argv[2])
t_write = time.perf_counter() - t2
libs = [m for m in ("xarray", "pandas", "dask", "distributed", "scipy.linalg") if m in sys.modules]
print(json.dumps(dict(import_s=t_import, import_cpu_s=c_import, run_s=t_run, run_cpu_s=c_run, write_s=t_write,
                      imported=libs, kernels=rows)))
"""


def run_child(cache_dir, threads):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, FFS_COMPILE_WORKERS="1")
    out = subprocess.run([sys.executable, "-c", CHILD, str(threads), os.path.join(cache_dir, "result.nc")],
                         env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def cold_start(threads=1):
    """(cold child, warm child): each a dict of import_s, run_s and kernels {name: [inclusive
    CPU s, exclusive CPU s, compiles, argument types, exclusive LLVM CPU s]}; the cold one
    from an empty cache, the warm one from its cache."""
    with tempfile.TemporaryDirectory(prefix="ffs-numba-") as cache:
        t = time.perf_counter()
        cold = run_child(cache, threads)
        cold["wall_s"] = time.perf_counter() - t
        t = time.perf_counter()
        warm = run_child(cache, threads)
        warm["wall_s"] = time.perf_counter() - t
    return cold, warm


RUN = ["-m", "ffs.cli", "run", "table1:13", "--set", "n=200", "--set", "warmup=20", "--set", "sample=20",
       "--no-progress", "--force"]


def ffs_run(cache_dir, workers=None):
    """(wall s, CPU s of its processes) of the tiny ``ffs run`` with NUMBA_CACHE_DIR=cache_dir."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    env.pop("FFS_COMPILE_WORKERS", None)
    if workers is not None:
        env["FFS_COMPILE_WORKERS"] = str(workers)
    r0, t = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    subprocess.run([sys.executable, *RUN, "--out", os.path.join(cache_dir, "out")], env=env, check=True,
                   capture_output=True, text=True)
    wall, r1 = time.perf_counter() - t, resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)


DASK_CHILD = r"""
import json, sys, time
from ffs.batch.cluster import dask_client
from ffs.particles import SimulationConfig, simulate
cfg = SimulationConfig(n=200, diameter=105.4 / 39.3, tau_v=1018.5, profile="couette", warmup=20.0, sample=20.0,
                       seed=13)
t = time.perf_counter()
with dask_client(workers=1, echo=lambda s: None) as client:
    start = time.perf_counter() - t
    t = time.perf_counter()
    client.submit(simulate, cfg, progress=False, pure=False).result()
    first = time.perf_counter() - t
print(json.dumps(dict(cluster_start_s=start, first_task_s=first)))
"""


def dask_first_task(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", DASK_CHILD], env=env, check=True, capture_output=True,
                         text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def whole_runs():
    """{"in-process" | "parallel": {cold_s, cold_cpu_s, warm_s, warm_cpu_s}, "dask": first task}."""
    out = {}
    for mode, workers in (("in-process", 1), ("parallel", None)):
        with tempfile.TemporaryDirectory(prefix="ffs-numba-") as cache:
            cold, cold_cpu = ffs_run(cache, workers)
            warm, warm_cpu = ffs_run(cache, workers)
            out[mode] = dict(cold_s=cold, cold_cpu_s=cold_cpu, warm_s=warm, warm_cpu_s=warm_cpu)
            if mode == "parallel":
                out["dask"] = dask_first_task(cache)
    return out


def print_whole(w):
    for mode in ("in-process", "parallel"):
        r = w[mode]
        print(f"ffs run, compiled {mode}: cold {r['cold_s']:.1f} s ({r['cold_cpu_s']:.1f} CPU s, compiling "
              f"{r['cold_cpu_s'] - r['warm_cpu_s']:.1f}); warm {r['warm_s']:.2f} s ({r['warm_cpu_s']:.2f} CPU s)")
    a, b = w["in-process"]["cold_s"], w["parallel"]["cold_s"]
    print(f"cold ffs run, in-process / parallel: {a / b:.2f}")
    print(f"Dask, one fresh worker on that cache: start {w['dask']['cluster_start_s']:.1f} s, "
          f"first task {w['dask']['first_task_s']:.2f} s")


def print_table(cold, warm, top):
    compile_s = sum(r[1] for r in cold["kernels"].values())
    print(f"cold: import {cold['import_s']:.1f} s, first run {cold['run_s']:.1f} s ({cold['run_cpu_s']:.1f} s of CPU), "
          f"of which compiling "
          f"{compile_s:.1f} s ({len(cold['kernels'])} kernels); process {cold['wall_s']:.1f} s")
    print(f"warm: import {warm['import_s']:.2f} s ({warm['import_cpu_s']:.2f} s of CPU), first run "
          f"{warm['run_s']:.2f} s ({warm['run_cpu_s']:.2f} s of CPU; compiling "
          f"{sum(r[1] for r in warm['kernels'].values()):.1f} s), its file {warm['write_s']:.2f} s; "
          f"process {warm['wall_s']:.1f} s")
    print(f"imported by the run and its file: {', '.join(warm['imported']) or 'none'} "
          f"(of xarray, pandas, dask, distributed, scipy.linalg)")
    llvm_s = sum(r[4] for r in cold["kernels"].values())
    print(f"cold compile: {compile_s:.1f} CPU s, of which LLVM {llvm_s:.1f} s")
    print(f"{'kernel':<58} {'own s':>7} {'LLVM s':>7} {'with callees s':>15} {'compiles':>9}")
    for name, (incl, excl, count, _, lv) in sorted(cold["kernels"].items(), key=lambda kv: -kv[1][1])[:top]:
        print(f"{name.removeprefix('ffs.particles.'):<58} {excl:7.2f} {lv:7.2f} {incl:15.2f} {count:9d}")
    if warm["kernels"]:
        print("compiled again in the warm process:", ", ".join(
            f"{k.removeprefix('ffs.particles.')} ({v[1]:.1f} s)" for k, v in
            sorted(warm["kernels"].items(), key=lambda kv: -kv[1][1])))
    return compile_s


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=25, help="kernels to list, the costliest first")
    ap.add_argument("--threads", type=int, default=1, help="threads of the run (2: the threaded binding)")
    ap.add_argument("--json", help="also write the measurements (with each compile's argument types) here")
    ap.add_argument("--no-whole", action="store_true", help="only the kernels (no whole ffs run, no Dask)")
    a = ap.parse_args()
    cold, warm = cold_start(a.threads)
    print_table(cold, warm, a.top)
    whole = None if a.no_whole else whole_runs()
    if whole:
        print_whole(whole)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(cold=cold, warm=warm, whole=whole), f, indent=1)


if __name__ == "__main__":
    main()
