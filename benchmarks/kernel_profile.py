"""Where the engine's time goes, kernel by kernel: a sampling profile with Linux ``perf``.

Run:  python benchmarks/kernel_profile.py [--n 1000000] [--warmup 30] [--steps 40] [--threads 1]

A child process compiles the engine into a fresh ``NUMBA_CACHE_DIR`` (so that every
kernel's LLVM module is at hand: about a minute), sets up run 13 as bench_particles.py does
(the box grown in x and z for ``--n``) and advances ``--warmup`` steps; ``perf record``
samples only the ``--steps`` steps after them (the child switches it on and off through
perf's control fifo). At exit the child writes ``/tmp/perf-PID.map``, the address of every
function numba compiled, so that perf can name the machine code. Printed: each kernel's
share of the samples and its CPU ns per particle-step (with threads, the samples of every
thread: one that waits for the others spins in the OpenMP runtime). A kernel that LLVM
inlined into its caller counts as the caller (the step loop holds the window build's
serial passes and the flight's small phases), the ``prange`` loops of a kernel as that
kernel. Needs ``perf`` on the PATH and permission to sample one's own
processes (``kernel.perf_event_paranoid`` <= 2).
"""
import argparse
import collections
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

CHILD = r"""
import atexit, json, os, sys, time
sys.path.insert(0, sys.argv[1])
import bench_particles as bp
from numba.core.registry import CPUDispatcher
from ffs.particles.engine import Stepper

def write_map():
    # each function under its own name, and a parfor's loop body under its kernel's
    addrs = {}
    for name, mod in list(sys.modules.items()):
        if name.startswith("ffs"):
            for obj in list(vars(mod).values()):
                if isinstance(obj, CPUDispatcher):
                    owner = obj.py_func.__module__ + "." + obj.py_func.__qualname__
                    for cres in obj.overloads.values():
                        lib = cres.library
                        for fn in lib.get_defined_functions():
                            if not fn.is_declaration:
                                label = fn.name if "ffs9particles" in fn.name else "parfor of " + owner
                                addrs.setdefault(lib.get_pointer_to_function(fn.name), label)
    items = sorted((a, f) for a, f in addrs.items() if a)
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as fh:
        for (a, f), (b, _) in zip(items, items[1:] + [(items[-1][0] + 4096, None)]):
            fh.write(f"{a:x} {min(b - a, 1 << 20):x} {f}\n")

def control(word):
    with open(ctl, "w") as fh:
        fh.write(word + "\n")
    time.sleep(0.1)

atexit.register(write_map)
ctl = sys.argv[2]
n, warmup, steps, threads = (int(v) for v in sys.argv[3:7])
p, tables, state, _ = bp.setup("run13", threads, n=n)
stepper = Stepper(p, tables)
state, _ = stepper.advance(state, warmup)
control("enable")
t = time.perf_counter()
state, counts = stepper.advance(state, steps)
wall = time.perf_counter() - t
control("disable")
print(json.dumps({"ns": wall / (n * steps) * 1e9, "k": int(stepper.tuner.best), "pid": os.getpid()}))
"""


def kernel_name(symbol):
    """'module.function' of a numba symbol (_ZN3ffs9particles<len>module<len>function...),
    or of the kernel whose parallel loop it is."""
    if symbol.startswith("parfor of ffs.particles."):
        return symbol[len("parfor of ffs.particles."):].replace("<locals>.", "") + " (its prange loops)"
    i = symbol.find("ffs9particles")
    if i < 0:
        return None
    rest, names = symbol[i + len("ffs9particles"):], []
    while rest[:1].isdigit():
        digits = re.match(r"\d+", rest).group(0)
        size = int(digits)
        names.append(rest[len(digits):len(digits) + size])
        rest = rest[len(digits) + size:]
    return ".".join(names).replace("_3clocals_3e.", "")


def profile(n=1_000_000, warmup=30, steps=40, threads=1):
    """(timed, shares): the child's {"ns", "k", "pid"} and each kernel's share of the samples
    (percent, summed over the threads)."""
    if shutil.which("perf") is None:
        sys.exit("kernel_profile.py needs Linux perf on the PATH")
    bench = os.path.dirname(os.path.abspath(__file__))
    with tempfile.TemporaryDirectory() as tmp:
        data, ctl = os.path.join(tmp, "perf.data"), os.path.join(tmp, "ctl")
        os.mkfifo(ctl)
        env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(tmp, "cache")}
        # perf starts with its events off and the child switches them on for the timed steps
        out = subprocess.run(["perf", "record", "-q", "-F", "999", "-o", data, "--delay=-1", "--control",
                              f"fifo:{ctl}", "--", sys.executable, "-c", CHILD, bench, ctl, str(n), str(warmup),
                              str(steps), str(threads)], env=env, capture_output=True, text=True)
        if out.returncode != 0:
            sys.exit(f"perf record failed (exit {out.returncode}):\n{out.stderr[-3000:]}")
        timed = json.loads(out.stdout.strip().splitlines()[-1])
        report = subprocess.run(["perf", "report", "-i", data, "--no-children", "--sort", "dso,sym", "--stdio",
                                 "--field-separator", "\t"], check=True, capture_output=True, text=True).stdout
        os.remove(f"/tmp/perf-{timed['pid']}.map")
    shares = collections.Counter()
    for line in report.splitlines():
        fields = line.split("\t")
        if len(fields) < 3 or not fields[0].strip().endswith("%"):
            continue
        share, dso, sym = float(fields[0].strip()[:-1]), fields[1].strip(), fields[2].split("] ", 1)[-1].strip()
        shares[kernel_name(sym) or ("(threads waiting: the OpenMP runtime)" if "omp" in dso else
                                    "(the OS kernel)" if "kernel" in dso else "(other: Python, numpy, libc)")] += share
    return timed, shares


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--warmup", type=int, default=30)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    if a.n < 2 or a.steps < 1 or a.warmup < 0 or a.threads < 1:
        ap.error("--n must be >= 2, --steps >= 1, --warmup >= 0 and --threads >= 1")
    timed, shares = profile(a.n, a.warmup, a.steps, a.threads)
    total = sum(shares.values())
    print(f"run 13's phi, N = {a.n}, {a.threads} thread(s), steps {a.warmup + 1}-{a.warmup + a.steps}: "
          f"{timed['ns']:.1f} ns per particle-step (window of {timed['k']} steps)")
    # every thread is sampled, the waiting ones too: CPU ns = share x wall ns x threads
    print(f"{'share':>6}  {'CPU ns':>6}  kernel")
    for name, share in shares.most_common():
        if share / total >= 0.002:
            print(f"{100 * share / total:5.1f}%  {timed['ns'] * a.threads * share / total:6.1f}  {name}")


if __name__ == "__main__":
    main()
