"""The one-run report of benchmarks/bench_particles.py --report (see its docstring)."""
import dataclasses
import gc
import math
import platform
import time

import numba
from cold_start import cold_start
from ffs.particles.engine import Stepper

REPORT_N = (1000, 100_000, 1_000_000, 8_000_000)
TAU_RUN = 8.0       # the length of the projected run, in tau_v (warm-up and sampling of section 4)


def timed(stepper, state, steps, repeat):
    """Best wall time of ``steps`` steps from ``state`` over ``repeat`` tries."""
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        stepper.advance(state, steps)
        best = min(best, time.perf_counter() - t)
    return best


def report(a, setup):
    print(f"# {platform.processor() or platform.machine()}, numba {numba.__version__}, "
          f"{numba.config.NUMBA_NUM_THREADS} threads available")
    cold, warm = cold_start(1)
    compile_s = sum(r[1] for r in cold["kernels"].values())
    print(f"cold start (fresh NUMBA_CACHE_DIR, simulate() of run 13 with 200 particles): compiling "
          f"{compile_s:.1f} s of a first run of {cold['run_s']:.1f} s; warm: import {warm['import_s']:.2f} s "
          f"+ first run {warm['run_s']:.2f} s (benchmarks/cold_start.py lists the kernels)")
    ns = {}
    big = None
    for n in REPORT_N:
        p, tables, s0, _ = setup("run13", 1, n=n)
        stepper = Stepper(p, tables)
        s1, _ = stepper.advance(s0, a.report_warmup)
        steps = max(a.report_steps, int(4e6 / n))
        t = timed(stepper, s1, steps, 1 if n >= 1_000_000 else 3)
        kept = stepper.work_nbytes      # after the timed steps: with the arrays grown in them
        ns[n] = t / (n * steps) * 1e9
        print(f"N={n:>9}: {ns[n]:6.1f} ns per particle-step (ratio to 1e3: {ns[n] / ns[REPORT_N[0]]:.2f}; "
              f"{steps} steps after {a.report_warmup}); work arrays {kept / n:.0f} B per particle "
              f"(+ 48 for the State)")
        if n == REPORT_N[-1]:
            big = (p, tables, s1)
        del stepper, s0, s1
        gc.collect()
    p, tables, s1 = big
    p2 = dataclasses.replace(p, threads=2)
    stepper = Stepper(p2, tables)
    s2, _ = stepper.advance(s1, 2)          # compiles the threaded binding
    t = timed(stepper, s2, a.report_steps, 1)
    rate = s1.n * a.report_steps / t
    steps_run = int(round(TAU_RUN * p.tau_v / p.dt))
    print(f"N={s1.n} on 2 threads: {rate:.3e} particle-steps/s ({rate / 2:.3e} per core, "
          f"{1e9 / rate:.1f} ns per particle-step, work arrays {stepper.work_nbytes / s1.n:.0f} B per particle); {TAU_RUN:g} tau_v = {steps_run} steps projected at "
          f"{steps_run * s1.n / rate / 3600:.2f} h")
    return ns
