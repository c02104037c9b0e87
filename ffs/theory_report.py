"""``ffs theory``: Tables 2-3 recomputed beside the printed values, and the section-5 figure.

Holds no physics: every number comes from :mod:`theory`. Writes into ``out_dir``:

- ``table2.csv``, ``table3.csv``: inputs, then for each derived column the printed value, the
  recomputed one, their relative difference and whether they agree to the printed rounding;
- ``section5.csv``: per run of Table 3, eps of eq. (5.15), <v_r^2> of eq. (5.16) (and the
  printed 5.18, twice it), T_xx measured, from the fig. 22 law and collisionless (D_xy = 0);
- ``radial_pdf.csv`` and ``radial_pdf.png``: f(v_r) of eq. (5.16) against the 2-D Gaussian of
  the same <v_r^2>, on a log scale (as fig. 24), for the eps of runs 1 and 5 and a smaller one;
- ``report.md`` (all tables in markdown) and ``metadata.json`` (version, inputs, files).
"""
import csv
import json
import platform
import time
from pathlib import Path

import numpy as np

from ffs import theory

from . import __version__

_T2_INPUTS = ("d", "tau_v", "St_gamma", "tau_Dxx", "tau_Dyy")
_T2_DERIVED = ("tau_Dyy_St_gamma_sq", "gamma_d_sq", "phi_gamma_d_sq_St_gamma_cubed")
_T3_INPUTS = ("d", "tau_v", "St_gamma", "tau_Dyy", "T_xx")
_T3_DERIVED = ("gamma_d_sq", "phi_gamma_d_sq_St_gamma", "phi_sqrtTxx_tau_over_d_Txx")
FIGURE_RUNS = (1, 5)  # rows of Table 3 whose eps is plotted
EXTRA_EPS = 0.02      # a more dilute case, closer to the eps << 1 limit of the analysis
X_GRID = np.geomspace(1e-3, 6.0, 300)  # v_r / sqrt(T_xx) of the figure and radial_pdf.csv


def _compare(name, fun, inputs_names, derived, phi, phi_half):
    table, rnd = theory.load_table(name), theory.table_rounding(name)
    inputs = {k: table[k] for k in inputs_names} | {"phi": phi}
    half = {k: rnd[k] for k in inputs_names} | {"phi": phi_half}
    out = fun(**inputs)
    rows = []
    for i in range(table["d"].size):
        row = {"run": i + 1, "phi": float(phi[i])} | {k: float(table[k][i]) for k in inputs_names}
        rows.append(row)
    for col in derived:
        lo, hi = theory.rounding_interval(lambda **kw: fun(**kw)[col], inputs, half)
        printed, ph = table[col], rnd[col]
        ok = (printed + ph >= lo) & (printed - ph <= hi)
        for i, row in enumerate(rows):
            row[f"{col}_printed"] = float(printed[i])
            row[f"{col}_recomputed"] = float(out[col][i])
            row[f"{col}_rel_diff"] = float(out[col][i] / printed[i] - 1.0)
            row[f"{col}_within_rounding"] = bool(ok[i])
    return rows


def _atomic(path, write):
    """``write(tmp)``, then the rename: :func:`ffs.particles.files.atomic_write` (a full disk is
    an error naming the file; nothing half-written)."""
    from ffs.particles.files import atomic_write   # numba with it: only when a report is written

    return atomic_write(path, write)


def _write_text(path, text):
    def write(tmp):
        with open(tmp, "w") as fh:
            fh.write(text)
    _atomic(path, write)


def _write_csv(path, rows):
    def write(tmp):
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    _atomic(path, write)


def _markdown(rows, title, derived):
    head = ["run"] + [f"{c} printed / recomputed (rel. diff)" for c in derived]
    lines = [f"### {title}", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        cells = [str(r["run"])]
        for c in derived:
            flag = "" if r[f"{c}_within_rounding"] else " **outside rounding**"
            cells.append(f"{r[f'{c}_printed']:.4g} / {r[f'{c}_recomputed']:.4g} ({r[f'{c}_rel_diff']:+.2%}){flag}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _section5(phi):
    t2, t3 = theory.load_table("table2"), theory.load_table("table3")
    s = theory.crossstream_sources(t3["d"], phi, t3["tau_v"], t3["St_gamma"], t3["tau_Dyy"], t3["T_xx"])
    fit = theory.fig22_streamwise_temperature(t2["tau_Dxx"], t2["tau_Dyy"], t2["St_gamma"])
    rows = []
    for i in range(t3["d"].size):
        tau = t3["tau_v"][i]
        D = np.diag([t2["tau_Dxx"][i], t2["tau_Dyy"][i], t2["tau_Dyy"][i]]) / tau
        free = theory.shear_temperature(tau, D, t2["St_gamma"][i] / tau)[0, 0]
        rows.append({
            "run": i + 1, "T_xx_measured": float(t3["T_xx"][i]), "eps": float(s["eps"][i]),
            "radial_mean_square": float(s["radial_mean_square"][i]),
            "radial_mean_square_printed_5_18": float(2 * s["radial_mean_square"][i]),
            "T_xx_fig22_law": float(fit[i]), "T_xx_collisionless_Dxy0": float(free),
        })
    return rows


def _figure(path, curves):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2))
    for c, color in zip(curves, ("C0", "C1", "C2")):
        ax.semilogy(X_GRID, c["f"], color=color, label=f"eq. (5.16), {c['label']}")
        ax.semilogy(X_GRID, c["gauss"], color=color, ls=":", label="Gaussian, same $\\langle v_r^2\\rangle$")
    ax.set_xlabel(r"$v_r / T_{xx}^{1/2}$")
    ax.set_ylabel(r"$T_{xx}\, f(v_r)$")
    ax.set_ylim(1e-8, 1e4)
    ax.set_xlim(0.0, 4.0)
    ax.set_title("Cross-stream velocity distribution from collisions (section 5.1)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _atomic(path, lambda tmp: fig.savefig(tmp, dpi=120, format="png"))
    plt.close(fig)


def write_theory_report(out_dir, echo=True):
    """Write the theory report into ``out_dir`` (created if needed) and return its path.

    Parameters
    ----------
    out_dir : str or Path
    echo : bool
        Print the recomputed Tables 2-3 (markdown) to standard output.

    Returns
    -------
    Path of ``out_dir``.
    """
    t0 = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t1, r1 = theory.load_table("table1"), theory.table_rounding("table1")
    phi, phi_half = t1["phi"][:5], r1["phi"][:5]  # runs 1-5: the rows of Tables 2-3

    rows2 = _compare("table2", theory.streamwise_sources, _T2_INPUTS, _T2_DERIVED, phi, phi_half)
    rows3 = _compare("table3", theory.crossstream_sources, _T3_INPUTS, _T3_DERIVED, phi, phi_half)
    rows5 = _section5(phi)
    _write_csv(out / "table2.csv", rows2)
    _write_csv(out / "table3.csv", rows3)
    _write_csv(out / "section5.csv", rows5)

    curves = []
    for run in FIGURE_RUNS:
        e = rows5[run - 1]["eps"]
        curves.append({"label": f"run {run}, eps = {e:.3f}", "eps": e})
    curves.append({"label": f"eps = {EXTRA_EPS}", "eps": EXTRA_EPS})
    pdf_rows = {"x": X_GRID}
    for c in curves:
        # T_xx = 1: f T_xx is a function of v_r / sqrt(T_xx) and eps only
        c["f"] = theory.radial_pdf(X_GRID, 1.0, c["eps"])
        c["gauss"] = theory.radial_gaussian_pdf(X_GRID, theory.radial_mean_square(1.0, c["eps"]))
        pdf_rows[f"f_eps_{c['eps']:.6g}"] = c["f"]
        pdf_rows[f"gauss_eps_{c['eps']:.6g}"] = c["gauss"]
    keys = list(pdf_rows)
    _write_csv(out / "radial_pdf.csv", [{k: float(pdf_rows[k][i]) for k in keys} for i in range(X_GRID.size)])
    _figure(out / "radial_pdf.png", curves)

    md = ["# ffs theory report", "",
          f"ffs {__version__}. Tables of Goswami & Kumaran (2010), part 2, recomputed by `theory`.",
          "Relative difference = recomputed / printed - 1; 'outside rounding' means the printed value",
          "cannot be reproduced from the printed inputs even allowing half a unit in every last digit.", "",
          _markdown(rows2, "Table 2 (streamwise sources)", _T2_DERIVED),
          _markdown(rows3, "Table 3 (cross-stream sources)", _T3_DERIVED),
          "### Section 5.1 per run", "",
          "| run | T_xx measured | eps (5.15) | <v_r^2> (5.16) | printed (5.18) | T_xx fig. 22 law | T_xx collisionless, D_xy = 0 |",
          "|---|---|---|---|---|---|---|"]
    for r in rows5:
        md.append(f"| {r['run']} | {r['T_xx_measured']:.3g} | {r['eps']:.4f} | {r['radial_mean_square']:.4f} | "
                  f"{r['radial_mean_square_printed_5_18']:.4f} | {r['T_xx_fig22_law']:.3f} | {r['T_xx_collisionless_Dxy0']:.3f} |")
    md.append("")
    text = "\n".join(md)
    _write_text(out / "report.md", text)
    files = sorted(p.name for p in out.iterdir() if p.name != "metadata.json") + ["metadata.json"]
    meta = {
        "ffs_version": __version__, "python": platform.python_version(), "numpy": np.__version__,
        "created_unix": time.time(), "wall_seconds": None,
        "inputs": {
            "tables": {k: theory.table_comments(k)[0] for k in ("table1", "table2", "table3")},
            "phi_runs_1_5": [float(p) for p in phi], "figure_eps": [c["eps"] for c in curves],
            "figure_x": {"min": float(X_GRID[0]), "max": float(X_GRID[-1]), "points": int(X_GRID.size)},
        },
        "files": files,
    }
    meta["wall_seconds"] = time.perf_counter() - t0
    _write_text(out / "metadata.json", json.dumps(meta, indent=2))
    if echo:
        print(text)
    return out
