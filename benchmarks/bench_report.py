"""The one-run report of benchmarks/bench_particles.py --report (see its docstring)."""
import dataclasses
import gc
import math
import platform
import statistics
import time
from functools import partial

import numba
from cold_start import cold_start
from ffs.particles.engine import Stepper, kick_steps

REPORT_N = (1000, 100_000, 1_000_000, 8_000_000)
THREADED_N = 1_000_000     # N from which --report times two threads too
TAU_RUN = 8.0       # the length of the projected run, in tau_v (warm-up and sampling of section 4)


def timed(fn, repeat):
    """Median wall time of ``fn()`` over ``repeat`` tries."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def report(a, setup):
    print(f"# {platform.processor() or platform.machine()}, numba {numba.__version__}, "
          f"{numba.config.NUMBA_NUM_THREADS} threads available")
    cold, warm = cold_start(1)
    compile_s = sum(r[1] for r in cold["kernels"].values())
    print(f"cold start (fresh NUMBA_CACHE_DIR, simulate() of run 13 with 200 particles): compiling "
          f"{compile_s:.1f} s of a first run of {cold['run_s']:.1f} s; warm: import {warm['import_s']:.2f} s "
          f"+ first run {warm['run_s']:.2f} s (benchmarks/cold_start.py lists the kernels)")
    ns = {}
    steps = a.report_steps
    for n in REPORT_N:
        t_setup = time.perf_counter()
        p, tables, s0, _ = setup("run13", 1, n=n)
        t_setup = time.perf_counter() - t_setup        # mostly initial_state: placement and velocities
        stepper = Stepper(p, tables)
        s1, _ = stepper.advance(s0, a.report_warmup)
        # the same stretch of the relaxation at every N (its cost falls as the suspension
        # relaxes), repeated from s1 until about 4e6 particle-steps are timed
        repeat = max(1, math.ceil(4e6 / (n * steps)))
        t = timed(partial(stepper.advance, s1, steps), repeat)
        kept = stepper.work_nbytes      # after the timed steps: with the arrays grown in them
        del stepper
        pos, vel = s1.pos.copy(), s1.vel.copy()
        kick_steps(pos, vel, p, tables, 1)
        t_kick = timed(partial(kick_steps, pos, vel, p, tables, steps), repeat)
        ns[n] = t / (n * steps) * 1e9
        print(f"N={n:>9}: {ns[n]:6.1f} ns per particle-step (ratio to 1e3: {ns[n] / ns[REPORT_N[0]]:.2f}; "
              f"steps {a.report_warmup + 1}-{a.report_warmup + steps}, median of {repeat}; bare kicks "
              f"{t_kick / (n * steps) * 1e9:.1f}); work arrays {kept / n:.0f} B per particle (+ 48 for the State); "
              f"set-up with the initial state {t_setup:.1f} s")
        if n >= THREADED_N:
            # two threads on the same steps (the threaded binding compiles in the first call)
            stepper2 = Stepper(dataclasses.replace(p, threads=2), tables)
            stepper2.advance(s1, 1)
            t2 = timed(partial(stepper2.advance, s1, steps), repeat)
            rate = n * steps / t2
            print(f"N={n:>9} on 2 threads: {rate:.3e} particle-steps/s ({rate / 2:.3e} per core, "
                  f"{t2 / (n * steps) * 1e9:.1f} ns per particle-step; per-core efficiency {t / (2 * t2):.2f}); "
                  f"work arrays {stepper2.work_nbytes / n:.0f} B per particle")
            if n == REPORT_N[-1]:
                steps_run = int(round(TAU_RUN * p.tau_v / p.dt))
                print(f"  {TAU_RUN:g} tau_v = {steps_run} steps of N = {n} on 2 threads projected at "
                      f"{steps_run * n / rate / 3600:.2f} h at this rate (a lower bound: in steps "
                      f"{a.report_warmup + 1}-{a.report_warmup + steps} few particles have reached the walls yet; the whole first tau_v steps at about half this "
                      f"rate, docs/performance.md)")
            del stepper2
        del s0, s1, pos, vel
        gc.collect()
    return ns
