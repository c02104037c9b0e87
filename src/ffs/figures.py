"""The figures of ``ffs report`` (PNG, matplotlib): they draw what :mod:`ffs.analysis` computes,
and compute nothing themselves.

Each ``fig_*`` function takes the pyplot module, the cases (or numbers) it draws, the output
folder and a list that collects the paths written, and returns the path (or {regime: path}),
None when there is nothing to draw. Wall units.
"""
from __future__ import annotations

import os

import numpy as np

from . import analysis
from .cases import REGIMES

__all__ = ["LABEL", "REGIME_TEXT", "fig_profiles", "fig_core", "fig_distributions", "fig_f", "fig21", "fig22",
           "fig23", "fig24"]

LABEL = {"xx": "<v'_x v'_x>", "yy": "<v'_y v'_y>", "zz": "<v'_z v'_z>", "xy": "<v'_x v'_y>"}
REGIME_TEXT = {"a": "tau_v < tau_c,pp, phi = 9.44e-5", "b": "tau_v < tau_c,pw, phi = 1.9e-5",
               "c": "tau_c,pp < tau_v, phi = 7e-4"}
_MARKERS = {"a": "o", "b": "s", "c": "^"}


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


def _profiles_axes(ax, sel):
    for r, c in sel.items():
        p = c.profiles
        yd = p["y"].values / (0.5 * c.config.ly)
        ax[0, 0].plot(yd, p["density"].values, label=f"run {r}")
        line, = ax[0, 1].plot(yd, p["mean_vx"].values, label=f"run {r}")
        for k, key in enumerate(analysis.MOMENTS):
            ax[(k + 2) // 3, (k + 2) % 3].plot(yd, p[f"moment_{key}"].values, color=line.get_color())
    ax[0, 1].plot(yd, next(iter(sel.values())).profiles["fluid_U"].values, "k--", lw=0.8, label="fluid U")


def fig_profiles(plt, turb, figures, made):
    """Profiles across the channel, one figure per regime (figs. 4-6, 9-11, 14-16)."""
    out = {}
    for reg in REGIMES:
        sel = analysis.in_regime(turb, reg)
        if not sel:
            continue
        fig, ax = _fig(plt, 2, 3)
        _profiles_axes(ax, sel)
        ax[0, 0].set_ylabel("n / n_mean")
        ax[0, 1].set_ylabel("<v_x>")
        for k, key in enumerate(analysis.MOMENTS):
            ax[(k + 2) // 3, (k + 2) % 3].set_ylabel(LABEL[key])
        for a in ax.flat:
            a.set_xlabel("y / delta")
        ax[0, 0].legend(fontsize=7)
        ax[0, 1].legend(fontsize=7)
        fig.suptitle(f"Profiles, regime {reg} ({REGIME_TEXT[reg]})", fontsize=9)
        out[reg] = _save(fig, figures, f"profiles_{reg}.png", made)
    return out


def _core_points(ax, sel, reg, tau_f):
    x = np.array([c.config.tau_v / tau_f for c in sel])
    est = [analysis.collisionless_core(c) for c in sel]
    for k, key in enumerate(analysis.MOMENTS):
        a = ax.flat[k]
        y = np.array([c.core(key) for c in sel])
        e = np.array([c.core_sem(key) for c in sel])
        a.errorbar(x, y, yerr=np.where(np.isfinite(e), e, 0.0), fmt=_MARKERS[reg], ms=4, label=f"ffs, regime {reg}")
        i, j = "xyz".index(key[0]), "xyz".index(key[1])
        a.plot(x, [m[i, j] for m in est], _MARKERS[reg], mfc="none", color="gray", ms=6,
               label="collisionless tau_v D + shear" if reg == "a" else None)


def fig_core(plt, turb, figures, made):
    """Core second moments against tau_v / tau_f beside Tables 3-4 (figs. 7, 12, 17)."""
    if not turb:
        return None
    tau_f = analysis.tau_f()
    table3, table4 = analysis.printed_core()
    fig, ax = _fig(plt, 2, 2)
    for reg in REGIMES:
        sel = list(analysis.in_regime(turb, reg).values())
        if sel:
            _core_points(ax, sel, reg, tau_f)
    ax.flat[0].plot(*table3, "kx", label="paper (Table 3)")
    ax.flat[3].plot(*table4, "kx", label="paper (Table 4)")
    for k, key in enumerate(analysis.MOMENTS):
        ax.flat[k].set_xlabel("tau_v / tau_f")
        ax.flat[k].set_ylabel(LABEL[key] + " (core)")
    ax.flat[0].legend(fontsize=6)
    ax.flat[3].legend(fontsize=6)
    fig.suptitle("Core (y/delta in [0.8, 1.2]) second moments", fontsize=9)
    return _save(fig, figures, "core_moments.png", made)


def _distribution_axes(ax, sel):
    for r, c in sel.items():
        h = c.histograms
        for k, (name, key) in enumerate((("vx", "xx"), ("vy", "yy"), ("vz", "zz"))):
            v = h[name].values
            pdf = h[f"pdf_{name}"].values
            line, = ax[0, k].semilogy(v, np.where(pdf > 0, pdf, np.nan), label=f"run {r}")
            var = c.results[0].summary()["core_moments"][key]
            if var and var > 0:
                ax[0, k].semilogy(v, analysis.gaussian_1d(v, var), ":", color=line.get_color(), lw=0.8)


def fig_distributions(plt, turb, figures, made):
    """Core velocity distributions beside Gaussians of the same variance (figs. 8, 13, 18)."""
    out = {}
    for reg in REGIMES:
        sel = analysis.in_regime(turb, reg)
        if not sel:
            continue
        fig, ax = _fig(plt, 1, 3)
        _distribution_axes(ax, sel)
        for k, name in enumerate(("v'_x", "v'_y", "v'_z")):
            _data_ylim(ax[0, k])
            ax[0, k].set_xlabel(name)
            ax[0, k].set_ylabel("pdf (core)")
        ax[0, 0].legend(fontsize=7, title="dotted: Gaussian", title_fontsize=6)
        fig.suptitle(f"Core velocity distributions, regime {reg} ({REGIME_TEXT[reg]})", fontsize=9)
        out[reg] = _save(fig, figures, f"distributions_{reg}.png", made)
    return out


def fig_f(plt, F, turb, figures, made):
    """F of eq. (4.1) against tau_v / tau_f, regimes a and c (figs. 19-20)."""
    if not F:
        return None
    tau_f = analysis.tau_f()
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


def fig21(plt, dxx0, figures, made):
    """T_xx / (tau_v D_yy) of the D_xx = 0 runs against St_gamma^2 with the fig. 22 law (fig. 21)."""
    if not dxx0:
        return None
    St, y = analysis.fig21_points(dxx0)
    St2 = St ** 2
    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    ax[0, 0].plot(St2, y, "o", label="ffs, D_xx = 0")
    s = np.linspace(0.0, max(1.0, float(np.nanmax(St2)) * 1.1), 50)
    ax[0, 0].plot(s, analysis.fig21_law(np.sqrt(s)), "k--", lw=0.8, label="14 + 0.12 St^2 (fig. 22 law, D_xx = 0)")
    ax[0, 0].plot(s, 0.5 * s, "k:", lw=0.8, label="St^2 / 2 (collisionless, homogeneous)")
    for r, xv, yv in zip(dxx0, St2, y):
        ax[0, 0].annotate(str(r), (xv, yv), fontsize=6)
    ax[0, 0].set_xlabel("St_gamma^2")
    ax[0, 0].set_ylabel("T_xx / (tau_v D_yy)")
    ax[0, 0].legend(fontsize=6)
    return _save(fig, figures, "fig21_dxx0.png", made)


def fig22(plt, turb, figures, made):
    """Measured core T_xx of regimes a and b against the fig. 22 law."""
    sel = {r: c for r, c in turb.items() if r in REGIMES["a"] + REGIMES["b"]}
    if not sel:
        return None
    law, meas = analysis.fig22_points(sel)
    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    ax[0, 0].plot(law, meas, "o", label="ffs, runs " + ", ".join(map(str, sel)))
    lim = [0.0, 1.1 * float(np.nanmax(np.array(law + meas + [1.0], dtype=float)))]
    ax[0, 0].plot(lim, lim, "k--", lw=0.8, label="T_xx = tau_v D_xx + tau_v D_yy (14 + 0.12 St^2)")
    ax[0, 0].set_xlabel("fig. 22 law")
    ax[0, 0].set_ylabel("T_xx measured (core)")
    ax[0, 0].legend(fontsize=6)
    return _save(fig, figures, "fig22_law.png", made)


def fig23(plt, turb, s5, figures, made):
    """Measured <v_r^2> against eq. (5.16) with and without the forced part (fig. 23)."""
    if not s5:
        return None
    tau_f = analysis.tau_f()
    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    x = [turb[r].config.tau_v / tau_f for r in s5]
    ax[0, 0].errorbar(x, [v["measured"] for v in s5.values()],
                      yerr=[v["measured_sem"] if np.isfinite(v["measured_sem"]) else 0 for v in s5.values()],
                      fmt="o", label="ffs <v_y^2 + v_z^2> (core)")
    ax[0, 0].plot(x, [v["predicted"] for v in s5.values()], "s", mfc="none",
                  label="eq. (5.16) <v_r^2> + tau_v (D_yy + D_zz)")
    ax[0, 0].plot(x, [v["collisional"] for v in s5.values()], "^", mfc="none", label="eq. (5.16) alone")
    ax[0, 0].set_xlabel("tau_v / tau_f")
    ax[0, 0].set_ylabel("<v_r^2>")
    ax[0, 0].legend(fontsize=6)
    return _save(fig, figures, "fig23_radial_mean_square.png", made)


def fig24(plt, turb, s5, figures, made):
    """f(v_r) of runs 1 and 7 (or the first two) against eq. (5.16) and a 2-D Gaussian (fig. 24)."""
    if not s5:
        return None
    fig, ax = _fig(plt, 1, 1, 4.5, 3.5)
    for r in [r for r in (1, 7) if r in s5] or list(s5)[:2]:
        e = s5[r]
        v, f, model, gauss = analysis.radial_curves(turb[r], e)
        line, = ax[0, 0].semilogy(v, f, label=f"ffs run {r}")
        ax[0, 0].semilogy(v, model, "-.", color=line.get_color(), lw=0.8, label=f"eq. (5.16), eps = {e['eps']:.3f}")
        ax[0, 0].semilogy(v, gauss, ":", color=line.get_color(), lw=0.8, label="2-D Gaussian, same <v_r^2>")
    _data_ylim(ax[0, 0])
    ax[0, 0].set_xlabel("v_r")
    ax[0, 0].set_ylabel("f(v_r) (2 pi int v f dv = 1)")
    ax[0, 0].legend(fontsize=6)
    return _save(fig, figures, "fig24_radial_pdf.png", made)
