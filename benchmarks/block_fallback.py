"""How often an optimistic block flight would fall back to the serial flight (docs/particles.md,
section 5): measured on the engine's own steps, before such a flight is built.

Run:  python benchmarks/block_fallback.py [--n 1000000] [--blocks 8 16 64] [--steps 5] [--warmup 30]
      [--axis x z] [--dense-n 100000]

The design: each step the box is cut into B slabs along x (or z) by the start-of-step positions;
a particle within d + s_i + s_max of a slab face (s = dt |v_x| after the kick, the component
normal to the faces: a pair can only meet if their centres are that close along it) is in the
rim, the rest in the interior; a block resolves the events of its interior particles on its own thread
and is redone serially when a particle it changed came within interaction range of its rim
(d + s'_i + s_max of the rim's inner edge, s'_i = dt max(|v_x| before, after)); the rim's events
are resolved serially. A particle is *changed* in a step when it had an event: its velocity at
the end of the step differs from its kicked velocity (``kick_steps`` of the same step, the
engine's bits). For runs 13 and 1 of bench_particles.py's ``setup`` (the box grown in x and z
to --n) and a dense periodic box (phi = 0.25), printed per B: the fraction of blocks redone and
of the changed particles resolved serially (rim and redone blocks), and the fraction that a
finer rule would leave serial (only the changed particles of the rim and of the band next to
it), averaged over --steps steps after --warmup steps.
"""
import argparse
import math

import numpy as np

from bench_particles import setup
from ffs.particles.engine import EngineParams, Flow, Stepper, initial_state, kick_steps


def dense(n):
    """A periodic box at phi = 0.25 holding n spheres (d = 1)."""
    side = (n * math.pi / 6.0 / 0.25) ** (1.0 / 3.0)
    p = EngineParams(lx=side, ly=side, lz=side, diameter=1.0, tau_v=2.0, dt=0.1, y_boundary="periodic", seed=11,
                     restitution=0.9)
    tables = Flow.uniform(p.ly, 0.0, np.eye(3) * 0.5).tables()
    return p, tables, initial_state(p, tables, n)


def fallback(p, pos, vel_kick, vel_end, blocks, axis):
    """(fraction of blocks redone, fraction of changed particles resolved serially, the same
    if only the changed particles near the rim were redone, changed particles per particle)
    of one step, for a cut into ``blocks`` slabs along ``axis``."""
    changed = np.any(vel_end != vel_kick, axis=1)
    dt, d, length = p.dt, p.diameter, (p.lx, p.ly, p.lz)[axis]
    s = dt * np.abs(vel_kick[:, axis])
    s_out = dt * np.maximum(np.abs(vel_kick[:, axis]), np.abs(vel_end[:, axis]))
    smax = s.max()
    width = length / blocks
    x = pos[:, axis]
    block = np.minimum((x / width).astype(np.int64), blocks - 1)
    face = np.minimum(x - block * width, (block + 1) * width - x)     # distance to the nearer face
    rim = face < d + s + smax
    rim_width = d + 2.0 * smax          # the widest rim: an interior particle is at least this far in
    near = changed & ~rim & (face - rim_width < d + s_out + smax)
    redone = np.zeros(blocks, bool)
    redone[np.unique(block[near])] = True
    serial = changed & (rim | redone[block])
    local = changed & (rim | near)      # were only the changed particles near the rim redone
    m = max(1, changed.sum())
    return redone.mean(), serial.sum() / m, local.sum() / m, changed.mean()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--blocks", type=int, nargs="+", default=[8, 16, 64])
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=30)
    ap.add_argument("--dense-n", type=int, default=100_000)
    ap.add_argument("--axis", nargs="+", default=["x", "z"], choices=["x", "z"])
    a = ap.parse_args()
    cases = [(f"run{r}", *setup(f"run{r}", 1, n=a.n)[:3]) for r in (13, 1)] + [("dense", *dense(a.dense_n))]
    for name, p, tables, s0 in cases:
        stepper = Stepper(p, tables)
        s, _ = stepper.advance(s0, a.warmup)
        out = {(ax, b): [] for ax in a.axis for b in a.blocks}
        for _ in range(a.steps):
            vel_kick = np.array(s.vel)
            kick_steps(np.array(s.pos), vel_kick, p, tables, 1, step0=s.step)
            s1, _ = stepper.advance(s, 1)
            for ax, b in out:
                out[ax, b].append(fallback(p, np.asarray(s.pos), vel_kick, np.asarray(s1.vel), b, "xyz".index(ax)))
            s = s1
        for ax, b in out:
            f = np.mean(out[ax, b], axis=0)
            width = (p.lx if ax == "x" else p.lz) / b
            print(f"{name}: N={s0.n}, B={b:3d} slabs along {ax} of {width:.1f}: blocks redone {f[0]:.3f}, changed particles "
                  f"resolved serially {f[1]:.3f} (near the rim alone: {f[2]:.3f}; changed per particle and step "
                  f"{f[3]:.4f})", flush=True)


if __name__ == "__main__":
    main()
