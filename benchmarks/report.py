"""Run the benchmarks and rewrite the tables of docs/performance.md.

Run:  python benchmarks/report.py [--quick] [--only NAME ...] [--page docs/performance.md]

Each table of the page sits between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->``; this
script measures it and writes it there, with the host's CPU model, the numba version, the date
and the command in its first line. The page is rewritten after every table, so a run that is
cut keeps what it measured. ``--only`` measures some tables (the ``targets`` table is written
only when every figure it needs was measured in the same run). ``--quick`` uses smaller sizes
and shorter runs (no N = 8e6, shorter sweeps). Every figure and ratio of a table comes from one
run of this script; compare figures only within one table.

Tables: report, engine, whole_run, scaling, kernels, rng, cold_start, compile_kernels, sweep,
groups, kinetic, targets.
"""
import argparse
import datetime
import os
import platform
import re
import sys
import time

import numba

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
PAGE = os.path.join(HERE, os.pardir, "docs", "performance.md")
TABLES = ("engine", "whole_run", "scaling", "kernels", "rng", "cold_start", "compile_kernels", "sweep", "groups",
          "kinetic", "targets")


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


class Page:
    """The page and its marked tables; ``write`` replaces one table and saves the page."""

    def __init__(self, path, command):
        self.path, self.command = path, command
        self.host = (f"{cpu_model()}, {os.cpu_count()} logical CPUs, numba {numba.__version__}, "
                     f"{datetime.date.today().isoformat()}")

    def write(self, name, body, note="", load=None):
        with open(self.path) as f:
            text = f.read()
        busy = f", load average {min(load):.1f}-{max(load):.1f}" if load else ""
        head = f"*{self.host}{busy}; `{self.command}`{'; ' + note if note else ''}.*"
        pattern = re.compile(rf"(<!-- table:{name} -->\n).*?(<!-- /table:{name} -->)", re.S)
        if not pattern.search(text):
            print(f"report.py: no table '{name}' in {self.path}; not written", file=sys.stderr)
            return
        text = pattern.sub(lambda m: m.group(1) + head + "\n\n" + body.strip("\n") + "\n" + m.group(2), text)
        with open(self.path, "w") as f:
            f.write(text)


def md(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


def e(x, digits=3):
    """1.234e7 as '1.23e7'."""
    m, p = f"{x:.{digits - 1}e}".split("e")
    return f"{m}e{int(p)}"


# ---------------------------------------------------------------- the measurements
def engine(q, res):
    import bench_particles as bp
    a = argparse.Namespace(steps=500 if q else 1000, repeat=3, threads=[1, 2],
                           warmup_tau=1.0 if q else 3.0)
    rec = []
    res["kick_rate"] = bp.time_runs(a, rec)
    res["engine"] = rec
    rows = []
    for (run, th) in sorted({(r["run"], r["threads"]) for r in rec}, key=lambda k: (k[1], k[0] != "run13")):
        cells = {r["state"]: r for r in rec if r["run"] == run and r["threads"] == th}
        first = next(iter(cells.values()))
        rows.append([run.replace("run", "run "), first["n"], th, e(first["kick_rate"])]
                    + [f"{e(c['rate'])} ({c['ratio']:.2f})" for c in cells.values()])
    body = md(["case", "N", "threads", "bare kick loop", "initial state", "steady, one call",
               "steady, calls of 10"], rows)
    return body, (f"{a.steps} steps, best of {a.repeat}; steady state after {a.warmup_tau:g} tau_v; "
                  "particle-steps per second, in brackets the ratio to the bare kick loop")


def whole_run(q, res):
    import bench_particles as bp
    a = argparse.Namespace(threads=[1, 2])
    rec = []
    bp.time_whole_run(a, res.get("kick_rate", {}), rec)
    res["whole_run"] = rec
    rows = [[r["threads"], r["calls"], f"{r['seconds']:.2f}", e(r["rate"]), f"{r['pp']} / {r['wall']}",
             f"{r['min_gap']:.4f}"] for r in rec]
    body = md(["threads", "calls", "seconds", "particle-steps per second", "pair / wall collisions",
               "smallest gap / d"], rows)
    return body, f"run 13, 8 tau_v = {rec[0]['steps']} steps of N = {rec[0]['n']} from the initial state"


def scaling(q, res):
    import bench_particles as bp
    from bench_report import cost_against_n
    sizes = (1000, 10_000, 100_000, 1_000_000) + (() if q else (8_000_000,))
    rows = cost_against_n(bp.setup, sizes, 20, 30, 100_000, echo=print)
    res["scaling"] = rows
    out = [[f"{r['n']:.0e}".replace("e+0", "e"), f"{r['ns']:.1f}", f"{r['ratio']:.2f}", f"{r['kick_ns']:.1f}",
            f"{r['bytes']:.0f}", e(r["rate2"]) if "rate2" in r else "", f"{r['efficiency2']:.2f}" if "rate2" in r
            else "", f"{r['bytes2']:.0f}" if "rate2" in r else "", f"{r['setup_s']:.1f}"] for r in rows]
    body = md(["N", "ns per particle-step", "ratio to 1e3", "bare kick loop, ns", "work bytes per particle",
               "2 threads: particle-steps per second", "per-core efficiency", "work bytes, 2 threads",
               "set-up s"], out)
    return body, ("run 13's phi, box grown in x and z; steps 31-50 from the initial state, one thread unless "
                  "said; each N repeated to about 4e6 particle-steps, the median")


def kernels(q, res):
    import kernel_profile as kp
    runs = ((10_000, 30, 500), (100_000, 30, 40)) if q else ((10_000, 30, 2000), (1_000_000, 30, 40))
    cols, names = [], {}
    for n, warmup, steps in runs:
        timed, shares = kp.profile(n, warmup, steps, 1)
        total = sum(shares.values())
        ns = {k: timed["ns"] * v / total for k, v in shares.items()}
        cols.append((n, warmup, steps, timed, ns))
        for k, v in ns.items():
            names[k] = max(names.get(k, 0.0), v)
    share = {k: max(c[4].get(k, 0.0) / c[3]["ns"] for c in cols) for k in names}
    big = [k for k in sorted(names, key=lambda k: -names[k]) if share[k] >= 0.03][:10]
    rows = [[f"`{k}`" if "." in k and not k.startswith("(") else k] + [f"{c[4].get(k, 0.0):.1f}" for c in cols]
            for k in big]
    rows.append(["the rest"] + [f"{sum(v for k, v in c[4].items() if k not in big):.1f}" for c in cols])
    rows.append(["in all (measured)"] + [f"{c[3]['ns']:.1f}" for c in cols])
    res["kernels"] = cols
    body = md(["kernel"] + [f"N = {n:.0e}, steps {w + 1}-{w + s}".replace("e+0", "e") for n, w, s, _, _ in cols],
              rows)
    return body, ("`benchmarks/kernel_profile.py`, one thread, run 13's phi; ns per particle-step: each kernel's "
                  "share of the perf samples times the measured cost")


def rng(q, res):
    import bench_rng
    n, steps, repeat = (8000, 100, 3) if q else (8000, 300, 5)
    ns, _ = bench_rng.measure(n, steps, repeat)
    res["rng"] = ns
    bm = ns["box_muller"]
    rows = [["`_normals3`: Box-Muller on one Philox block (the reference)", f"{bm:.1f}", "1.00"],
            ["`gauss3`: ziggurat", f"{ns['ziggurat']:.1f}", f"{bm / ns['ziggurat']:.2f}"],
            ["`gauss3_rows`: ziggurat, 64 rows at a time (per row)", f"{ns['rows']:.1f}", f"{bm / ns['rows']:.2f}"],
            ["two Philox blocks alone (the floor of `gauss3`)", f"{ns['philox2']:.1f}", f"{bm / ns['philox2']:.2f}"]]
    return md(["kernel", "ns per call (3 normals)", "Box-Muller / this"], rows), \
        f"`benchmarks/bench_rng.py`, {n} particles x {steps} steps, one thread, best of {repeat}"


def cold_start(q, res):
    import cold_start as cs
    rows, data = [], {}
    for th in (1,) if q else (1, 2):
        cold, warm = cs.cold_start(th)
        data[th] = (cold, warm)
        ker = cold["kernels"].values()
        rows.append([th, f"{sum(r[1] for r in ker):.1f} ({sum(r[4] for r in ker):.1f})", len(cold["kernels"]),
                     f"{cold['run_s']:.1f}", f"{warm['import_s']:.2f}", f"{warm['run_s']:.2f}", f"{warm['write_s']:.2f}",
                     f"{warm['import_s'] + warm['run_s'] + warm['write_s']:.2f}",
                     len(warm["kernels"]), ", ".join(warm["imported"]) or "none"])
    res["cold_start"] = data
    body = md(["threads", "compiling, CPU s (LLVM)", "kernels", "first run, wall s", "warm: import s",
               "first run s", "its file s", "in all s", "compiled again", "heavy libraries imported"], rows)
    whole = cs.whole_runs()
    res["cold_start_whole"] = whole
    body += "\n\n" + md(["`ffs run`, compiled", "cold wall s", "cold CPU s", "of it compiling", "warm wall s",
                          "warm CPU s"],
                         [[mode, f"{r['cold_s']:.1f}", f"{r['cold_cpu_s']:.1f}", f"{r['cold_cpu_s'] - r['warm_cpu_s']:.1f}",
                           f"{r['warm_s']:.2f}", f"{r['warm_cpu_s']:.2f}"]
                          for mode, r in ((m, whole[m]) for m in ("in-process", "parallel"))])
    body += (f"\n\nFirst task of a fresh one-worker Dask LocalCluster on that cache: "
             f"{whole['dask']['first_task_s']:.2f} s (cluster start {whole['dask']['cluster_start_s']:.1f} s).")
    return body, ("`benchmarks/cold_start.py`: `simulate` of run 13's set-up, 200 particles, 40 steps, from an "
                  "empty numba cache compiled in-process, then from that cache; then the whole `ffs run` of it, "
                  "compiled in-process and in parallel")


def compile_kernels(q, res):
    if "cold_start" not in res:
        cold_start(q, res)
    cold = res["cold_start"][1][0]
    top = sorted(cold["kernels"].items(), key=lambda kv: -kv[1][1])
    rows = [[f"`{k.removeprefix('ffs.particles.')}`", f"{v[1]:.1f}", f"{v[4]:.1f}"] for k, v in top[:8]]
    rest = top[8:]
    rows.append([f"the other {len(rest)}", f"{sum(v[1] for _, v in rest):.1f}", f"{sum(v[4] for _, v in rest):.1f}"])
    return md(["kernel", "own CPU s", "of it LLVM"], rows), "the one-thread cold start of the table above"


def sweep(q, res):
    import bench_sweep
    argv = (["--cases", "table1:13", "--ensembles", "2", "--warmup-tau", "0.5", "--sample-tau", "0.5",
             "--overhead-tasks", "4"] if q else [])
    args = bench_sweep.parser().parse_args(argv)
    results, identical, proj = bench_sweep.measure(args, echo=print)
    res["sweep"] = (results, proj)
    rows = [[r["workers"], f"{r['cluster_start_s']:.1f}", f"{r['first_task_s']:.1f}", f"{r['wall_s']:.1f}",
             f"{r['sum_step_s']:.1f}", f"{r['sum_simulate_s']:.1f}", f"{r['efficiency']:.2f}",
             f"{r['sum_simulate_s'] / (r['workers'] * r['wall_s']):.2f}"] for r in results]
    ov = next(r["overhead_per_task_s"] for r in results if r["overhead_per_task_s"])
    body = md(["workers", "cluster start s", "first task s", "sweep wall s", "sum of step s", "sum of simulate s",
               "efficiency (step)", "(simulate)"], rows)
    body += "\n\n" + md(["per task, warm worker", "seconds"], [
        ["in all (wall less the step loops)", f"{ov['per_task_s']:.3f}"],
        ["Dask's dispatch", f"{ov['dask_dispatch_s']:.3f}"],
        ["the run's set-up inside `simulate`", f"{ov['run_set_up_s']:.3f}"],
        ["the files and the rest", f"{ov['files_and_rest_s']:.3f}"]])
    body += (f"\n\nMember files identical on {min(args.workers)} and {max(args.workers)} workers: "
             f"{'yes' if identical else 'NO'}. Table 1 x 20 members x 8 tau_v ({proj['particle_steps']:.3g} "
             f"particle-steps) projected at {proj['wall_s'] / 60:.0f} min on {proj['cores']} workers at these rates.")
    cases = " ".join(args.cases)
    return body, (f"`benchmarks/bench_sweep.py`: {cases}, {args.ensembles} members each, "
                  f"{args.warmup_tau:g} + {args.sample_tau:g} tau_v; {args.overhead_tasks} tiny tasks for the overhead")


def groups(q, res):
    import flight_groups
    rows = []
    for n, warmup in ((None, 1800), (100_000 if q else 1_000_000, 30)):
        calls = flight_groups.groups(n, warmup, 3, 7, echo=print)
        ws = sorted({c["window"] for c in calls})
        rows.append([calls[0]["n"], warmup, "-".join(map(str, (ws[0], ws[-1]) if len(ws) > 1 else ws)),
                     f"{min(c['pairs'] for c in calls):.4f}-{max(c['pairs'] for c in calls):.4f}",
                     f"{min(c['alone'] for c in calls):.3f}-{max(c['alone'] for c in calls):.3f}",
                     f"{min(c['mean'] for c in calls):.2f}-{max(c['mean'] for c in calls):.2f}",
                     max(c["largest"] for c in calls)])
    return md(["N", "after steps", "window", "pairs per particle", "share with no partner",
               "mean size of the other groups", "largest"], rows), \
        "`benchmarks/flight_groups.py`, run 13's phi, 3 calls of 7 steps"


def kinetic(q, res):
    import bench_kinetic as bk
    cases = [("A 2-D, D_xy != 0", bk.TAU, bk.D_OFF, 0.0, c, "^2") for c in ((24, 48) if q else (16, 32, 48, 96))]
    cases += [("D 3-D, section 3.1 tensor", bk.TAU3, bk.D3, 0.0, c, "^3") for c in ((16,) if q else (16, 24))]
    rows = []
    for label, tau, D, shear, cells, dim in cases:
        wall, err, dofs = bk.ours(tau, D, shear, cells)
        rows.append([label, f"Q2, {cells}{dim} cells", dofs, f"{wall:.2f}", f"{err:.1e}"])
    return md(["case", "grid", "unknowns", "wall s", "relative L2 error"], rows), \
        "`ffs.kinetic.solve_steady` as in `benchmarks/bench_kinetic.py`"


def targets(q, res):
    need = ("engine", "whole_run", "scaling", "cold_start", "sweep")
    if any(k not in res for k in need):
        return None, None
    rows = []

    def row(target, ok, figure):
        rows.append([target, "met" if ok else "not met", figure])

    eng = res["engine"]
    per_core = {th: min(r["rate"] / th for r in eng if r["threads"] == th) for th in (1, 2)}
    row(">= 1e7 particle-steps per second per core, end to end (runs 13 and 1)", min(per_core.values()) >= 1e7,
        "; ".join(f"{th} thread(s): at least {e(v)} per core" for th, v in per_core.items()))
    ratios = {th: [r["ratio"] for r in eng if r["threads"] == th] for th in (1, 2)}
    row(">= half the bare kick loop", min(min(v) for v in ratios.values()) >= 0.5,
        "; ".join(f"{th} thread(s): {min(v):.2f}-{max(v):.2f}" for th, v in ratios.items()))
    one = [r for r in res["whole_run"] if r["threads"] == 1]
    row("whole of run 13 (8 tau_v) in <= 10 s on one core", max(r["seconds"] for r in one) <= 10,
        ", ".join(f"{r['seconds']:.1f} s ({r['calls']})" for r in one))
    sc = res["scaling"]
    row(f"flat cost from 1e3 to {sc[-1]['n']:.0e}".replace("e+0", "e") + " particles, <= 1.3x",
        sc[-1]["ratio"] <= 1.3, f"{sc[-1]['ratio']:.2f}x")
    b1, b2 = max(r["bytes"] for r in sc), max(r.get("bytes2", 0) for r in sc)
    row("work arrays <= 300 B per particle", max(b1, b2) <= 300, f"{b1:.0f} B on one thread, {b2:.0f} with threads")
    cold, warm = res["cold_start"][1]
    comp = sum(r[1] for r in cold["kernels"].values())
    row("<= 15 s of compiling on a first run", comp <= 15, f"{comp:.1f} CPU s")
    w = warm["import_s"] + warm["run_s"] + warm["write_s"]
    row("warm overhead (import, first run from the cache, its file) < 2 s", w < 2, f"{w:.2f} s")
    results, proj = res["sweep"]
    two = results[-1]
    row(f"sweep on {two['workers']} local workers at parallel efficiency >= 0.9", two["efficiency"] >= 0.9,
        f"{two['efficiency']:.2f}")
    ov = next(r["overhead_per_task_s"] for r in results if r["overhead_per_task_s"])["per_task_s"]
    row("per-task overhead on a warm worker < 1 s", ov < 1, f"{ov:.2f} s")
    row(f"Table 1 x 20 members in < 15 min on {proj['cores']} cores", proj["wall_s"] < 900,
        f"projected {proj['wall_s'] / 60:.0f} min")
    big = [r for r in sc if r.get("projected_h")]
    if big:
        row("8 tau_v of `table1:13:x1000` in <= 1 h on 2 cores", big[0]["projected_h"] <= 1,
            f"projected {big[0]['projected_h']:.1f} h from steps 31-50 (a lower bound)")
    note = "from the tables of this run"
    if res.get("max_load", 0) > os.cpu_count():
        note += (f"; the host was busier than its CPUs (load average up to {res['max_load']:.1f} on "
                 f"{os.cpu_count()}), so a status may reflect the contention rather than the code")
    return md(["target", "status", "this run"], rows), note


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes and shorter runs")
    ap.add_argument("--only", nargs="+", choices=TABLES, help="measure only these tables")
    ap.add_argument("--page", default=PAGE)
    a = ap.parse_args(argv)
    command = "report.py" + (" --quick" if a.quick else "")
    page = Page(a.page, command + (" --only " + " ".join(a.only) if a.only else ""))
    res = {}
    t0 = time.perf_counter()
    for name in a.only or TABLES:
        t, load = time.perf_counter(), os.getloadavg()[0]
        res["max_load"] = max(res.get("max_load", 0.0), load)
        print(f"== {name}", flush=True)
        body, note = globals()[name](a.quick, res)
        res["max_load"] = max(res["max_load"], os.getloadavg()[0])
        if body is not None:
            page.write(name, body, note, (load, os.getloadavg()[0]) if name != "targets" else None)
        print(f"== {name}: {time.perf_counter() - t:.0f} s", flush=True)
    minutes = (time.perf_counter() - t0) / 60
    if not a.only:
        page.write("report", f"All tables below were made by `python benchmarks/{command}` in {minutes:.0f} min. The "
                             "load average (1 minute, at the start and the end of each table) counts the "
                             "benchmark and the host's other work.")
    print(f"report.py: {minutes:.1f} min")


if __name__ == "__main__":
    main()
