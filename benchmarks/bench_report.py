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
    rows = cost_against_n(setup, REPORT_N, a.report_steps, a.report_warmup, THREADED_N, echo=print)
    return {r["n"]: r["ns"] for r in rows}


def cost_against_n(setup, sizes, steps, warmup, threaded_n, echo=print):
    """A dict per N: ns per particle-step of the engine and of the bare kick loop (one thread),
    work bytes per particle, set-up seconds; from ``threaded_n`` on also two threads' rate."""
    rows = []
    for n in sizes:
        t_setup = time.perf_counter()
        p, tables, s0, _ = setup("run13", 1, n=n)
        t_setup = time.perf_counter() - t_setup        # mostly initial_state: placement and velocities
        stepper = Stepper(p, tables)
        s1, _ = stepper.advance(s0, warmup)
        # the same stretch of the relaxation at every N (its cost falls as the suspension
        # relaxes), repeated from s1 until about 4e6 particle-steps are timed
        repeat = max(1, math.ceil(4e6 / (n * steps)))
        t = timed(partial(stepper.advance, s1, steps), repeat)
        kept = stepper.work_nbytes      # after the timed steps: with the arrays grown in them
        del stepper
        pos, vel = s1.pos.copy(), s1.vel.copy()
        kick_steps(pos, vel, p, tables, 1)
        t_kick = timed(partial(kick_steps, pos, vel, p, tables, steps), repeat)
        row = dict(n=n, ns=t / (n * steps) * 1e9, kick_ns=t_kick / (n * steps) * 1e9, bytes=kept / n,
                   setup_s=t_setup, repeat=repeat, steps=(warmup + 1, warmup + steps))
        row["ratio"] = row["ns"] / rows[0]["ns"] if rows else 1.0
        rows.append(row)
        echo(f"N={n:>9}: {row['ns']:6.1f} ns per particle-step (ratio to N={sizes[0]}: {row['ratio']:.2f}; "
             f"steps {warmup + 1}-{warmup + steps}, median of {repeat}; bare kicks "
             f"{row['kick_ns']:.1f}); work arrays {kept / n:.0f} B per particle (+ 48 for the State); "
             f"set-up with the initial state {t_setup:.1f} s")
        if n >= threaded_n:
            # two threads on the same steps (the threaded binding compiles in the first call)
            stepper2 = Stepper(dataclasses.replace(p, threads=2), tables)
            stepper2.advance(s1, 1)
            t2 = timed(partial(stepper2.advance, s1, steps), repeat)
            rate = n * steps / t2
            row.update(rate2=rate, efficiency2=t / (2 * t2), bytes2=stepper2.work_nbytes / n)
            echo(f"N={n:>9} on 2 threads: {rate:.3e} particle-steps/s ({rate / 2:.3e} per core, "
                 f"{t2 / (n * steps) * 1e9:.1f} ns per particle-step; per-core efficiency {t / (2 * t2):.2f}); "
                 f"work arrays {stepper2.work_nbytes / n:.0f} B per particle")
            if n == 8_000_000:
                steps_run = int(round(TAU_RUN * p.tau_v / p.dt))
                row["projected_h"] = steps_run * n / rate / 3600
                echo(f"  {TAU_RUN:g} tau_v = {steps_run} steps of N = {n} on 2 threads projected at "
                     f"{row['projected_h']:.2f} h at this rate (a lower bound: in steps "
                     f"{warmup + 1}-{warmup + steps} few particles have reached the walls yet, docs/performance.md)")
            del stepper2
        del s0, s1, pos, vel
        gc.collect()
    return rows
