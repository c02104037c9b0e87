"""``ffs report``: figures (PNG) and tables (markdown) from saved simulation results.

Reads the netCDF files of a sweep (:mod:`ffs.sweep`) into cases (:func:`ffs.analysis.load_cases`;
members of a case are averaged), and writes one markdown report with:

- profiles across the channel of concentration, mean velocity and the four second moments
  (figs. 4-6, 9-11, 14-16), one figure per regime of Table 1;
- core second moments (y/delta in [0.8, 1.2]) against tau_v/tau_f (figs. 7, 12, 17), with the
  printed T_xx (Table 3) and T_xy (Table 4) and the collisionless homogeneous estimate
  :func:`theory.shear_temperature` at the measured particle shear rate;
- core velocity distributions on a log scale beside Gaussians of the same variance (figs. 8,
  13, 18);
- F of eq. (4.1) from paired runs with and without turbulence (figs. 19-20,
  :func:`theory.f_factor`);
- T_xx / (tau_v D_yy) of the D_xx = 0 runs against St_gamma^2 (fig. 21) and the measured T_xx
  against the fitted law of fig. 22 (:func:`theory.fig22_streamwise_temperature`);
- <v_r^2> and f(v_r) against section 5 (figs. 23-24: :func:`theory.collision_parameter`,
  :func:`theory.radial_mean_square_forced`, :func:`theory.radial_pdf`);
- our collision times beside Table 1's, and our Tables 2, 3 and 4 beside the printed ones
  (:func:`theory.streamwise_sources`, :func:`theory.crossstream_sources`, printed values from
  :func:`theory.load_table`) with relative differences.

The numbers come from :mod:`ffs.analysis`, the figures from :mod:`ffs.figures`; this module
writes the markdown. Wall units throughout.
"""
from __future__ import annotations

import os
import time

import numpy as np

from ffs import particles
from ffs.particles.files import atomic_write

from . import analysis, figures as figs
from .analysis import CaseData, load_cases

__all__ = ["CaseData", "load_cases", "write_report"]


def _rel(ours, printed):
    if not (np.isfinite(ours) and np.isfinite(printed)) or printed == 0:
        return "—"
    return f"{ours / printed - 1.0:+.0%}"


def _g(x, fmt=".3g"):
    return "—" if x is None or not np.isfinite(x) else format(float(x), fmt)


#: Marks a relative difference of a case whose parameters differ from its Table-1 run.
NOT_COMPARABLE = "not comparable"


def _pair(printed, ours, fmt=".3g", comparable=True):
    rel = _rel(ours, printed) if comparable else NOT_COMPARABLE
    return f"{_g(printed, fmt)} / {_g(ours, fmt)} ({rel})"


def _md_table(head, rows):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- tables
def _equilibrated_cell(case, bad, results=()):
    if case not in bad:
        tested = [r.summary().get("equilibration", {}).get("worst") is not None for r in results]
        return "yes" if all(tested) else "not tested (fewer than 8 time blocks)"
    return "**no**: " + ", ".join(f"seed {seed} (|z| = {_g(z, '.2g')}, {name})" for seed, z, name in bad[case])


def _runs_table(cases, bad):
    rows = [[case, cfg.n_particles, f"{cfg.diameter:.4g}", f"{cfg.tau_v:g}", f"{cfg.warmup:g}", f"{cfg.sample:g}",
             cfg.dt, members, f"{wall:.0f}", _g(rate, ".3g"), _equilibrated_cell(case, bad, cases[case].results)]
            for case, cfg, members, wall, rate in analysis.runs_rows(cases)]
    return _md_table(["case", "N", "d", "tau_v", "warm-up", "sampling", "dt", "members", "wall s",
                      "particle-steps/s", "equilibrated"], rows)


_SET_NAME = {"n_particles": "n"}   # the --set key of a configuration attribute


_RUN_TIMES = {"warmup": "warm-up", "sample": "sampling"}


def _shared_run_times(cases, modified):
    """(a sentence, the modified fields left per case): run times (warm-up, sampling) changed the
    same way, in units of tau_v, in two or more cases are stated once; the sentence is "" when
    no change is shared."""
    groups = {}
    for name, diff in modified.items():
        tau = cases[name].config.tau_v
        tau_ref = next((b for k, _, b, _ in diff if k == "tau_v"), tau)
        sig = tuple((k, round(a / tau, 9), round(b / tau_ref, 9)) for k, a, b, _ in diff if k in _RUN_TIMES)
        if sig:
            groups.setdefault(sig, []).append(name)
    shared = {sig: names for sig, names in groups.items() if len(names) > 1}
    if not shared:
        return "", modified
    texts = []
    for sig, names in shared.items():
        who = "every case" if len(names) == len(cases) else f"{len(names)} cases ({', '.join(names)})"
        ours = " and ".join(f"{_RUN_TIMES[k]} {a:g} tau_v" for k, a, _ in sig)
        paper = " and ".join(f"{b:g}" for _, _, b in sig)
        texts.append(f"{ours} in {who} (Table-1 defaults after section 4: {paper} tau_v)")
    collapsed = {n for names in shared.values() for n in names}
    left = {name: [d for d in diff if not (name in collapsed and d[0] in _RUN_TIMES)] for name, diff in modified.items()}
    return ("**Run times:** " + "; ".join(texts) + ": comparable with the paper, with other statistics "
            "(the physics of each run is unchanged).\n"), {n: d for n, d in left.items() if d}


def _flag_lines(modified, bad):
    """One line per modified case and per run that failed the equilibration test."""
    out = []
    for case, diff in modified.items():
        changes = ", ".join(f"{_SET_NAME.get(k, k)} = {v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool)
                            else f"{_SET_NAME.get(k, k)} = {v}" for k, v, _, _ in diff)
        physical = any(p for *_, p in diff)
        out.append(f"{case}: {changes}: " + ("not comparable with Table 1" if physical else
                                             "run times differ from section 4 (comparable, other statistics)"))
    for case, members in bad.items():
        out.append(f"{case}: not equilibrated ({_equilibrated_cell(case, bad)[8:]}): the two halves of sampling "
                   "disagree; lengthen the warm-up")
    return "".join(f"- {ln}\n" for ln in out)


def _collision_table(turb, nc=frozenset()):
    rows = [[r, _pair(*pp, ".4g", r not in nc), _pair(*pw, ".4g", r not in nc), f"{tau_v:g}"]
            for r, pp, pw, tau_v in analysis.collision_rows(turb)]
    return _md_table(["run", "tau_c,pp Table 1 / ffs (rel.)", "tau_c,pw Table 1 / ffs (rel.)", "tau_v"], rows)


def _table2(turb, nc=frozenset()):
    rows = [[r] + [_pair(*p, comparable=r not in nc) for p in pairs] + [_g(T_xx)]
            for r, pairs, T_xx in analysis.table2_rows(turb)]
    return _md_table(["run", "St_gamma", "tau_v D_xx", "tau_v D_yy", "tau_v D_yy St_gamma^2", "(gamma d)^2",
                      "phi (gamma d)^2 St_gamma^3", "T_xx ffs"], rows)


def _table3(turb, nc=frozenset()):
    rows = [[r] + [_pair(*p, comparable=r not in nc) for p in pairs] + [_g(T_yy), _g(eps)]
            for r, pairs, T_yy, eps in analysis.table3_rows(turb)]
    return _md_table(["run", "tau_v D_yy", "(gamma d)^2", "phi (gamma d)^2 St_gamma", "T_xx",
                      "phi (T_xx^1/2 tau_v / d) T_xx", "T_yy ffs", "eps (5.15)"], rows)


def _table4(turb, nc=frozenset()):
    rows = [[r, f"{tau_v:g}"] + [_pair(*p, comparable=r not in nc) for p in pairs]
            for r, tau_v, pairs in analysis.table4_rows(turb)]
    return _md_table(["run", "tau_v", "T trace / 3", "tau_v D trace / 3", "T_xy", "tau_v D_xy"], rows)


def _core_table(turb):
    rows = [[r] + [f"{_g(c.core(k))} ± {_g(c.core_sem(k), '.2g')}" for k in analysis.MOMENTS]
            + [_g(c.summary.get("mean_velocity_core")), _g(c.St_gamma)] for r, c in turb.items()]
    return _md_table(["run"] + [f"{figs.LABEL[k]}" for k in analysis.MOMENTS] + ["<v_x> core", "St_gamma"], rows)


def _checks(cases):
    """Conservation checks on every case: the concentration integrates to N; <v'_x v'_y> near the walls."""
    rows = [[case, n, f"{total:.6g}", _g(wall, ".2g"), _g(peak, ".2g")]
            for case, n, total, wall, peak in analysis.check_rows(cases)]
    return _md_table(["case", "N", "int concentration dy", "abs <v'_x v'_y> first/last bin", "max abs <v'_x v'_y>"],
                     rows)


def _f_table(F, turb):
    return _md_table(["run", "tau_v / tau_f", "F_x", "F_y", "F_z"],
                     [[r, f"{turb[r].config.tau_v / analysis.tau_f():.3g}"] + [f"{x:.3f}" for x in v]
                      for r, v in F.items()])


def _dxx0_table(dxx0):
    St, ratio = analysis.fig21_points(dxx0)
    return _md_table(["run", "St_gamma", "St_gamma^2", "T_xx / (tau_v D_yy)", "14 + 0.12 St_gamma^2"],
                     [[r, _g(s), _g(s ** 2), _g(q), _g(analysis.fig21_law(s))] for r, s, q in zip(dxx0, St, ratio)])


def _section5_table(s5):
    return _md_table(["run", "T_xx", "eps (5.15)", "<v_r^2> eq. (5.16)", "tau_v (D_yy + D_zz)", "sum", "<v_r^2> ffs"],
                     [[r, _g(v["T_xx"]), _g(v["eps"]), _g(v["collisional"]), _g(v["turbulent"]),
                       _g(v["predicted"]), f"{_g(v['measured'])} ± {_g(v['measured_sem'], '.2g')}"]
                      for r, v in s5.items()])


_DIFFER = """\
## Where and why we differ from the paper

- **The flow is a model, not the DNS.** The paper's fluctuating-force runs use the mean velocity
  and D_ij(y) measured in its particle-free Couette DNS; those profiles are not published as
  numbers. The embedded `couette` flow (docs/flow.md) is calibrated only at the channel centre
  (tau_v^2 D_xx = 190, tau_v^2 D_yy = 27, tau_v^2 D_xy = -47.3, tau_v^2 trace D / 3 = 83.5,
  tau_f = 54); its near-wall shapes come from other low-Reynolds-number Couette DNS. Everything
  that depends on the near-wall turbulence (concentration profiles, wall slip, near-wall second
  moments, particle-wall collision times, and through wall-to-core transport the core moments in
  the collisional regime c) inherits the model's error, and the comparison can only be of kind
  and magnitude, not figure for figure.
- **Single realisations and finite sampling.** Each case is one seed unless `--ensembles` says
  otherwise; standard errors are batch means over the sampling period (10 blocks) and
  understate the error when tau_v is comparable to a block.
- **Tables 2-4 mix measured and modelled inputs.** Our St_gamma and T_xx are measured in our
  runs; tau_v D_ij are the model's centre values (equal to the printed ones by calibration, up to
  the printed rounding and the small tau_v dependence of the printed rows). Derived columns are
  recomputed with :func:`theory.streamwise_sources` / :func:`theory.crossstream_sources`.
- **Section 5 uses the corrected equations** of docs/theory.md (eq. 5.18 is printed with a factor
  2 too large); eps is evaluated with the mean number density N / (lx ly lz) and the measured
  core T_xx, and the turbulent part of <v_r^2> is added as tau_v (D_yy + D_zz), the
  superposition the paper uses for fig. 23. The theory assumes tau_v << tau_c and no
  cross-stream forcing; regimes a and b satisfy the first only roughly (eps ~ 0.2).
- **F of eq. (4.1)** is evaluated on the fluctuating second moments in both numerator and
  denominator (theory.f_factor notes), over the bins where both runs have samples. The runs
  without turbulence start from v = U(y) with no fluctuation (the engine's initial state with
  D = 0) and get fluctuations from collisions only: in regime a these are rare but large
  (a collided particle crosses the channel and carries a streamwise velocity of up to 2 x 14.2
  relative to the local mean), so their profiles are noisy and F scatters between runs.
- **The collision rate needs molecular chaos.** eqs. (5.13)-(5.15) assume uncorrelated
  positions; with no cross-stream forcing at all they fail (docs/examples/section5_vs_simulation.py,
  notes), but the channel's D_yy, D_zz mix the particles sideways many diameters per collision
  time{agreement}.
"""
#: A particle-particle collision time within this fraction of Table 1's counts as agreeing.
_AGREE = 0.25


def _collision_agreement(turb):
    """The clause on the collision times of regimes a and c, only where the numbers support it:
    every comparable run of both regimes within _AGREE of Table 1."""
    ranges = analysis.difference_ranges(turb, {}, {}, {})["collision_times"]
    diffs = [v for reg in ("a", "c") for v in ranges.get(reg, ((), (), ()))[1] if np.isfinite(v)]
    if not diffs or not all(ranges.get(reg, ((),))[0] for reg in ("a", "c")) or max(map(abs, diffs)) > _AGREE:
        return ""
    return (f", and the measured particle-particle collision times of regimes a and c agree with Table 1's "
            f"({_span(diffs)})")


def _span(x):
    x = np.asarray([v for v in x if np.isfinite(v)], dtype=float)
    if x.size == 0:
        return None
    return f"{x.min():+.0%} to {x.max():+.0%}" if x.size > 1 else f"{x[0]:+.0%}"


#: The homogeneous periodic box of docs/examples/section5_vs_simulation.py agrees with eq. (5.16)
#: to within +5 % to +12 % for eps = 0.05-0.2: only an excess beyond it is explained.
_BOX_AGREEMENT = 0.12


def _excess_note(diffs):
    """The explanation of an excess of <v_r^2>, only where every run shows one larger than the
    homogeneous box's agreement (sign and size); nothing otherwise."""
    x = np.asarray([v for v in diffs if np.isfinite(v)], dtype=float)
    if x.size == 0 or x.min() <= _BOX_AGREEMENT:
        return ""
    return ("; in a homogeneous periodic box (docs/examples/section5_vs_simulation.py) the simulator agrees with "
            "eq. (5.16) to within +5 % to +12 % for eps = 0.05-0.2, so the excess in the channel comes from what "
            "the analysis leaves out (walls and cross-channel transport, cross-stream forcing feeding the "
            "collisions, eps not small)")


def _summary_lines(turb, F, dxx0, s5):
    """Ranges of the relative differences (:func:`ffs.analysis.difference_ranges`)."""
    d = analysis.difference_ranges(turb, F, dxx0, s5)
    out = []
    for reg, (sel, pp, pw) in d["collision_times"].items():
        pp, pw = _span(pp), _span(pw)
        if pp or pw:
            out.append(f"collision times, regime {reg} (runs {sel[0]}-{sel[-1]}): particle-particle {pp}, "
                       f"particle-wall {pw} against Table 1")
    txx = _span(d["T_xx_1_5"])
    if txx:
        out.append(f"core T_xx, runs 1-5: {txx} against Table 3")
    tr, txy = _span(d["trace_10_16"]), _span(d["T_xy_10_16"])
    if tr:
        out.append(f"core T trace/3 and T_xy, runs 10-16: {tr} and {txy} against Table 4")
    for reg, quoted in (("a", "0.3-0.8"), ("c", "0.1-0.25")):
        if d["F"][reg]:
            v = np.array(d["F"][reg])
            out.append(f"F of eq. (4.1), regime {reg}: {v.min():.2f} to {v.max():.2f} over the three components "
                       f"(the paper quotes {quoted})")
    if dxx0:
        out.append("D_xx = 0 runs: T_xx / (tau_v D_yy) is " + _span(d["dxx0"])
                   + " from the high-St_gamma law 14 + 0.12 St_gamma^2 of figs. 21-22")
    if s5 and _span(d["radial_mean_square"]):
        out.append("<v_r^2> (core, v_y^2 + v_z^2): " + _span(d["radial_mean_square"])
                   + " from eq. (5.16) + tau_v (D_yy + D_zz)" + _excess_note(d["radial_mean_square"]))
    return "".join(f"- {ln}\n" for ln in out)


def _draw(turb, lam, dxx0, figures):
    """Every figure; returns ({name: path or {regime: path}}, F, s5) and the list of paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    F, s5 = analysis.f_factors(turb, lam), analysis.section5_rows(turb)
    with plt.style.context(figs.STYLE):   # the package style, for these figures only
        paths = _draw_all(plt, turb, F, dxx0, s5, figures, made)
    return paths, F, s5


def _draw_all(plt, turb, F, dxx0, s5, figures, made):
    try:
        return {"profiles": figs.fig_profiles(plt, turb, figures, made),
                 "core": figs.fig_core(plt, turb, figures, made),
                 "distributions": figs.fig_distributions(plt, turb, figures, made),
                 "f": figs.fig_f(plt, F, turb, figures, made),
                 "fig21": figs.fig21(plt, dxx0, figures, made),
                 "fig22": figs.fig22(plt, turb, figures, made),
                 "fig23": figs.fig23(plt, turb, s5, figures, made),
                 "fig24": figs.fig24(plt, turb, s5, figures, made)}
    finally:
        plt.close("all")


def _intro(title, note, cases, modified, bad):
    md = [f"# {title}\n"]
    if note:
        md.append(note + "\n")
    md.append("Fluctuating-force simulations (particles/) in the embedded Couette flow, compared with the numbers "
              "printed in Goswami & Kumaran (2010, Part 2). Wall units. Cells `a / b (c)` read *printed / "
              "ours (relative difference)*. Core = y/delta in [0.8, 1.2].\n")
    run_times, modified = _shared_run_times(cases, modified)
    if run_times:
        md.append(run_times)
    md.append("## Runs\n")
    md.append("`wall s`: the whole of each run, numba compilation included; `particle-steps/s`: the step "
              "loop alone, of the first member (summary key `step_seconds`).\n")
    md.append(_runs_table(cases, bad))
    flags = _flag_lines(modified, bad)
    if flags:
        md.append("\n**Runs that differ from the paper's, or did not reach their steady state** (their relative "
                  "differences read *not comparable*, and the summary leaves them out):\n\n" + flags)
    return md


def _figure_sections(p, link, turb, F, dxx0, s5):
    md = ["\n## Profiles across the channel (figs. 4-6, 9-11, 14-16)\n"]
    md += [link(path, f"profiles regime {reg}") for reg, path in p["profiles"].items()]
    md.append("\n## Core second moments against tau_v / tau_f (figs. 7, 12, 17)\n")
    md.append(link(p["core"], "core moments"))
    if turb:
        md.append("\n" + _core_table(turb))
    md.append("\n## Core velocity distributions (figs. 8, 13, 18)\n")
    md += [link(path, f"distributions regime {reg}") for reg, path in p["distributions"].items()]
    md.append("\n## Effect of turbulence: F of eq. (4.1) (figs. 19-20)\n")
    if F:
        md.append(link(p["f"], "F factor"))
        md.append("\n" + _f_table(F, turb))
        md.append("\nThe paper reports F of 0.3-0.8 in regime a and 0.1-0.25 in regime c.\n")
    else:
        md.append("No pair of runs with and without turbulence.\n")
    md.append("\n## D_xx = 0 runs (fig. 21) and the fig. 22 law\n")
    md.append(link(p["fig21"], "fig 21"))
    if dxx0:
        md.append("\n" + _dxx0_table(dxx0))
    md.append(link(p["fig22"], "fig 22 law"))
    md.append("\n## Section 5: <v_r^2> and f(v_r) (figs. 23-24)\n")
    if s5:
        md.append(link(p["fig23"], "fig 23"))
        md.append(link(p["fig24"], "fig 24"))
        md.append("\n" + _section5_table(s5))
    return md


def _table_sections(cases, turb, F, dxx0, s5, nc=frozenset(), nc_names=frozenset()):
    md = ["\n## Collision times beside Table 1\n"]
    md.append(_collision_table(turb, nc) if turb else "No turbulent Table-1 run.\n")
    md.append("\n## Table 2 (streamwise sources), printed / ours\n")
    md.append(_table2(turb, nc))
    md.append("\n## Table 3 (cross-stream sources), printed / ours\n")
    md.append(_table3(turb, nc))
    md.append("\n## Table 4 (centre temperature, runs 10-16), printed / ours\n")
    md.append(_table4(turb, nc))
    md.append("\n## Checks on every run\n")
    md.append("The concentration integrates to the particle count; the particle shear stress vanishes at the "
              "walls (first and last bins, within d/2 of the contact plane, against its maximum).\n\n")
    md.append(_checks(cases))
    md.append("\n## Summary of the differences (computed from the tables above)\n")
    keep = lambda d: {r: v for r, v in d.items() if r not in nc}  # noqa: E731 - comparable runs only
    md.append(_summary_lines(keep(turb), keep(F), {r: c for r, c in dxx0.items() if c.case not in nc_names},
                             keep(s5)) or "Nothing to compare.\n")
    md.append("\n" + _DIFFER.format(agreement=_collision_agreement(keep(turb))))
    return md


def write_report(paths, report, figures=None, title="ffs report", note=None, allow_mixed=False, kinetic=()):
    """Write the markdown report (and its PNG figures) for the results in ``paths``.

    Parameters
    ----------
    paths : str or list of str
        A folder of result files, a glob, or a list of files.
    report : str
        Path of the markdown file to write (its folder is created).
    figures : str, optional
        Folder of the figures (default ``figures`` beside the report); linked relatively.
    title, note : str
        Heading and a line under it (how the results were made).
    allow_mixed : bool
        Members of a case run differently are reported as separate cases instead of refused
        (:func:`ffs.analysis.load_cases`).
    kinetic : sequence of str
        Cases run with collisions to solve with the kinetic collision model too and draw beside
        the simulation (:func:`ffs.channel_report.collisional_section`; tens of seconds each);
        ``("all",)`` for every such case. Cases without collisions always get their kinetic
        solution.

    Returns
    -------
    str : the report path.
    """
    t0 = time.perf_counter()
    cases = load_cases(paths, allow_mixed=allow_mixed)
    report = os.fspath(report)
    base = os.path.dirname(os.path.abspath(report))
    figures = os.path.join(base, "figures") if figures is None else os.fspath(figures)
    os.makedirs(base, exist_ok=True)
    os.makedirs(figures, exist_ok=True)
    turb, dxx0 = analysis.by_variant(cases, "turbulent"), analysis.by_variant(cases, "dxx0")
    drawn, F, s5 = _draw(turb, analysis.by_variant(cases, "laminar"), dxx0, figures)

    def link(path, caption):
        return f"![{caption}]({os.path.relpath(path, base)})\n" if path else ""

    modified, bad = analysis.modified_cases(cases), analysis.not_equilibrated(cases)
    # runs of turbulent cases not comparable with the paper: a physical field changed, or not equilibrated
    nc_names = {name for name in cases if name in bad or any(p for *_, p in modified.get(name, ()))}
    nc = frozenset(cases[n].run for n in nc_names if cases[n].variant == "turbulent" and cases[n].run is not None)
    md = _intro(title, note, cases, modified, bad) + _figure_sections(drawn, link, turb, F, dxx0, s5)
    md += _table_sections(cases, turb, F, dxx0, s5, nc, nc_names)
    md += _collisionless(cases, figures, link)
    md += _collisional(cases, figures, link, kinetic)
    md += _snapshots(cases, figures, link)
    n_files = sum(len(c.results) for c in cases.values())
    md.append(f"\n_Report written in {time.perf_counter() - t0:.1f} s from {n_files} result file(s)._\n")
    return _write_text(report, "\n".join(md))


def _collisionless(cases, figures, link):
    """The kinetic solution beside the runs without particle-particle collisions (:mod:`ffs.channel_report`)."""
    runs = {name: c.results[0] if len(c.results) == 1 else particles.EnsembleResult(c.results)
            for name, c in cases.items() if not c.config.collisions}
    if not runs:
        return []
    from .channel_report import collisionless_section

    text, path = collisionless_section(runs, figures)
    return ["\n" + text.replace(f"![collisionless profiles]({os.path.basename(path)})", link(path, "collisionless profiles"))]


def _collisional(cases, figures, link, chosen):
    """The kinetic solution with collisions beside the chosen runs with collisions."""
    chosen = set(chosen)
    unknown = sorted(chosen - set(cases) - {"all"})
    if unknown:
        raise ValueError(f"--kinetic: no results of {', '.join(unknown)} (cases: {', '.join(sorted(cases))})")
    runs = {name: c.results[0] if len(c.results) == 1 else particles.EnsembleResult(c.results)
            for name, c in cases.items() if c.config.collisions and ("all" in chosen or name in chosen)}
    if not runs:
        return []
    from .channel_report import collisional_section

    text, path = collisional_section(runs, figures)
    return ["\n" + text.replace(f"![profiles with collisions]({os.path.basename(path)})",
                                 link(path, "profiles with collisions"))]


def _snapshots(cases, figures, link):
    """Per case, the final state of its first member: a z slab in the x-y plane coloured by v_x."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .cases import case_stem

    md = ["\n## Snapshots of the final states\n",
          "Per case, the final state of member 0: the spheres whose centres lie in a slab about z = lz/2, "
          "in the x-y plane at their diameter, coloured by v_x (`ffs snapshot` draws any result file or "
          "trajectory frame).\n"]
    with plt.style.context(figs.STYLE):
        for name, c in cases.items():
            path = os.path.join(figures, f"snapshot_{case_stem(name)}.png")
            try:
                figs.fig_snapshot(plt, analysis.snapshot_of(c.results[0], f"{name}, member 0, final state"), path)
            finally:
                plt.close("all")
            md.append(link(path, f"snapshot {name}"))
    return md


def _write_text(path, text):
    """Write ``text`` atomically (:func:`ffs.particles.run.results.atomic_write`: a new mkstemp file in
    the target folder, never a fixed name that could be a symlink, then a rename)."""
    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)
    return atomic_write(path, write)
