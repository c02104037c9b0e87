"""``ffs report``: figures (PNG) and tables (markdown) from saved simulation results.

Reads the netCDF files of a sweep (:mod:`ffs.sweep`), groups them by case (the ``case`` stored
in each file's metadata; members of a case are averaged with
:class:`particles.EnsembleResult`), and writes one markdown report with:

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
  :func:`theory.radial_mean_square`, :func:`theory.radial_pdf`);
- our collision times beside Table 1's, and our Tables 2, 3 and 4 beside the printed ones
  (:func:`theory.streamwise_sources`, :func:`theory.crossstream_sources`, printed values from
  :func:`theory.load_table`) with relative differences.

No physics here beyond bookkeeping: every estimate comes from :mod:`theory`, every measurement
from the result files. tau_v D_ij are the flow's values at the channel centre (y = delta); tau_f
is the model's centre streamwise integral time (particles.couette.DEFAULT_MODEL.tau_f, 54).
Wall units throughout.
"""
from __future__ import annotations

import glob
import math
import os
import time
from dataclasses import dataclass, field

import numpy as np

from ffs import theory

from .cases import REGIMES, parse_case

__all__ = ["CaseData", "load_cases", "write_report", "register"]

_MOMENTS = ("xx", "yy", "zz", "xy")
_LABEL = {"xx": "<v'_x v'_x>", "yy": "<v'_y v'_y>", "zz": "<v'_z v'_z>", "xy": "<v'_x v'_y>"}
_REGIME_TEXT = {"a": "tau_v < tau_c,pp, phi = 9.44e-5", "b": "tau_v < tau_c,pw, phi = 1.9e-5",
                "c": "tau_c,pp < tau_v, phi = 7e-4"}


def _tau_f():
    from ffs.particles.couette import DEFAULT_MODEL

    return DEFAULT_MODEL.tau_f


@dataclass
class CaseData:
    """All members of one case, averaged."""
    case: str
    results: list
    run: int | None = None
    variant: str | None = None
    summary: dict = field(default_factory=dict)      # mean over members (numeric entries)
    sem: dict = field(default_factory=dict)          # standard errors (members, or batch means for one)

    @property
    def config(self):
        return self.results[0].config

    @property
    def regime(self):
        for k, runs in REGIMES.items():
            if self.run in runs:
                return k
        return None

    @property
    def profiles(self):
        if len(self.results) == 1:
            return self.results[0].profiles
        from ffs import particles

        return particles.EnsembleResult(self.results).profiles_mean

    @property
    def histograms(self):
        return self.results[0].histograms

    def core(self, key):
        return self.summary.get("core_moments", {}).get(key, math.nan)

    def core_sem(self, key):
        return self.sem.get("core_moments", {}).get(key, math.nan)

    def centre_tau_D(self, turbulent=True):
        """tau_v D_ij (3x3) of the flow at the channel centre; ``turbulent`` ignores
        turbulence = false and D_scale (the values the paper's tables use)."""
        cfg = self.config
        if turbulent and (not cfg.turbulence or any(v != 1.0 for v in cfg.D_scale.values())):
            cfg = cfg.replace(turbulence=True, D_scale=None)
        return cfg.tau_v * cfg.flow.diffusion(np.array([0.5 * cfg.ly]))[0]

    @property
    def shear_rate(self):
        return self.summary.get("shear_rate_core", math.nan)

    @property
    def St_gamma(self):
        return self.shear_rate * self.config.tau_v

    @property
    def number_density(self):
        c = self.config
        return c.n_particles / (c.lx * c.ly * c.lz)


def _nan(x):
    return math.nan if x is None else float(x)


def _mean_sem(dicts):
    """Mean and standard error over members of nested numeric dicts (None -> NaN)."""
    out_m, out_s = {}, {}
    for k, v in dicts[0].items():
        if isinstance(v, dict):
            sub = [d.get(k, {}) for d in dicts]
            out_m[k], out_s[k] = _mean_sem(sub)
        elif isinstance(v, (int, float)) or v is None:
            x = np.array([_nan(d.get(k)) for d in dicts], dtype=float)
            out_m[k] = float(np.mean(x))
            out_s[k] = float(np.std(x, ddof=1) / math.sqrt(x.size)) if x.size > 1 else math.nan
    return out_m, out_s


def load_cases(paths):
    """Read result files (a folder, a glob, or a list of paths) into {case: CaseData}."""
    from ffs import particles

    if isinstance(paths, (str, os.PathLike)):
        p = os.fspath(paths)
        paths = sorted(glob.glob(os.path.join(p, "*.nc"))) if os.path.isdir(p) else sorted(glob.glob(p))
    paths = list(paths)
    if not paths:
        raise ValueError("no result files (*.nc) to report on")
    groups = {}
    for path in paths:
        res = particles.SimulationResult.from_netcdf(path)
        case = res.metadata.get("case") or os.path.splitext(os.path.basename(path))[0]
        groups.setdefault(case, []).append(res)
    cases = {}
    for case, results in groups.items():
        results.sort(key=lambda r: r.config.seed)
        try:
            run, variant = parse_case(case)
        except ValueError:
            run, variant = None, None
        sums = [r.summary() for r in results]
        mean, sem = _mean_sem(sums)
        if len(results) == 1:  # batch-means standard errors of the single run
            s = sums[0]
            sem = {"core_moments": {k: _nan(v) for k, v in s.get("core_moments_sem", {}).items()},
                   "shear_rate_core": _nan(s.get("shear_rate_core_sem"))}
        cases[case] = CaseData(case, results, run, variant, mean, sem)
    return cases


def _by_variant(cases, variant, runs=None):
    out = {c.run: c for c in cases.values() if c.run is not None and c.variant == variant}
    if runs is not None:
        out = {r: c for r, c in out.items() if r in runs}
    return dict(sorted(out.items()))


def _rel(ours, printed):
    if not (np.isfinite(ours) and np.isfinite(printed)) or printed == 0:
        return "—"
    return f"{ours / printed - 1.0:+.0%}"


def _g(x, fmt=".3g"):
    return "—" if x is None or not np.isfinite(x) else format(float(x), fmt)


def _pair(printed, ours, fmt=".3g"):
    return f"{_g(printed, fmt)} / {_g(ours, fmt)} ({_rel(ours, printed)})"


def _md_table(head, rows):
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------- figures
def _fig(plt, nrows, ncols, w=4.0, h=3.2):
    fig, axes = plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False)
    return fig, axes


def _save(fig, figures, name, made):
    path = os.path.join(figures, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    fig.clf()
    made.append(path)
    return path


def _data_ylim(ax):
    """Log-axis limits from the solid (data) lines only: theory curves may fall far below."""
    vals = [np.asarray(ln.get_ydata(), dtype=float) for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    vals = np.concatenate(vals) if vals else np.array([])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if vals.size:
        ax.set_ylim(vals.min() / 10.0, vals.max() * 3.0)


def _fig_profiles(plt, turb, figures, made):
    out = {}
    for reg, runs in REGIMES.items():
        sel = {r: c for r, c in turb.items() if r in runs}
        if not sel:
            continue
        fig, ax = _fig(plt, 2, 3)
        for r, c in sel.items():
            p = c.profiles
            yd = p["y"].values / (0.5 * c.config.ly)
            ax[0, 0].plot(yd, p["density"].values, label=f"run {r}")
            line, = ax[0, 1].plot(yd, p["mean_vx"].values, label=f"run {r}")
            for k, key in enumerate(_MOMENTS):
                a = ax[(k + 2) // 3, (k + 2) % 3]
                a.plot(yd, p[f"moment_{key}"].values, color=line.get_color())
        ax[0, 1].plot(yd, next(iter(sel.values())).profiles["fluid_U"].values, "k--", lw=0.8, label="fluid U")
        ax[0, 0].set_ylabel("n / n_mean")
        ax[0, 1].set_ylabel("<v_x>")
        for k, key in enumerate(_MOMENTS):
            ax[(k + 2) // 3, (k + 2) % 3].set_ylabel(_LABEL[key])
        for a in ax.flat:
            a.set_xlabel("y / delta")
        ax[0, 0].legend(fontsize=7)
        ax[0, 1].legend(fontsize=7)
        fig.suptitle(f"Profiles, regime {reg} ({_REGIME_TEXT[reg]})", fontsize=9)
        out[reg] = _save(fig, figures, f"profiles_{reg}.png", made)
    return out


def _fig_core(plt, turb, figures, made):
    if not turb:
        return None
    tau_f = _tau_f()
    t3, t4 = theory.load_table("table3"), theory.load_table("table4")
    fig, ax = _fig(plt, 2, 2)
    markers = {"a": "o", "b": "s", "c": "^"}
    for reg, runs in REGIMES.items():
        sel = [c for r, c in turb.items() if r in runs]
        if not sel:
            continue
        x = np.array([c.config.tau_v / tau_f for c in sel])
        for k, key in enumerate(_MOMENTS):
            a = ax.flat[k]
            y = np.array([c.core(key) for c in sel])
            e = np.array([c.core_sem(key) for c in sel])
            a.errorbar(x, y, yerr=np.where(np.isfinite(e), e, 0.0), fmt=markers[reg], ms=4, label=f"ffs, regime {reg}")
            i, j = "xyz".index(key[0]), "xyz".index(key[1])
            est = [theory.shear_temperature(c.config.tau_v, c.centre_tau_D() / c.config.tau_v,
                                            c.shear_rate if np.isfinite(c.shear_rate) else 0.0)[i, j] for c in sel]
            a.plot(x, est, markers[reg], mfc="none", color="gray", ms=6,
                   label="collisionless tau_v D + shear" if reg == "a" else None)
    ax.flat[0].plot(t3["tau_v"] / tau_f, t3["T_xx"], "kx", label="paper (Table 3)")
    ax.flat[3].plot(t4["tau_v"] / tau_f, t4["T_xy"], "kx", label="paper (Table 4)")
    for k, key in enumerate(_MOMENTS):
        ax.flat[k].set_xlabel("tau_v / tau_f")
        ax.flat[k].set_ylabel(_LABEL[key] + " (core)")
    ax.flat[0].legend(fontsize=6)
    ax.flat[3].legend(fontsize=6)
    fig.suptitle("Core (y/delta in [0.8, 1.2]) second moments", fontsize=9)
    return _save(fig, figures, "core_moments.png", made)


def _fig_distributions(plt, turb, figures, made):
    out = {}
    for reg, runs in REGIMES.items():
        sel = {r: c for r, c in turb.items() if r in runs}
        if not sel:
            continue
        fig, ax = _fig(plt, 1, 3)
        for r, c in sel.items():
            h = c.histograms
            for k, (name, key) in enumerate((("vx", "xx"), ("vy", "yy"), ("vz", "zz"))):
                v = h[name].values
                pdf = h[f"pdf_{name}"].values
                line, = ax[0, k].semilogy(v, np.where(pdf > 0, pdf, np.nan), label=f"run {r}")
                var = c.results[0].summary()["core_moments"][key]
                if var and var > 0:
                    ax[0, k].semilogy(v, np.exp(-v ** 2 / (2 * var)) / math.sqrt(2 * math.pi * var), ":",
                                      color=line.get_color(), lw=0.8)
        for k, name in enumerate(("v'_x", "v'_y", "v'_z")):
            _data_ylim(ax[0, k])
            ax[0, k].set_xlabel(name)
            ax[0, k].set_ylabel("pdf (core)")
        ax[0, 0].legend(fontsize=7, title="dotted: Gaussian", title_fontsize=6)
        fig.suptitle(f"Core velocity distributions, regime {reg} ({_REGIME_TEXT[reg]})", fontsize=9)
        out[reg] = _save(fig, figures, f"distributions_{reg}.png", made)
    return out


def _f_factors(turb, lam):
    """{run: (F_xx, F_yy, F_zz)} of eq. (4.1) from paired runs (bins finite in both)."""
    out = {}
    for r in sorted(set(turb) & set(lam)):
        pt, p0 = turb[r].profiles, lam[r].profiles
        mt = np.array([pt[f"moment_{k}"].values for k in ("xx", "yy", "zz")])
        m0 = np.array([p0[f"moment_{k}"].values for k in ("xx", "yy", "zz")])
        ok = np.all(np.isfinite(mt), axis=0) & np.all(np.isfinite(m0), axis=0)
        if ok.sum() < 2:
            continue
        # diagonal moments are >= 0; the sampler's central moments can round to -1e-19
        out[r] = theory.f_factor(pt["y"].values[ok], np.maximum(mt[:, ok], 0.0), np.maximum(m0[:, ok], 0.0))
    return out


def _fig_f(plt, F, turb, figures, made):
    if not F:
        return None
    tau_f = _tau_f()
    fig, ax = _fig(plt, 1, 2)
    for k, reg in enumerate(("a", "c")):
        runs = [r for r in F if r in REGIMES[reg]]
        x = [turb[r].config.tau_v / tau_f for r in runs]
        for i, (comp, m) in enumerate(zip(("x", "y", "z"), ("o", "D", "s"))):
            ax[0, k].plot(x, [F[r][i] for r in runs], "--" + m, label=f"F, {comp}")
        ax[0, k].set_xlabel("tau_v / tau_f")
        ax[0, k].set_ylabel("F (eq. 4.1)")
        ax[0, k].set_title(f"regime {reg} (fig. {19 if reg == 'a' else 20})", fontsize=8)
        ax[0, k].legend(fontsize=7)
    return _save(fig, figures, "f_factor.png", made)


def _fig21(plt, dxx0, figures, made):
    if not dxx0:
        return None
    St2 = np.array([c.St_gamma ** 2 for c in dxx0.values()])
    y = np.array([c.core("xx") / c.centre_tau_D()[1, 1] for c in dxx0.values()])
    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    ax[0, 0].plot(St2, y, "o", label="ffs, D_xx = 0")
    s = np.linspace(0.0, max(1.0, float(np.nanmax(St2)) * 1.1), 50)
    ax[0, 0].plot(s, 14.0 + 0.12 * s, "k--", lw=0.8, label="14 + 0.12 St^2 (fig. 22 law, D_xx = 0)")
    ax[0, 0].plot(s, 0.5 * s, "k:", lw=0.8, label="St^2 / 2 (collisionless, homogeneous)")
    for r, c, xv, yv in zip(dxx0, dxx0.values(), St2, y):
        ax[0, 0].annotate(str(r), (xv, yv), fontsize=6)
    ax[0, 0].set_xlabel("St_gamma^2")
    ax[0, 0].set_ylabel("T_xx / (tau_v D_yy)")
    ax[0, 0].legend(fontsize=6)
    return _save(fig, figures, "fig21_dxx0.png", made)


def _fig22(plt, turb, figures, made):
    sel = {r: c for r, c in turb.items() if r in REGIMES["a"] + REGIMES["b"]}
    if not sel:
        return None
    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    law = []
    for r, c in sel.items():
        tD = c.centre_tau_D()
        law.append(float(theory.fig22_streamwise_temperature(tD[0, 0], tD[1, 1], c.St_gamma))
                   if np.isfinite(c.St_gamma) else math.nan)
    meas = [c.core("xx") for c in sel.values()]
    ax[0, 0].plot(law, meas, "o", label="ffs, runs " + ", ".join(map(str, sel)))
    lim = [0.0, 1.1 * float(np.nanmax(np.array(law + meas + [1.0], dtype=float)))]
    ax[0, 0].plot(lim, lim, "k--", lw=0.8, label="T_xx = tau_v D_xx + tau_v D_yy (14 + 0.12 St^2)")
    ax[0, 0].set_xlabel("fig. 22 law")
    ax[0, 0].set_ylabel("T_xx measured (core)")
    ax[0, 0].legend(fontsize=6)
    return _save(fig, figures, "fig22_law.png", made)


def _section5_row(c):
    """Measured and predicted <v_r^2> of one run (figs. 23): eps from eq. (5.15) with the measured T_xx."""
    T_xx = c.core("xx")
    tD = c.centre_tau_D()
    eps = float(theory.collision_parameter(c.config.tau_v, c.number_density, c.config.diameter, T_xx))
    coll = float(theory.radial_mean_square(T_xx, eps))
    return {"T_xx": T_xx, "eps": eps, "collisional": coll, "turbulent": tD[1, 1] + tD[2, 2],
            "predicted": coll + tD[1, 1] + tD[2, 2], "measured": c.core("yy") + c.core("zz"),
            "measured_sem": math.hypot(c.core_sem("yy"), c.core_sem("zz"))}


def _fig23_24(plt, turb, figures, made):
    sel = {r: c for r, c in turb.items() if r in REGIMES["a"] + REGIMES["b"] and c.core("xx") > 0}
    if not sel:
        return None, None, {}
    rows = {r: _section5_row(c) for r, c in sel.items()}
    tau_f = _tau_f()
    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    x = [sel[r].config.tau_v / tau_f for r in rows]
    ax[0, 0].errorbar(x, [v["measured"] for v in rows.values()],
                      yerr=[v["measured_sem"] if np.isfinite(v["measured_sem"]) else 0 for v in rows.values()],
                      fmt="o", label="ffs <v_y^2 + v_z^2> (core)")
    ax[0, 0].plot(x, [v["predicted"] for v in rows.values()], "s", mfc="none",
                  label="eq. (5.16) <v_r^2> + tau_v (D_yy + D_zz)")
    ax[0, 0].plot(x, [v["collisional"] for v in rows.values()], "^", mfc="none", label="eq. (5.16) alone")
    ax[0, 0].set_xlabel("tau_v / tau_f")
    ax[0, 0].set_ylabel("<v_r^2>")
    ax[0, 0].legend(fontsize=6)
    p23 = _save(fig, figures, "fig23_radial_mean_square.png", made)

    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    show = [r for r in (1, 7) if r in sel] or list(sel)[:2]
    for r in show:
        h = sel[r].histograms
        v = h["vr"].values
        f = h["pdf_vr_2d"].values
        line, = ax[0, 0].semilogy(v, np.where(f > 0, f, np.nan), label=f"ffs run {r}")
        e = rows[r]
        ax[0, 0].semilogy(v, theory.radial_pdf(v, e["T_xx"], e["eps"]), "-.", color=line.get_color(), lw=0.8,
                          label=f"eq. (5.16), eps = {e['eps']:.3f}")
        ax[0, 0].semilogy(v, theory.radial_gaussian_pdf(v, e["measured"]), ":", color=line.get_color(), lw=0.8,
                          label="2-D Gaussian, same <v_r^2>")
    _data_ylim(ax[0, 0])
    ax[0, 0].set_xlabel("v_r")
    ax[0, 0].set_ylabel("f(v_r) (2 pi int v f dv = 1)")
    ax[0, 0].legend(fontsize=6)
    p24 = _save(fig, figures, "fig24_radial_pdf.png", made)
    return p23, p24, rows


# ---------------------------------------------------------------------------- tables
def _safe(fun, *args):
    """fun(*args), or a mapping that answers NaN for every key when an input is not usable
    (e.g. no measured shear rate in a very short run)."""
    try:
        return fun(*args)
    except ValueError:
        return _NaNs()


class _NaNs(dict):
    def __missing__(self, key):
        return math.nan


def _runs_table(cases):
    rows = []
    for c in sorted(cases.values(), key=lambda c: (c.run or 99, c.variant or "", c.case)):
        cfg = c.config
        s = c.results[0].summary()
        rows.append([c.case, cfg.n_particles, f"{cfg.diameter:.4g}", f"{cfg.tau_v:g}", f"{cfg.warmup:g}",
                     f"{cfg.sample:g}", cfg.dt, len(c.results),
                     f"{sum(r.summary()['wall_seconds'] for r in c.results):.0f}",
                     _g(s.get("particle_steps_per_second"), ".3g")])
    return _md_table(["case", "N", "d", "tau_v", "warm-up", "sampling", "dt", "members", "wall s",
                      "particle-steps/s"], rows)


def _collision_table(turb):
    t1 = theory.load_table("table1")
    rows = []
    for r, c in turb.items():
        i = r - 1
        ct = c.summary.get("collision_times", {})
        rows.append([r, _pair(t1["tau_c_pp"][i], ct.get("particle_particle", math.nan), ".4g"),
                     _pair(t1["tau_c_pw"][i], ct.get("particle_wall", math.nan), ".4g"),
                     f"{t1['tau_v'][i]:g}"])
    return _md_table(["run", "tau_c,pp Table 1 / ffs (rel.)", "tau_c,pw Table 1 / ffs (rel.)", "tau_v"], rows)


def _table2(turb):
    t2 = theory.load_table("table2")
    rows = []
    for i in range(t2["d"].size):
        r = i + 1
        if r not in turb:
            continue
        c = turb[r]
        tD = c.centre_tau_D()
        s = _safe(theory.streamwise_sources, c.config.diameter, c.config.phi, c.config.tau_v, c.St_gamma,
                  tD[0, 0], tD[1, 1])
        rows.append([r, _pair(t2["St_gamma"][i], c.St_gamma), _pair(t2["tau_Dxx"][i], tD[0, 0]),
                     _pair(t2["tau_Dyy"][i], tD[1, 1]),
                     _pair(t2["tau_Dyy_St_gamma_sq"][i], float(s["tau_Dyy_St_gamma_sq"])),
                     _pair(t2["gamma_d_sq"][i], float(s["gamma_d_sq"])),
                     _pair(t2["phi_gamma_d_sq_St_gamma_cubed"][i], float(s["phi_gamma_d_sq_St_gamma_cubed"])),
                     _g(c.core("xx"))])
    return _md_table(["run", "St_gamma", "tau_v D_xx", "tau_v D_yy", "tau_v D_yy St_gamma^2", "(gamma d)^2",
                      "phi (gamma d)^2 St_gamma^3", "T_xx ffs"], rows)


def _table3(turb):
    t3 = theory.load_table("table3")
    rows = []
    for i in range(t3["d"].size):
        r = i + 1
        if r not in turb:
            continue
        c = turb[r]
        tD = c.centre_tau_D()
        T = c.core("xx")
        if not T > 0:
            continue
        s = _safe(theory.crossstream_sources, c.config.diameter, c.config.phi, c.config.tau_v, c.St_gamma, tD[1, 1], T)
        rows.append([r, _pair(t3["tau_Dyy"][i], tD[1, 1]), _pair(t3["gamma_d_sq"][i], float(s["gamma_d_sq"])),
                     _pair(t3["phi_gamma_d_sq_St_gamma"][i], float(s["phi_gamma_d_sq_St_gamma"])),
                     _pair(t3["T_xx"][i], T),
                     _pair(t3["phi_sqrtTxx_tau_over_d_Txx"][i], float(s["phi_sqrtTxx_tau_over_d_Txx"])),
                     _g(c.core("yy")), _g(float(s["eps"]))])
    return _md_table(["run", "tau_v D_yy", "(gamma d)^2", "phi (gamma d)^2 St_gamma", "T_xx",
                      "phi (T_xx^1/2 tau_v / d) T_xx", "T_yy ffs", "eps (5.15)"], rows)


def _table4(turb):
    t4 = theory.load_table("table4")
    rows = []
    for i in range(t4["tau_v"].size):
        r = 10 + i
        if r not in turb:
            continue
        c = turb[r]
        tD = c.centre_tau_D()
        tr = (c.core("xx") + c.core("yy") + c.core("zz")) / 3.0
        rows.append([r, f"{t4['tau_v'][i]:g}", _pair(t4["T_trace_over_3"][i], tr),
                     _pair(t4["tau_D_trace_over_3"][i], float(np.trace(tD)) / 3.0),
                     _pair(t4["T_xy"][i], c.core("xy")), _pair(t4["tau_Dxy"][i], tD[0, 1])])
    return _md_table(["run", "tau_v", "T trace / 3", "tau_v D trace / 3", "T_xy", "tau_v D_xy"], rows)


def _core_table(turb):
    rows = []
    for r, c in turb.items():
        rows.append([r] + [f"{_g(c.core(k))} ± {_g(c.core_sem(k), '.2g')}" for k in _MOMENTS]
                    + [_g(c.summary.get("mean_velocity_core")), _g(c.St_gamma)])
    return _md_table(["run"] + [f"{_LABEL[k]}" for k in _MOMENTS] + ["<v_x> core", "St_gamma"], rows)


def _checks(cases):
    """Conservation checks on every case: the concentration integrates to N; <v'_x v'_y> near the walls."""
    rows = []
    for c in sorted(cases.values(), key=lambda c: (c.run or 99, c.variant or "")):
        p = c.profiles
        width = np.diff(p["y_edge"].values)
        total = float(np.sum(p["concentration"].values * width))
        xy = p["moment_xy"].values
        fin = np.flatnonzero(np.isfinite(xy))
        wall = float(np.nanmax(np.abs(xy[[fin[0], fin[-1]]]))) if fin.size else math.nan
        rows.append([c.case, c.config.n_particles, f"{total:.6g}", _g(wall, ".2g"), _g(np.nanmax(np.abs(xy)), ".2g")])
    return _md_table(["case", "N", "int concentration dy", "abs <v'_x v'_y> first/last bin", "max abs <v'_x v'_y>"],
                     rows)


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
  time, and the measured collision times agree with Table 1's in regimes a and c.
"""


def _span(x):
    x = np.asarray([v for v in x if np.isfinite(v)], dtype=float)
    if x.size == 0:
        return None
    return f"{x.min():+.0%} to {x.max():+.0%}" if x.size > 1 else f"{x[0]:+.0%}"


def _summary_lines(turb, F, dxx0, s5):
    """Ranges of the relative differences, computed from the tables above."""
    t1, t3, t4 = (theory.load_table(k) for k in ("table1", "table3", "table4"))
    out = []
    for reg, runs in REGIMES.items():
        sel = [r for r in turb if r in runs]
        pp = _span([_nan(turb[r].summary.get("collision_times", {}).get("particle_particle")) / t1["tau_c_pp"][r - 1] - 1
                    for r in sel])
        pw = _span([_nan(turb[r].summary.get("collision_times", {}).get("particle_wall")) / t1["tau_c_pw"][r - 1] - 1
                    for r in sel])
        if pp or pw:
            out.append(f"collision times, regime {reg} (runs {sel[0]}-{sel[-1]}): particle-particle {pp}, "
                       f"particle-wall {pw} against Table 1")
    txx = _span([turb[r].core("xx") / t3["T_xx"][r - 1] - 1 for r in turb if r <= 5])
    if txx:
        out.append(f"core T_xx, runs 1-5: {txx} against Table 3")
    tr = _span([(turb[r].core("xx") + turb[r].core("yy") + turb[r].core("zz")) / 3 / t4["T_trace_over_3"][r - 10] - 1
                for r in turb if r >= 10])
    txy = _span([turb[r].core("xy") / t4["T_xy"][r - 10] - 1 for r in turb if r >= 10])
    if tr:
        out.append(f"core T trace/3 and T_xy, runs 10-16: {tr} and {txy} against Table 4")
    for reg, quoted in (("a", "0.3-0.8"), ("c", "0.1-0.25")):
        vals = [v for r, v in F.items() if r in REGIMES[reg]]
        if vals:
            v = np.array(vals)
            out.append(f"F of eq. (4.1), regime {reg}: {v.min():.2f} to {v.max():.2f} over the three components "
                       f"(the paper quotes {quoted})")
    if dxx0:
        out.append("D_xx = 0 runs: T_xx / (tau_v D_yy) is " + _span(
            [c.core("xx") / c.centre_tau_D()[1, 1] / (14 + 0.12 * c.St_gamma ** 2) - 1 for c in dxx0.values()])
            + " from the high-St_gamma law 14 + 0.12 St_gamma^2 of figs. 21-22")
    if s5:
        out.append("<v_r^2> (core, v_y^2 + v_z^2): " + _span([v["measured"] / v["predicted"] - 1 for v in s5.values()])
                   + " from eq. (5.16) + tau_v (D_yy + D_zz); in a homogeneous periodic box "
                     "(docs/examples/section5_vs_simulation.py) the simulator agrees with eq. (5.16) to within "
                     "+5 % to +12 % for eps = 0.05-0.2, so the excess in the channel comes from what the analysis "
                     "leaves out (walls and cross-channel transport, cross-stream forcing feeding the collisions, "
                     "eps not small)")
    return "".join(f"- {ln}\n" for ln in out)


def write_report(paths, report, figures=None, title="ffs report", note=None):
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

    Returns
    -------
    str : the report path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0 = time.perf_counter()
    cases = load_cases(paths)
    report = os.fspath(report)
    base = os.path.dirname(os.path.abspath(report))
    figures = os.path.join(base, "figures") if figures is None else os.fspath(figures)
    os.makedirs(base, exist_ok=True)
    os.makedirs(figures, exist_ok=True)
    made = []
    turb = _by_variant(cases, "turbulent")
    lam = _by_variant(cases, "laminar")
    dxx0 = _by_variant(cases, "dxx0")

    def link(path, caption):
        return f"![{caption}]({os.path.relpath(path, base)})\n" if path else ""

    try:
        prof = _fig_profiles(plt, turb, figures, made)
        core = _fig_core(plt, turb, figures, made)
        dist = _fig_distributions(plt, turb, figures, made)
        F = _f_factors(turb, lam)
        pf = _fig_f(plt, F, turb, figures, made)
        p21 = _fig21(plt, dxx0, figures, made)
        p22 = _fig22(plt, turb, figures, made)
        p23, p24, s5 = _fig23_24(plt, turb, figures, made)
    finally:
        plt.close("all")

    md = [f"# {title}\n"]
    if note:
        md.append(note + "\n")
    md.append("Fluctuating-force simulations (particles/) in the embedded Couette flow, compared with the numbers "
              "printed in Goswami & Kumaran (2010, Part 2). Wall units. Cells `a / b (c)` read *printed / "
              "ours (relative difference)*. Core = y/delta in [0.8, 1.2].\n")
    md.append("## Runs\n")
    md.append("`wall s`: the whole of each run, numba compilation included; `particle-steps/s`: the step "
              "loop alone, of the first member (summary key `step_seconds`).\n")
    md.append(_runs_table(cases))
    md.append("\n## Profiles across the channel (figs. 4-6, 9-11, 14-16)\n")
    for reg, p in prof.items():
        md.append(link(p, f"profiles regime {reg}"))
    md.append("\n## Core second moments against tau_v / tau_f (figs. 7, 12, 17)\n")
    md.append(link(core, "core moments"))
    if turb:
        md.append("\n" + _core_table(turb))
    md.append("\n## Core velocity distributions (figs. 8, 13, 18)\n")
    for reg, p in dist.items():
        md.append(link(p, f"distributions regime {reg}"))
    md.append("\n## Effect of turbulence: F of eq. (4.1) (figs. 19-20)\n")
    if F:
        md.append(link(pf, "F factor"))
        md.append("\n" + _md_table(["run", "tau_v / tau_f", "F_x", "F_y", "F_z"],
                                   [[r, f"{turb[r].config.tau_v / _tau_f():.3g}"] + [f"{x:.3f}" for x in v]
                                    for r, v in F.items()]))
        md.append("\nThe paper reports F of 0.3-0.8 in regime a and 0.1-0.25 in regime c.\n")
    else:
        md.append("No pair of runs with and without turbulence.\n")
    md.append("\n## D_xx = 0 runs (fig. 21) and the fig. 22 law\n")
    md.append(link(p21, "fig 21"))
    if dxx0:
        md.append("\n" + _md_table(["run", "St_gamma", "St_gamma^2", "T_xx / (tau_v D_yy)", "14 + 0.12 St_gamma^2"],
                                   [[r, _g(c.St_gamma), _g(c.St_gamma ** 2), _g(c.core("xx") / c.centre_tau_D()[1, 1]),
                                     _g(14 + 0.12 * c.St_gamma ** 2)] for r, c in dxx0.items()]))
    md.append(link(p22, "fig 22 law"))
    md.append("\n## Section 5: <v_r^2> and f(v_r) (figs. 23-24)\n")
    if s5:
        md.append(link(p23, "fig 23"))
        md.append(link(p24, "fig 24"))
        md.append("\n" + _md_table(["run", "T_xx", "eps (5.15)", "<v_r^2> eq. (5.16)", "tau_v (D_yy + D_zz)",
                                    "sum", "<v_r^2> ffs"],
                                   [[r, _g(v["T_xx"]), _g(v["eps"]), _g(v["collisional"]), _g(v["turbulent"]),
                                     _g(v["predicted"]), f"{_g(v['measured'])} ± {_g(v['measured_sem'], '.2g')}"]
                                    for r, v in s5.items()]))
    md.append("\n## Collision times beside Table 1\n")
    md.append(_collision_table(turb) if turb else "No turbulent Table-1 run.\n")
    md.append("\n## Table 2 (streamwise sources), printed / ours\n")
    md.append(_table2(turb))
    md.append("\n## Table 3 (cross-stream sources), printed / ours\n")
    md.append(_table3(turb))
    md.append("\n## Table 4 (centre temperature, runs 10-16), printed / ours\n")
    md.append(_table4(turb))
    md.append("\n## Checks on every run\n")
    md.append("The concentration integrates to the particle count; the particle shear stress vanishes at the "
              "walls (first and last bins, within d/2 of the contact plane, against its maximum).\n\n")
    md.append(_checks(cases))
    md.append("\n## Summary of the differences (computed from the tables above)\n")
    md.append(_summary_lines(turb, F, dxx0, s5) or "Nothing to compare.\n")
    md.append("\n" + _DIFFER)
    md.append(f"\n_Report written in {time.perf_counter() - t0:.1f} s from {sum(len(c.results) for c in cases.values())}"
              f" result file(s)._\n")
    text = "\n".join(md)
    tmp = report + ".tmp"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, report)
    return report


def _cli(args):
    out = write_report(args.results, os.path.join(args.out, args.name), figures=args.figures, title=args.title)
    print(f"wrote {out}")


def register(subparsers):
    """Add ``ffs report`` to an argparse sub-parser collection."""
    p = subparsers.add_parser("report", help="figures and tables (markdown + PNG) from saved results")
    p.add_argument("results", help="folder (or glob) of result files written by ffs sweep / ffs run")
    p.add_argument("--out", default="results/report", help="output folder (default: %(default)s)")
    p.add_argument("--name", default="report.md", help="markdown file name (default: %(default)s)")
    p.add_argument("--figures", default=None, help="figure folder (default: OUT/figures)")
    p.add_argument("--title", default="ffs report", help="report heading")
    p.set_defaults(func=_cli)
    return p
