"""How independent the flight's collisions are: the groups of a collision window's pair list.

Run:  python benchmarks/flight_groups.py [--n N] [--warmup STEPS] [--calls 5] [--steps 7]

Run 13's set-up (bench_particles.setup; with --n the box grows in x and z) is advanced by
--warmup steps, then by --calls calls of --steps steps. After each call the pair list of the
collision window in force (the pairs whose window boxes overlap: every pair that can collide
within the window, escaped particles apart) is split into connected groups
(scipy.sparse.csgraph). Prints the pairs per particle, the share of particles with no partner,
the mean and largest size of the other groups, and the collisions of the call. Particles of
different groups cannot meet within the window unless one escapes its box, so their events
could be processed apart: group by group in space order, and on different threads.
"""
import argparse

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from bench_particles import setup
from ffs.particles.engine import Stepper


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=None, help="particles (default: run 13's 8009)")
    ap.add_argument("--warmup", type=int, default=1800, help="steps before the first call")
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--steps", type=int, default=7, help="steps per call")
    a = ap.parse_args(argv)
    groups(a.n, a.warmup, a.calls, a.steps, echo=print)


def groups(n=None, warmup=1800, calls=5, steps=7, echo=print):
    """A dict per call: window, pairs per particle, share alone, mean and largest other group."""
    p, tables, state, _ = setup("run13", 1, n=n)
    stepper = Stepper(p, tables)
    state, _ = stepper.advance(state, warmup)
    n = state.n
    echo(f"run 13, N = {n}, after {warmup} steps; per call of {steps} steps:")
    rows = []
    for _ in range(calls):
        state, counts = stepper.advance(state, steps)
        ws = stepper._ws[2]                       # the work arrays of the last call
        npairs = int(ws.window[0])
        pairs = ws.pairs[:npairs, :2].astype(np.int64)
        graph = coo_matrix((np.ones(npairs), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
        _, label = connected_components(graph, directed=False)
        size = np.bincount(label)
        rows.append(dict(n=n, window=int(stepper.tuner.best), pairs=npairs / n, alone=float(np.mean(size[label] == 1)),
                         mean=float(size[size > 1].mean()), largest=int(size.max())))
        echo(f"  window of {stepper.tuner.best} steps: {npairs / n:.4f} pairs per particle; "
              f"{np.mean(size[label] == 1):.4f} of the particles alone; the other groups "
              f"{size[size > 1].mean():.2f} on average, at most {size.max()}; "
              f"collisions pp={counts[0]} wall={counts[1]}")
    return rows


if __name__ == "__main__":
    main()
