"""The ``ffs`` command line: parses arguments, calls the public API, writes results.

It holds no physics; each sub-command lives in its own module and is imported lazily
so that ``ffs --help`` stays fast.
"""
import argparse
import sys


def _theory(args):
    from .theory_report import write_theory_report

    out = write_theory_report(args.out)
    print(f"wrote {out}")


def _run(args):
    import os

    from ffs import particles
    from ffs.particles.results import EnsembleResult, write_json
    from ffs.particles.simulate import ensemble_configs, run_members

    if args.config.startswith("table1:"):  # a packaged Table-1 case, e.g. table1:13 or table1:13:laminar
        from .cases import case_config, case_stem

        cfg, stem = case_config(args.config), case_stem(args.config)
    else:
        source = particles.default_config_path() if args.config == "default" else args.config
        cfg = particles.SimulationConfig.from_toml(source)  # a bad file stops here, before any output
        stem = "default" if args.config == "default" else os.path.splitext(os.path.basename(args.config))[0]
    if args.seed is not None:
        cfg = cfg.replace(seed=args.seed)
    if args.ensembles < 1:
        raise ValueError(f"--ensembles must be >= 1, got {args.ensembles}")
    if args.processes < 1:
        raise ValueError(f"--processes must be >= 1, got {args.processes}")
    members = [cfg] if args.ensembles == 1 else ensemble_configs(cfg, args.ensembles)
    names = [stem] if args.ensembles == 1 else [f"{stem}_seed{m.seed}" for m in members]
    paths = [os.path.join(args.out, name + ".nc") for name in names]
    os.makedirs(args.out, exist_ok=True)

    results, todo = [None] * len(members), []
    for i, (m, path) in enumerate(zip(members, paths)):
        if not args.force and os.path.exists(path):  # finished before: same configuration, same result
            try:
                old = particles.SimulationResult.from_netcdf(path)
            except (OSError, ValueError):
                old = None
            if old is not None and old.config == m:
                results[i] = old
                print(f"kept {path} (same configuration; --force reruns it)")
                continue
        todo.append(i)

    def save(k, res):
        i = todo[k]
        results[i] = res
        print(f"wrote {res.to_netcdf(paths[i])}")
        print(f"wrote {write_json(paths[i][:-3] + '.summary.json', res.summary())}")

    run_members([members[i] for i in todo], processes=args.processes,
                progress=False if args.no_progress else None, on_result=save)
    if args.ensembles > 1:
        ens = EnsembleResult(results)
        print(f"wrote {ens.to_netcdf(os.path.join(args.out, stem + '_ensemble.nc'))}")
        print(f"wrote {write_json(os.path.join(args.out, stem + '_ensemble.summary.json'), ens.summary())}")


def build_parser():
    parser = argparse.ArgumentParser(
        prog="ffs", description="Fluctuating-force model of turbulent gas-solid suspensions (Goswami & Kumaran 2010).")
    from . import __version__

    parser.add_argument("--version", action="version", version=f"ffs {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("theory", help="Tables 2-3 recomputed beside the printed values, and the section-5 figure")
    p.add_argument("--out", default="results/theory", help="output folder (default: %(default)s)")
    p.set_defaults(func=_theory)
    p = sub.add_parser("run", help="run one simulation (or an ensemble of seeds) from a TOML configuration")
    p.add_argument("config", help="TOML configuration file (schema: docs/configuration.md), 'default' for the "
                                  "packaged example (run 13 of Table 1), or a Table-1 case such as table1:13, "
                                  "table1:13:laminar, table1:3:dxx0")
    p.add_argument("--out", default="results/run", help="output folder (default: %(default)s)")
    p.add_argument("--ensembles", type=int, default=1, help="independent seeds seed, seed+1, ... (default: 1)")
    p.add_argument("--processes", type=int, default=1, help="worker processes for ensembles (default: 1)")
    p.add_argument("--seed", type=int, default=None, help="override [run] seed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--force", action="store_true",
                   help="rerun members whose result file exists (by default a file with the same configuration is kept)")
    p.set_defaults(func=_run)
    from . import report, reproduce, sweep

    sweep.register(sub)
    report.register(sub)
    reproduce.register(sub)
    return parser


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except ValueError as err:  # bad input: a clear message, no traceback
        print(f"ffs {args.command}: error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:  # e.g. ffs.sweep.SweepError: cases that failed, listed
        print(f"ffs {args.command}: failed: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
