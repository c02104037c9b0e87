"""Two versions of the engine timed back to back: run 13 in the steady state and the bare kick loop.

Run:  python benchmarks/ab_steady.py BASE [NEW] [--rounds 3] [--threads 1] [--repeat 9]
      [--n N --warmup 30 --steps 20 [--shuffle]]

BASE and NEW are the roots of two checkouts (NEW defaults to this one; a second checkout:
``git worktree add /tmp/base REV``). A checkout with a ``src/ffs`` folder is imported from
``src``; one with the root-folder layout through a folder of links that maps ``theory/``,
``flow/``, ``kinetic/`` and ``particles/`` into ``ffs`` as pyproject.toml does. Each round
runs one child process per version, alternating, each with its own warm numba cache (the
version's __pycache__). A child sets up run 13 as bench_particles.py does, advances 1800
steps (the window tuner settles), and times calls of 500 steps of the engine and of the bare
kick loop, best of --repeat. With ``--n`` the box grows in x and z to N particles at run
13's phi (as bench_particles.py --scaling does), and ``--warmup`` and ``--steps`` set the
steps before and in each timed call; ``--shuffle`` permutes the particles first, as a long
run mixes them in space (the rows of an initial state are in the order they were placed).
The host is shared and its speed drifts over minutes, so only the ratios of neighbouring
children mean much: the median ratio NEW / BASE is printed.
"""
import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile

CHILD = r"""
import json, math, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
import bench_particles as bp
from ffs.particles.engine import Stepper, kick_steps
threads, repeat = int(sys.argv[2]), int(sys.argv[3])
size, warmup, steps, shuffle = json.loads(sys.argv[4])
p, tables, state, _ = bp.setup("run13", threads, n=size)
if shuffle:
    perm = np.random.default_rng(0).permutation(state.n)
    state = type(state)(np.ascontiguousarray(state.pos[perm]), np.ascontiguousarray(state.vel[perm]))
stepper = Stepper(p, tables)
state, _ = stepper.advance(state, warmup)
n = state.n
def best(fn):
    b = math.inf
    for _ in range(repeat):
        t = time.perf_counter(); fn(); b = min(b, time.perf_counter() - t)
    return b / (n * steps) * 1e9
engine = best(lambda: stepper.advance(state, steps))
pos, vel = np.array(state.pos), np.array(state.vel)
kick_steps(pos, vel, p, tables, 2)
kicks = best(lambda: kick_steps(pos, vel, p, tables, steps))
print(json.dumps({"engine": engine, "kicks": kicks, "window": int(stepper.tuner.best)}))
"""


def importable(checkout):
    """The folder to put on PYTHONPATH so that ``import ffs`` imports ``checkout``."""
    root = os.path.abspath(checkout)
    if os.path.isdir(os.path.join(root, "src", "ffs")):
        return os.path.join(root, "src")
    if os.path.isdir(os.path.join(root, "ffs")) and os.path.isfile(os.path.join(root, "ffs", "__init__.py")):
        if os.path.basename(root) == "src":
            return root
        links = os.path.join(tempfile.gettempdir(), "ffs-ab-" + hashlib.sha1(root.encode()).hexdigest()[:12])
        pkg = os.path.join(links, "ffs")
        os.makedirs(pkg, exist_ok=True)
        targets = {name: os.path.join(root, "ffs", name) for name in os.listdir(os.path.join(root, "ffs"))
                   if name != "__pycache__"}
        targets.update({sub: os.path.join(root, sub) for sub in ("theory", "flow", "kinetic", "particles")})
        for name, target in targets.items():
            if not os.path.lexists(os.path.join(pkg, name)):
                os.symlink(target, os.path.join(pkg, name))
        return links
    sys.exit(f"ab_steady.py: {checkout} is not the root of an ffs checkout")


def child(src, threads, repeat, run):
    env = {**os.environ, "PYTHONPATH": importable(src)}
    bench = os.path.dirname(os.path.abspath(__file__))
    out = subprocess.run([sys.executable, "-c", CHILD, bench, str(threads), str(repeat), json.dumps(run)], env=env,
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new", nargs="?", default=here)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--n", type=int, default=None, help="particles (default: run 13's 8009)")
    ap.add_argument("--warmup", type=int, default=None, help="steps before timing (default 1800, with --n 30)")
    ap.add_argument("--steps", type=int, default=None, help="steps per timed call (default 500, with --n 20)")
    ap.add_argument("--shuffle", action="store_true", help="permute the particles of the initial state")
    a = ap.parse_args(argv)
    warmup = a.warmup if a.warmup is not None else 1800 if a.n is None else 30
    steps = a.steps if a.steps is not None else 500 if a.n is None else 20
    if (a.n is not None and a.n < 2) or warmup < 0 or steps < 1 or a.rounds < 1 or a.repeat < 1:
        ap.error("--n must be >= 2, --warmup >= 0, and --steps, --rounds and --repeat >= 1")
    run = [a.n, warmup, steps, a.shuffle]
    for src in (a.base, a.new):         # compile or load each version's kernels once
        child(src, a.threads, 1, [a.n, 0, 1, False])
    ratios = {"engine": [], "kicks": []}
    print(f"run 13's phi, N = {a.n or 8009}{', shuffled' if a.shuffle else ''}, after {warmup} steps, "
          f"{a.threads} thread(s), ns per particle-step (best of {a.repeat} x {steps} steps)")
    for r in range(a.rounds):
        base = child(a.base, a.threads, a.repeat, run)
        new = child(a.new, a.threads, a.repeat, run)
        for k in ratios:
            ratios[k].append(new[k] / base[k])
        print(f"round {r + 1}: base engine {base['engine']:.1f} kicks {base['kicks']:.1f} (window {base['window']})"
              f" | new engine {new['engine']:.1f} kicks {new['kicks']:.1f} (window {new['window']})")
    print(f"median new / base: engine {statistics.median(ratios['engine']):.3f}, "
          f"bare kicks {statistics.median(ratios['kicks']):.3f}")


if __name__ == "__main__":
    main()
