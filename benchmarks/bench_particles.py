"""Throughput of the particle engine: particle-steps per second.

Run:  python benchmarks/bench_particles.py [--steps 2000] [--full] [--threads 1 2]
      [--warmup-tau 3] [--scaling [N ...]] [--scaling-warmup 500]
      python benchmarks/bench_particles.py --report [--report-steps 20] [--report-warmup 30]

--report prints, in one run: the cold-compile seconds (benchmarks/cold_start.py, from a fresh
numba cache directory it makes itself), the ns per particle-step at N = 1e3, 1e5, 1e6 and 8e6
(run 13's phi, the box grown in x and z, one thread; the same steps of the relaxation from the
initial state at every N, with the bare kick loop beside them) with the ratio to 1e3, the bytes per
particle that a Stepper allocates, the seconds of the set-up with its initial state, and the
rate at 8e6 on two threads with its projected wall time for 8 tau_v (the case table1:13:x1000).

Cases: run 13 (N = 8000, phi = 7e-4, d = 105.4/39.3, tau_v = 1018.5) and run 1 (phi = 9.44e-5,
d = 105.4/76.6, tau_v = 223.2) of Table 1: walls, collisions, dt = 1, box 10 pi delta x
2 delta x 4 pi delta, delta = 52.7. The flow is the embedded Couette model
(ffs.flow.couette + ffs.flow.profiles) when importable, else a uniform stand-in with the right
magnitudes (U = 0.27 (y - ly/2), tau_v^2 D = (190, 27, 33, -47)). For each case and thread
count, in the same process: the engine end to end (a Stepper, as particles.simulate drives it)
from the initial state and in the statistically steady state (after --warmup-tau tau_v, the
warm-up of section 4), in one call and in calls of 10 steps (simulate's sampling interval);
and a bare numba loop of the kicks alone with the same RNG (positions frozen); with more
than one thread also the rate per core. Then (--full) the whole of run 13 (8 tau_v) on each
thread count, with its ratio to the bare loop of the same run. --scaling times the engine
and the bare loop at each N. The window-length tuner (ffs.particles._kernels.tuning) starts afresh
for the runs from the initial state and for the whole run; the steady-state runs use a
Stepper whose tuner has settled over 500 steps of the steady state. Timings on a shared
machine are noisy: take the best of --repeat runs.
"""
import argparse
import math
import platform
import time

import numba
import numpy as np

from ffs.particles.engine import EngineParams, Flow, Stepper, initial_state, kick_steps, min_gap_over_d
from ffs.theory import RE_TAU, paper_box

DELTA = RE_TAU
BOX = dict(zip(("lx", "ly", "lz"), paper_box(DELTA)))
RUNS = {
    "run13": dict(phi=7e-4, diameter=2 * DELTA / 39.3, tau_v=1018.5),
    "run1": dict(phi=9.44e-5, diameter=2 * DELTA / 76.6, tau_v=223.2),
}


def flow_tables(tau_v, ly):
    """The Flow of a run and where it comes from."""
    try:
        from ffs.flow.couette import couette_profile
        p = couette_profile(tau_v)
        cols = {k: p[k] for k in ("y", "U", "D_xx", "D_yy", "D_zz", "D_xy", "D_xz", "D_yz")}
        return Flow.from_arrays(**cols, ly=ly), "couette model (ffs.flow.couette)"
    except Exception as exc:  # noqa: BLE001 - fall back to the stand-in
        D = np.array([[190.0, -47.0, 0.0], [-47.0, 27.0, 0.0], [0.0, 0.0, 33.0]]) / tau_v ** 2
        return Flow.uniform(ly, 0.27, D), f"uniform stand-in ({type(exc).__name__})"


def setup(name, threads, n=None):
    """Engine set-up of a Table-1 run; with ``n`` the box grows in x and z to keep phi."""
    r = RUNS[name]
    vol = BOX["lx"] * BOX["ly"] * BOX["lz"]
    n0 = int(round(r["phi"] * vol / (math.pi * r["diameter"] ** 3 / 6)))
    grow = 1.0 if n is None else math.sqrt(n / n0)
    n = n0 if n is None else n
    p = EngineParams(lx=BOX["lx"] * grow, ly=BOX["ly"], lz=BOX["lz"] * grow, diameter=r["diameter"],
                     tau_v=r["tau_v"], dt=1.0, y_boundary="walls", collisions=True, seed=1,
                     threads=threads)
    tables, source = flow_tables(r["tau_v"], p.ly)
    return p, tables, initial_state(p, tables, n), source


def best_time(fn, repeat):
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def run_stepper(state, p, tables, steps, every=None, stepper=None):
    """Advance in calls of ``every`` steps with ``stepper`` (default: a fresh one); returns
    the state, the collision counts and the window length the tuner settled on."""
    stepper = stepper or Stepper(p, tables)
    counts = np.zeros(2, dtype=np.int64)
    every = every or steps
    left = steps
    while left:
        k = min(every, left)
        state, c = stepper.advance(state, k)
        counts += c
        left -= k
    return state, counts, stepper.tuner.best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--warmup-tau", type=float, default=3.0,
                    help="warm-up before the steady-state timings, in tau_v")
    ap.add_argument("--full", action="store_true", help="also time the whole of run 13 (8 tau_v)")
    ap.add_argument("--scaling", type=int, nargs="*", default=None,
                    help="cost per particle-step at these N (run-13 phi, box grown in x and z)")
    ap.add_argument("--scaling-warmup", type=int, default=500,
                    help="steps before the timing of --scaling (N = 1e7 takes about 2 s a step)")
    ap.add_argument("--report", action="store_true",
                    help="cold compile, cost against N up to 8e6, memory and the 8e6 rate on 2 threads")
    ap.add_argument("--report-steps", type=int, default=20,
                    help="timed steps of --report, the same at every N (repeated to about 4e6 "
                         "particle-steps; the median is shown)")
    ap.add_argument("--report-warmup", type=int, default=30, help="steps before the timings of --report")
    a = ap.parse_args()
    if a.report:
        from bench_report import report
        report(a, setup)
        return
    print(f"# {platform.processor() or platform.machine()}, numba {numba.__version__}, "
          f"{numba.config.NUMBA_NUM_THREADS} threads available")
    kick_rate = time_runs(a)
    if a.scaling is not None:
        time_scaling(a)
    if a.full:
        time_whole_run(a, kick_rate)


def time_runs(a, record=None):
    """The engine and the bare kick loop on each run and thread count; returns the bare loop's
    particle-steps per second by (run, threads). With ``record`` (a list), appends a dict per
    (run, threads, state)."""
    kick_rate = {}
    for name in RUNS:
        p1, tables, s0, source = setup(name, 1)
        warm = int(round(a.warmup_tau * p1.tau_v / p1.dt))
        s_warm = run_stepper(s0, p1, tables, warm, 10)[0]
        n = s0.n
        ps = n * a.steps
        print(f"{name}: N={n} flow={source}; steady state after {warm} steps ({a.warmup_tau} tau_v)")
        for th in a.threads:
            p = EngineParams(**{**{f: getattr(p1, f) for f in p1.__dataclass_fields__}, "threads": th})
            run_stepper(s0, p, tables, 2)                      # compile / warm
            settled = Stepper(p, tables)                       # its tuner settled in the steady state
            run_stepper(s_warm, p, tables, 500, 10, settled)
            pos = np.array(s0.pos)
            vel = np.array(s0.vel)
            kick_steps(pos, vel, p, tables, 2)
            t_kick = best_time(lambda: kick_steps(pos, vel, p, tables, a.steps), a.repeat)
            kick_rate[name, th] = ps / t_kick
            print(f"  threads={th}: kicks {ps / t_kick:.3e} particle-steps/s (bare loop)")
            for label, start, every, stepper in (("initial state, one call", s0, None, None),
                                                 ("steady state, one call", s_warm, None, settled),
                                                 ("steady state, calls of 10", s_warm, 10, settled)):
                out = {}

                def run():
                    out["r"] = run_stepper(start, p, tables, a.steps, every, stepper)
                t_eng = best_time(run, a.repeat)
                s1, c, k = out["r"]
                per_core = f" ({ps / t_eng / th:.3e} per core)" if th > 1 else ""
                if record is not None:
                    record.append(dict(run=name, n=n, threads=th, state=label, rate=ps / t_eng,
                                       kick_rate=ps / t_kick, ratio=t_kick / t_eng, window=int(k)))
                print(f"    {label:26s} engine {ps / t_eng:.3e} particle-steps/s{per_core} ({t_eng:.3f} s for "
                      f"{a.steps} steps; ratio {t_kick / t_eng:.2f} of the kicks; window {k}; "
                      f"collisions pp={c[0]} wall={c[1]}; min gap/d={min_gap_over_d(s1, p):.4f})")
    return kick_rate


def time_scaling(a):
    """Cost per particle-step of the engine and the bare kick loop at each N of --scaling."""
    for n in a.scaling or (1000, 10_000, 100_000, 1_000_000):
        p, tables, s0, _ = setup("run13", 1, n=n)
        steps = max(10, int(4e6 / n))
        stepper = Stepper(p, tables)
        s0 = run_stepper(s0, p, tables, a.scaling_warmup, 10, stepper)[0]
        t = best_time(lambda: run_stepper(s0, p, tables, steps, None, stepper), 2)
        pos, vel = np.array(s0.pos), np.array(s0.vel)
        kick_steps(pos, vel, p, tables, 1)
        t_kick = best_time(lambda: kick_steps(pos, vel, p, tables, steps), 2)
        print(f"scaling (run-13 phi, lx = lz x {p.lx / BOX['lx']:.2f}, after {a.scaling_warmup} steps) N={n}: "
              f"{t / (n * steps) * 1e9:.1f} ns per particle-step (bare kicks {t_kick / (n * steps) * 1e9:.1f}, "
              f"ratio {t_kick / t:.2f})")


def time_whole_run(a, kick_rate, record=None):
    """The whole of run 13 (8 tau_v) on each thread count, against the bare loop of the same run;
    with ``record`` (a list), appends a dict per (threads, calls)."""
    p1, tables, s0, source = setup("run13", 1)
    nsteps = int(round(8 * p1.tau_v / p1.dt))
    for th in a.threads:
        p = EngineParams(**{**{f: getattr(p1, f) for f in p1.__dataclass_fields__}, "threads": th})
        if th > 1:
            numba.set_num_threads(th)
        run_stepper(s0, p, tables, 2)                      # compile / warm
        for every in (None, 10):
            t = time.perf_counter()
            s, c, k = run_stepper(s0, p, tables, nsteps, every)
            t = time.perf_counter() - t
            how = "one call" if every is None else f"calls of {every}"
            rate = nsteps * s0.n / t
            per_core = f", {rate / th:.3e} per core" if th > 1 else ""
            ratio = f", ratio {rate / kick_rate['run13', th]:.2f} of the kicks" \
                if ("run13", th) in kick_rate else ""
            if record is not None:
                record.append(dict(threads=th, calls=how, steps=nsteps, n=s0.n, seconds=t, rate=rate,
                                   ratio=rate / kick_rate["run13", th] if ("run13", th) in kick_rate else None,
                                   pp=int(c[0]), wall=int(c[1]), min_gap=min_gap_over_d(s, p)))
            print(f"run13 whole (8 tau_v = {nsteps} steps, N={s0.n}, {th} thread(s), {how}): {t:.2f} s "
                  f"({rate:.3e} particle-steps/s{per_core}{ratio}); collisions pp={c[0]} wall={c[1]}; "
                  f"min gap/d={min_gap_over_d(s, p):.4f}; window at the end {k}")


if __name__ == "__main__":
    main()
