"""Bit-identity check of the particle engine across code changes (for performance work).

Run:  python benchmarks/bitcheck.py save FILE.npz    (before a change)
      python benchmarks/bitcheck.py check FILE.npz   (after it; exit 1 if any bit moved)

Nine configurations (the run-13 set-up of Table 1 with the Couette model, at N = 8009 and
24000 with row sorting; dense inelastic walls, periodic and Lees-Edwards boxes; large
periodic and Lees-Edwards boxes with row sorting; a very dense periodic box; walls without
collisions) are advanced, each in one call and in a Stepper's calls of 7, 1, 13 and 10 steps,
and the final positions, velocities, collision counts and Lees-Edwards offsets compared with
np.array_equal. An optimisation that is not meant to change a result must pass, with
``--threads 2`` too (results do not depend on the number of threads). About a
minute with a warm numba cache. FILE holds the results of the code that saved it; keep it
outside the repository.
"""
import argparse
import dataclasses
import sys
import time

import numpy as np

from bench_particles import setup
from ffs.particles.engine import EngineParams, Flow, Stepper, advance, initial_state

D = np.array([[3e-3, -1e-3, 0.0], [-1e-3, 2e-3, 2e-4], [0.0, 2e-4, 2.5e-3]])


def cases():
    """(name, params, flow, initial state, steps) of the nine configurations."""
    out = []
    p, t, s0, _ = setup("run13", 1)
    out.append(("run13", p, t, s0, 300))
    p, t, s0, _ = setup("run13", 1, n=24000)
    out.append(("run13_sorted", p, t, s0, 100))
    for ybc, g in (("walls", 0.0), ("periodic", 0.0), ("lees-edwards", 0.05)):
        p = EngineParams(lx=40.0, ly=20.0, lz=30.0, diameter=1.0, tau_v=5.0, dt=0.3, y_boundary=ybc,
                         shear_rate=g, restitution=0.9, wall_restitution=0.8, seed=7)
        t = Flow.uniform(p.ly, g, D * 20)
        out.append((f"dense_{ybc}", p, t, initial_state(p, t, 3000), 300))
    t = Flow.uniform(60.0, 0.02, D * 20)
    p = EngineParams(lx=200.0, ly=60.0, lz=150.0, diameter=1.0, tau_v=5.0, dt=0.5, y_boundary="lees-edwards",
                     shear_rate=0.02, seed=3)
    out.append(("lees_edwards_sorted", p, t, initial_state(p, t, 22000), 100))
    p = EngineParams(lx=200.0, ly=60.0, lz=150.0, diameter=1.0, tau_v=5.0, dt=0.5, y_boundary="periodic", seed=4)
    out.append(("periodic_sorted", p, t, initial_state(p, t, 21000), 60))
    p = EngineParams(lx=15.0, ly=15.0, lz=15.0, diameter=1.0, tau_v=2.0, dt=0.2, y_boundary="periodic", seed=9)
    t = Flow.uniform(p.ly, 0.0, np.eye(3) * 0.5)
    out.append(("very_dense_periodic", p, t, initial_state(p, t, 800), 300))
    p = EngineParams(lx=40.0, ly=20.0, lz=30.0, diameter=1.0, tau_v=5.0, dt=0.3, collisions=False, seed=2)
    t = Flow.uniform(p.ly, 0.0, D * 20)
    out.append(("no_collisions", p, t, initial_state(p, t, 2000), 200))
    return out


def results(threads=1):
    res = {}
    for name, p, t, s0, nsteps in cases():
        p = dataclasses.replace(p, threads=threads)
        t0 = time.perf_counter()
        s, c = advance(s0, p, t, nsteps)
        stepper, s2, c2, left, j = Stepper(p, t), s0, np.zeros(2, dtype=np.int64), nsteps, 0
        while left:
            k = min(left, (7, 1, 13, 10)[j % 4])
            s2, ck = stepper.advance(s2, k)
            c2, left, j = c2 + ck, left - k, j + 1
        if not (np.array_equal(s.pos, s2.pos) and np.array_equal(s.vel, s2.vel) and np.array_equal(c, c2)):
            sys.exit(f"{name}: calls of 7, 1, 13 and 10 steps differ from one call")
        res.update({f"{name}_pos": s.pos, f"{name}_vel": s.vel, f"{name}_counts": c,
                    f"{name}_offset_step": np.array([s.le_offset, s.step])})
        print(f"{name}: N={s0.n}, {nsteps} steps, collisions {c.tolist()}, {time.perf_counter() - t0:.1f} s",
              flush=True)
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=("save", "check"))
    ap.add_argument("file")
    ap.add_argument("--threads", type=int, default=1,
                    help="threads of the runs (results do not depend on it: check against a save with 1)")
    a = ap.parse_args()
    res = results(a.threads)
    if a.mode == "save":
        np.savez(a.file, **res)
        print(f"saved {len(res)} arrays to {a.file}")
        return
    ref = np.load(a.file)
    bad = sorted(k for k in set(ref.files) | set(res) if k not in ref.files or k not in res
                 or not np.array_equal(ref[k], res[k]))
    print("bit-identical" if not bad else f"DIFFERENT: {bad}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
