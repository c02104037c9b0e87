"""The ``ffs`` command line: parses arguments and calls the application's API.

Each handler turns the parsed arguments into one call (:func:`ffs.runs.run_config`,
:func:`ffs.sweep.run_sweep`, :func:`ffs.report.write_report`, :func:`ffs.reproduce.reproduce`,
:func:`ffs.theory_report.write_theory_report`); the modules behind them are imported by the
handler, so that ``ffs --help`` stays fast.

Exit codes (docs/configuration.md): 0 done; 1 a run failed (or output could not be written);
2 a usage error (argparse); 3 bad input: a configuration, a flow profile or a result file.
Each failure prints one line on stderr, ``ffs COMMAND: error: ...``; ``--debug`` adds the
traceback. ``--json`` prints the summary as JSON on stdout (and the progress lines on stderr).
SIGINT (Ctrl-C) and SIGTERM stop a command within a second or two with exit code 128 + the
signal's number (130, 143) and one line naming the case and the checkpoints to resume from
(:mod:`ffs.particles.run.interrupt`).
"""
import argparse
import json
import os
import signal
import sys
import contextlib
import time
import tomllib
import traceback
import warnings

from . import __version__
from .batch.outputs import summary_path

__all__ = ["build_parser", "main", "parse_overrides", "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE", "EXIT_INPUT"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INPUT = 0, 1, 2, 3


def parse_overrides(items):
    """``key=value`` pairs (values parsed as TOML scalars, else kept as text) -> dict."""
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"--set expects key=value, got {item!r}")
        try:
            out[key.strip()] = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            out[key.strip()] = value.strip()
    return out


def _progress(args):
    """None (a bar on a terminal), True (--progress: also in a log) or False (--no-progress)."""
    return True if args.progress else (False if args.no_progress else None)


def _add_progress(p):
    shown = p.add_mutually_exclusive_group()
    shown.add_argument("--progress", action="store_true",
                       help="progress even when stderr is not a terminal (a batch log: a line a minute)")
    shown.add_argument("--no-progress", action="store_true", help="no progress bar")


def _echo(args):
    """Where the progress lines go: stdout, or stderr when stdout carries the --json summary."""
    stream = sys.stderr if getattr(args, "json", False) else sys.stdout
    return lambda line: print(line, file=stream)


def _emit(args, summary):
    if getattr(args, "json", False):
        print(json.dumps(summary, indent=1, allow_nan=False))


def _summaries(paths):
    """{path: summary} of the result files (their .summary.json beside them)."""
    out = {}
    for p in paths:
        side = summary_path(p)
        if os.path.isfile(side):
            with open(side) as fh:
                out[p] = json.load(fh)
    return out


def _where(args):
    """{workers, scheduler} of --workers / --scheduler (or $FFS_SCHEDULER): a LocalCluster of one
    worker per core by default, 0 workers: in this process."""
    if args.scheduler and args.workers is not None:
        raise ValueError("give --workers or --scheduler, not both")
    scheduler = args.scheduler or (os.environ.get("FFS_SCHEDULER") if args.workers is None else None)
    if scheduler:
        return {"workers": 0, "scheduler": scheduler}
    if args.workers is None:
        from ffs.batch.cluster import default_workers

        return {"workers": default_workers(), "scheduler": None}
    return {"workers": args.workers, "scheduler": None}


def _add_where(p):
    p.add_argument("--workers", type=int, default=None,
                   help="Dask LocalCluster of N single-threaded worker processes (default: one per core); "
                        "0 runs in this process")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://host:8786 (default: $FFS_SCHEDULER); "
                        "the output folder must be shared with its workers")


def _theory(args):
    from .theory_report import write_theory_report

    out = write_theory_report(args.out)
    _echo(args)(f"wrote {out}")
    _emit(args, {"report": out})


def _warn_single(args):
    """--workers / --scheduler do nothing for one run (it runs in this process): say so."""
    if args.ensembles == 1 and (args.workers is not None or args.scheduler):
        print(f"ffs {args.command}: warning: --workers/--scheduler have no effect on a single run "
              "(it runs in this process)", file=sys.stderr)


def _run(args):
    from .runs import run_config

    _warn_single(args)
    paths = run_config(args.config, args.out, ensembles=args.ensembles, seed=args.seed, force=args.force,
                       progress=_progress(args), echo=_echo(args), overrides=parse_overrides(args.set),
                       resume=True if args.resume else None, **_where(args))
    _emit(args, {"files": paths, "summaries": _summaries([p for p in paths if p.endswith(".nc")])})


def _sweep(args):
    from .sweep import run_sweep

    t0 = time.perf_counter()
    paths = run_sweep(args.cases, args.out, ensembles=args.ensembles, progress=_progress(args), force=args.force,
                      **_where(args), **parse_overrides(args.set))
    _echo(args)(f"{len(paths)} result file(s) in {args.out} ({time.perf_counter() - t0:.1f} s)")
    _emit(args, {"files": paths, "summaries": _summaries(paths)})


def _report(args):
    from .report import write_report

    out = write_report(args.results, os.path.join(args.out, args.name), figures=args.figures, title=args.title,
                       allow_mixed=args.allow_mixed, kinetic=args.kinetic or ())
    _echo(args)(f"wrote {out}")
    _emit(args, {"report": out})


def _reproduce(args):
    from .reproduce import reproduce

    out = reproduce(args.out, quick=args.quick, ensembles=args.ensembles, report=args.report, figures=args.figures,
                    progress=_progress(args), force=args.force, **_where(args), **parse_overrides(args.set))
    _echo(args)(f"wrote {out}")
    _emit(args, {"report": out})


def _snapshot(args):
    from .figures import snapshot_figure

    out = snapshot_figure(args.source, args.out, frame=args.frame, slab=args.slab)
    _echo(args)(f"wrote {out}")
    _emit(args, {"figure": out})


def _add_snapshot(sub):
    p = sub.add_parser("snapshot", help="draw the particles of a z slab in the x-y plane, coloured by v_x (PNG)")
    p.add_argument("source", help="a result file (.nc: its final state) or a GSD trajectory (.gsd)")
    p.add_argument("--frame", type=int, default=None, help="frame of a trajectory (default: the last; "
                                                           "negative counts from the end)")
    p.add_argument("--slab", type=float, default=None, help="slab width about z = lz/2 in wall units "
                                                            "(default: 2 d or more, about 600 particles)")
    p.add_argument("--out", required=True, help="PNG file to write")
    _add_common(p)
    p.set_defaults(func=_snapshot)


def _compile(args):
    from ffs.particles.run.cache import compile_kernels

    done = compile_kernels(workers=args.workers)
    _echo(args)(f"kernels ready in {done['seconds']:.1f} s ({done['compiled']} compiled, the rest from numba's cache)")
    _emit(args, done)


def _add_compile(sub):
    p = sub.add_parser("compile", help="fill numba's cache with the simulator's kernels (for images, clusters and CI)")
    p.add_argument("--workers", type=int, default=None,
                   help="processes that compile a cold cache (default: FFS_COMPILE_WORKERS, else one per CPU)")
    _add_common(p)
    p.set_defaults(func=_compile)


def _add_common(p, sets=False):
    """--json and --debug on every command; --set on those that run simulations."""
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the traceback of an error")
    if sets:
        p.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a configuration field (e.g. warmup_tau=2, n=2000, sample=500); repeatable")


def _add_theory(sub):
    p = sub.add_parser("theory", help="Tables 2-3 recomputed beside the printed values, and the section-5 figure")
    p.add_argument("--out", default="results/theory", help="output folder (default: %(default)s)")
    _add_common(p)
    p.set_defaults(func=_theory)


def _add_run(sub):
    p = sub.add_parser("run", help="run one simulation (or an ensemble of seeds) from a TOML configuration")
    p.add_argument("config", help="TOML configuration file (schema: docs/configuration.md), 'default' for the "
                                  "packaged example (run 13 of Table 1), or a Table-1 case such as table1:13, "
                                  "table1:13:laminar, table1:3:dxx0")
    p.add_argument("--out", default="results/run", help="output folder (default: %(default)s)")
    p.add_argument("--ensembles", type=int, default=1, help="independent members (default: 1)")
    _add_where(p)
    p.add_argument("--seed", type=int, default=None, help="override [run] seed")
    _add_progress(p)
    again = p.add_mutually_exclusive_group()
    again.add_argument("--force", action="store_true",
                       help="rerun members whose result file exists (by default a file with the same configuration "
                            "and ffs version is kept), all from the start")
    again.add_argument("--resume", action="store_true",
                       help="continue each unfinished member from its checkpoint ([run] checkpoint_every); a "
                            "checkpoint of another configuration is an error (without --resume it is discarded)")
    _add_common(p, sets=True)
    p.set_defaults(func=_run)


def _add_sweep(sub):
    p = sub.add_parser("sweep", help="run many cases (Table 1 runs, variants, TOML files) in parallel, "
                                     "skipping finished ones")
    p.add_argument("cases", nargs="+", help="table1:N[:laminar|:dxx0], groups table1:all|a|b|c|N-M[:variant], "
                                            "or TOML files")
    p.add_argument("--out", default="results/sweep", help="output folder (default: %(default)s)")
    _add_where(p)
    p.add_argument("--ensembles", type=int, default=1, help="independent members per case (default: 1)")
    p.add_argument("--force", action="store_true", help="redo finished cases too")
    _add_progress(p)
    _add_common(p, sets=True)
    p.set_defaults(func=_sweep)


def _add_report(sub):
    p = sub.add_parser("report", help="figures and tables (markdown + PNG) from saved results")
    p.add_argument("results", help="folder (or glob) of result files written by ffs sweep / ffs run")
    p.add_argument("--out", default="results/report", help="output folder (default: %(default)s)")
    p.add_argument("--name", default="report.md", help="markdown file name (default: %(default)s)")
    p.add_argument("--figures", default=None, help="figure folder (default: OUT/figures)")
    p.add_argument("--title", default="ffs report", help="report heading")
    p.add_argument("--allow-mixed", action="store_true",
                   help="report the members of a case run differently (configuration, ffs or metadata version) "
                        "as separate cases instead of refusing them")
    p.add_argument("--kinetic", action="append", metavar="CASE",
                   help="also solve this case (run with collisions) with the kinetic collision model and draw it "
                        "beside the simulation; repeatable, 'all' for every such case (tens of seconds each)")
    _add_common(p)
    p.set_defaults(func=_report)


def _add_reproduce(sub):
    p = sub.add_parser("reproduce", help="run the Table-1 reproduction (or --quick) and write the report")
    p.add_argument("--out", default="results/reproduction", help="output folder (default: %(default)s)")
    p.add_argument("--quick", action="store_true", help="reduced set that runs in a few minutes on 2 cores")
    _add_where(p)
    p.add_argument("--ensembles", type=int, default=1, help="members per case (default: 1)")
    p.add_argument("--report", default=None, help="markdown report path (default: OUT/report.md)")
    p.add_argument("--figures", default=None, help="figure folder (default: figures beside the report)")
    p.add_argument("--force", action="store_true", help="redo finished runs too")
    _add_progress(p)
    _add_common(p, sets=True)
    p.set_defaults(func=_reproduce)


def build_parser():
    """The argparse parser of every sub-command."""
    parser = argparse.ArgumentParser(
        prog="ffs", description="Fluctuating-force model of turbulent gas-solid suspensions (Goswami & Kumaran 2010).")
    parser.add_argument("--version", action="version", version=f"ffs {__version__}")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_theory, _add_run, _add_sweep, _add_report, _add_reproduce, _add_compile, _add_snapshot):
        add(sub)
    return parser


class Stopped(KeyboardInterrupt):
    """A signal received outside a run's own handling (module ffs.particles.run.interrupt)."""

    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


_SIGNALLED = []     # the signal this command stops for


def _on_signal(signum, frame):
    """Raise Stopped at the first SIGINT or SIGTERM; later ones are ignored (the command is
    stopping already). A run in progress replaces this handler with one that only records."""
    run = sys.modules.get("ffs.particles.run.interrupt")
    pending = getattr(run, "pending", None)      # None while that module is still being imported
    if _SIGNALLED or (pending is not None and pending() is not None):
        return
    _SIGNALLED.append(signum)
    raise Stopped(signum)


_on_signal.ffs_signals = True    # a run may replace it for its duration


def _catch_signals():
    for sig in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(sig) in (signal.SIG_DFL, signal.default_int_handler):
            signal.signal(sig, _on_signal)


def _interrupted(args, err):
    """(exit code, the one line) of a command stopped by a signal."""
    signum = getattr(err, "signum", None) or signal.SIGINT
    _SIGNALLED.append(signum)
    try:
        name = signal.Signals(signum).name
    except ValueError:
        name = f"signal {signum}"
    case = getattr(err, "case", None) or {"run": getattr(args, "config", None),
                                          "sweep": " ".join(getattr(args, "cases", None) or ())}.get(args.command)
    what = f"{case} stopped" if case else "stopped"
    saved = getattr(err, "checkpoints", None)
    if saved is None:
        saved = [err.checkpoint] if getattr(err, "checkpoint", None) else []
    if saved:
        again = "ffs run --resume" if args.command == "run" else f"ffs {args.command} again"
        where = f"; resume from {', '.join(saved)} ({again})"
    elif args.command in ("run", "sweep", "reproduce"):
        where = "; no checkpoint to resume from: a rerun starts afresh"
    else:
        where = ""
    return 128 + signum, f"ffs {args.command}: interrupted by {name}: {what}{where}"


def _one_line(err):
    text = str(err).strip() or type(err).__name__
    io = sys.modules.get("ffs.particles._files.io")    # loaded where a WriteError was raised
    named = (ValueError, RuntimeError) + ((io.WriteError,) if io is not None else ())
    return text if isinstance(err, named) else f"{type(err).__name__}: {text}"


@contextlib.contextmanager
def one_line_warnings(command, debug=False):
    """Warnings shown as one line each, ``ffs COMMAND: warning: MESSAGE`` (the runner leads a
    run's warnings with its case and member), without source lines; ``debug`` keeps Python's form."""
    with warnings.catch_warnings():
        def show(message, category, filename, lineno, file=None, line=None):
            text = (warnings.formatwarning(message, category, filename, lineno, line) if debug
                    else f"ffs {command}: warning: {' '.join(str(message).split())}\n")
            (sys.stderr if file is None else file).write(text)
        warnings.showwarning = show
        yield


def main(argv=None):
    """Run the command line; returns the exit code (0, 1, 3, 128 + a signal; argparse exits with 2)."""
    _catch_signals()
    args = build_parser().parse_args(argv)
    if not args.debug:   # Dask's own error log (a lost scheduler: tracebacks) only with --debug
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "critical")
    line = None
    try:
        with one_line_warnings(args.command, args.debug):
            args.func(args)
    except KeyboardInterrupt as err:
        (code, line), trace = _interrupted(args, err), traceback.format_exc()
    except OSError as err:  # output that cannot be written (OutputError is a ValueError too)
        code, kind, failure = EXIT_FAILED, "failed", err
        trace = traceback.format_exc()
    except (ValueError, tomllib.TOMLDecodeError) as err:
        code, kind, failure = EXIT_INPUT, "error", err   # a configuration, profile or result file
        trace = traceback.format_exc()
    except Exception as err:  # noqa: BLE001 - a failed run (RunError lists its tasks), or output not written
        code, kind, failure = EXIT_FAILED, "failed", err
        trace = traceback.format_exc()
    except BaseException as err:
        if not hasattr(err, "signum"):     # not ffs.particles.run.interrupt.Interrupted
            raise
        (code, line), trace = _interrupted(args, err), traceback.format_exc()
    else:
        return EXIT_OK
    if args.debug:
        print(trace, file=sys.stderr, end="")
    if line is None:
        text = "; ".join(ln.strip() for ln in _one_line(failure).splitlines() if ln.strip())  # RunError: its tasks
        line = f"ffs {args.command}: {kind}: {text.replace(':;', ':')}"
    print(line, file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
