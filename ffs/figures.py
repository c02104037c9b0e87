"""The figures of ``ffs report`` (PNG, matplotlib): they draw what :mod:`ffs.analysis` computes,
and compute nothing themselves.

Each ``fig_*`` function takes the pyplot module, the cases (or numbers) it draws, the output
folder and a list that collects the paths written, and returns the path (or {regime: path}),
None when there is nothing to draw. Wall units.
"""
from __future__ import annotations

import os

import numpy as np

from ffs.particles.files import atomic_write

from . import analysis
from .cases import REGIMES

__all__ = ["LABEL", "REGIME_TEXT", "COLUMN", "PAGE", "STYLE", "use_style", "fig_profiles", "fig_core", "fig_distributions", "fig_f", "fig21", "fig22",
           "fig23", "fig24", "fig_snapshot", "snapshot_figure"]

#: Figure widths (inches): one journal column, one page.
COLUMN, PAGE = 3.4, 7.0
#: The package's matplotlib style (math text, sizes for COLUMN, 300 dpi).
STYLE = os.path.join(os.path.dirname(__file__), "data", "ffs.mplstyle")
#: Axis labels in math text with their wall units.
LABEL = {"xx": r"$\langle v'_x v'_x\rangle$ ($u_*^2$)", "yy": r"$\langle v'_y v'_y\rangle$ ($u_*^2$)",
         "zz": r"$\langle v'_z v'_z\rangle$ ($u_*^2$)", "xy": r"$\langle v'_x v'_y\rangle$ ($u_*^2$)"}
TAU_RATIO = r"$\tau_v / \tau_f$"
Y_DELTA = r"$y / \delta$"
REGIME_TEXT = {"a": r"$\tau_v < \tau_{c,pp}$, $\phi = 9.44\times10^{-5}$",
               "b": r"$\tau_v < \tau_{c,pw}$, $\phi = 1.9\times10^{-5}$",
               "c": r"$\tau_{c,pp} < \tau_v$, $\phi = 7\times10^{-4}$"}
_MARKERS = {"a": "o", "b": "s", "c": "^"}
#: The ranges of F that section 4 quotes (regime a: fig. 19, regime c: fig. 20).
F_BANDS = {"a": (0.3, 0.8), "c": (0.1, 0.25)}


def use_style(plt):
    """Apply the package style (STYLE) to pyplot from now on in this process (``ffs report``
    uses ``plt.style.context(STYLE)`` instead, which restores the settings after)."""
    plt.style.use(STYLE)


def _fig(plt, nrows, ncols, width=None, aspect=0.75):
    """A figure of ``ncols`` x ``nrows`` panels, COLUMN wide for one panel and PAGE for more."""
    w = width or (COLUMN if ncols == 1 else PAGE)
    fig, axes = plt.subplots(nrows, ncols, figsize=(w, w / ncols * aspect * nrows), squeeze=False)
    return fig, axes


def _save(fig, figures, name, made):
    """Save as PNG; the figure stays open (for inspection) until the caller closes it."""
    path = os.path.join(figures, name)
    # laid out by the style's constrained layout; atomically, a full disk named with the file
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))
    made.append(path)
    return path


def _band(ax, x, y, sem, color):
    """A shaded band of +- one standard error about y where the error is known."""
    sem = np.asarray(sem, dtype=float)
    if np.any(np.isfinite(sem)):
        ax.fill_between(x, y - sem, y + sem, color=color, alpha=0.25, lw=0)


def _data_ylim(ax):
    """Log-axis limits from the solid (data) lines only: theory curves may fall far below."""
    vals = [np.asarray(ln.get_ydata(), dtype=float) for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    vals = np.concatenate(vals) if vals else np.array([])
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if vals.size:
        ax.set_ylim(vals.min() / 10.0, vals.max() * 3.0)


def _profiles_axes(ax, sel):
    for r, c in sel.items():
        p, sem = c.profiles, c.profiles_sem
        yd = p["y"].values / (0.5 * c.config.ly)
        for a, name in [(ax[0, 0], "density"), (ax[0, 1], "mean_vx")] + [
                (ax[(k + 2) // 3, (k + 2) % 3], f"moment_{key}") for k, key in enumerate(analysis.MOMENTS)]:
            line, = a.plot(yd, p[name].values, label=f"run {r}")
            if sem is not None:
                _band(a, yd, p[name].values, sem[name].values, line.get_color())
    ax[0, 1].plot(yd, next(iter(sel.values())).profiles["fluid_U"].values, "k--", lw=0.8, label="fluid $U$")


def fig_profiles(plt, turb, figures, made):
    """Profiles across the channel, one figure per regime (figs. 4-6, 9-11, 14-16)."""
    out = {}
    for reg in REGIMES:
        sel = analysis.in_regime(turb, reg)
        if not sel:
            continue
        fig, ax = _fig(plt, 2, 3)
        _profiles_axes(ax, sel)
        ax[0, 0].set_ylabel(r"$n / \bar n$")
        ax[0, 1].set_ylabel(r"$\langle v_x\rangle$ ($u_*$)")
        for k, key in enumerate(analysis.MOMENTS):
            ax[(k + 2) // 3, (k + 2) % 3].set_ylabel(LABEL[key])
        for a in ax.flat:
            a.set_xlabel(Y_DELTA)
        ax[0, 0].legend()
        ax[0, 1].legend()
        fig.suptitle(f"Profiles, regime {reg} ({REGIME_TEXT[reg]}); bands: $\\pm$1 s.e. over members")
        out[reg] = _save(fig, figures, f"profiles_{reg}.png", made)
    return out


def _core_points(ax, sel, reg, tau_f):
    x = np.array([c.config.tau_v / tau_f for c in sel])
    est = [analysis.collisionless_core(c) for c in sel]
    for k, key in enumerate(analysis.MOMENTS):
        a = ax.flat[k]
        y = np.array([c.core(key) for c in sel])
        e = np.array([c.core_sem(key) for c in sel])
        a.errorbar(x, y, yerr=np.where(np.isfinite(e), e, 0.0), fmt=_MARKERS[reg], label=f"ffs, regime {reg}")
        for c, xv, yv in zip(sel, x, y):
            a.annotate(str(c.run), (xv, yv), fontsize=5, xytext=(2, 2), textcoords="offset points")
        i, j = "xyz".index(key[0]), "xyz".index(key[1])
        a.plot(x, [m[i, j] for m in est], _MARKERS[reg], mfc="none", color="gray", ms=5,
               label=r"collisionless $\tau_v D$ + shear" if reg == "a" else None)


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
        ax.flat[k].set_xlabel(TAU_RATIO)
        ax.flat[k].set_ylabel(LABEL[key])
    ax.flat[0].legend()
    ax.flat[3].legend()
    fig.suptitle(r"Core ($y/\delta \in [0.8, 1.2]$) second moments; bars: $\pm$1 s.e.")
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
        for k, name in enumerate("xyz"):
            _data_ylim(ax[0, k])
            ax[0, k].set_xlabel(f"$v'_{name}$ ($u_*$)")
            ax[0, k].set_ylabel(f"$f(v'_{name})$ ($1/u_*$), core")
        ax[0, 0].legend(title="dotted: Gaussian")
        fig.suptitle(f"Core velocity distributions, regime {reg} ({REGIME_TEXT[reg]})")
        out[reg] = _save(fig, figures, f"distributions_{reg}.png", made)
    return out


def fig_f(plt, F, turb, figures, made):
    """F of eq. (4.1) against tau_v / tau_f, regimes a and c (figs. 19-20): points labelled by
    run (not joined), on [0, 1] widened to hold every point (:func:`_f_limits`), beside the bands
    of F that section 4 quotes."""
    if not F:
        return None
    tau_f = analysis.tau_f()
    fig, ax = _fig(plt, 1, 2)
    for k, reg in enumerate(("a", "c")):
        a = ax[0, k]
        lo, hi = F_BANDS[reg]
        a.axhspan(lo, hi, color="0.85", lw=0, label=f"paper: {lo:g}-{hi:g}")
        runs = [r for r in F if r in REGIMES[reg]]
        x = [turb[r].config.tau_v / tau_f for r in runs]
        for i, (comp, m) in enumerate(zip("xyz", ("o", "D", "s"))):
            a.plot(x, [F[r][i] for r in runs], m, ls="none", label=f"$F_{comp}$")
        for r, xv in zip(runs, x):
            top = np.nanmax(np.asarray(F[r], dtype=float)) if np.any(np.isfinite(F[r])) else 0.0
            a.annotate(f"run {r}", (xv, top), fontsize=5, xytext=(3, -7), textcoords="offset points")
        a.set_ylim(*_f_limits([F[r] for r in runs]))
        a.set_xlabel(TAU_RATIO)
        a.set_ylabel("$F$ (eq. 4.1)")
        a.set_title(f"regime {reg} (fig. {19 if reg == 'a' else 20})")
        a.legend()
    return _save(fig, figures, "f_factor.png", made)


def _f_limits(values):
    """[0, 1] (F of eq. 4.1 lies there when turbulence only adds to the moments), widened by 5 %
    of the span to hold every finite value: no point is left off the axis."""
    v = np.asarray([x for row in values for x in row], dtype=float)
    v = v[np.isfinite(v)]
    lo, hi = min(0.0, float(v.min())) if v.size else 0.0, max(1.0, float(v.max())) if v.size else 1.0
    pad = 0.05 * (hi - lo)
    return (lo - pad if lo < 0.0 else 0.0), (hi + pad if hi > 1.0 else 1.0)


def fig21(plt, dxx0, figures, made):
    """T_xx / (tau_v D_yy) of the D_xx = 0 runs against St_gamma^2 with the fig. 22 law (fig. 21)."""
    if not dxx0:
        return None
    St, y = analysis.fig21_points(dxx0)
    St2 = St ** 2
    fig, ax = _fig(plt, 1, 1)
    ax[0, 0].plot(St2, y, "o", label="ffs, $D_{xx} = 0$")
    s = np.linspace(0.0, max(1.0, float(np.nanmax(St2)) * 1.1), 50)
    ax[0, 0].plot(s, analysis.fig21_law(np.sqrt(s)), "k--", lw=0.8,
                  label=r"$14 + 0.12\,St_\gamma^2$ (fig. 22 law, $D_{xx} = 0$)")
    ax[0, 0].plot(s, 0.5 * s, "k:", lw=0.8, label=r"$St_\gamma^2 / 2$ (collisionless, homogeneous)")
    for r, xv, yv in zip(dxx0, St2, y):
        ax[0, 0].annotate(f"run {r}", (xv, yv), fontsize=5, xytext=(2, 2), textcoords="offset points")
    ax[0, 0].set_xlabel(r"$St_\gamma^2$")
    ax[0, 0].set_ylabel(r"$T_{xx} / (\tau_v D_{yy})$")
    ax[0, 0].legend()
    return _save(fig, figures, "fig21_dxx0.png", made)


def fig22(plt, turb, figures, made):
    """Measured core T_xx of regimes a and b (bars: one standard error; points labelled by run)
    against the fig. 22 law, with the printed T_xx of Table 3 at the same law."""
    sel = {r: c for r, c in turb.items() if r in REGIMES["a"] + REGIMES["b"]}
    if not sel:
        return None
    law, meas = analysis.fig22_points(sel)
    sem = [c.core_sem("xx") for c in sel.values()]
    fig, ax = _fig(plt, 1, 1)
    a = ax[0, 0]
    a.errorbar(law, meas, yerr=np.where(np.isfinite(sem), sem, 0.0), fmt="o", label="ffs (core)")
    printed = analysis.printed_core()[0][1]
    rows = [r for r in sel if r <= len(printed)]
    a.plot([law[list(sel).index(r)] for r in rows], [printed[r - 1] for r in rows], "kx", label="paper (Table 3)")
    for r, xv, yv in zip(sel, law, meas):
        a.annotate(f"run {r}", (xv, yv), fontsize=5, xytext=(2, 2), textcoords="offset points")
    lim = [0.0, 1.1 * float(np.nanmax(np.array(list(law) + list(meas) + [1.0], dtype=float)))]
    a.plot(lim, lim, "k--", lw=0.8, label="measured = law")
    a.set_xlabel(r"$\tau_v D_{xx} + \tau_v D_{yy}(14 + 0.12\,St_\gamma^2)$ ($u_*^2$)")
    a.set_ylabel(r"$T_{xx}$, core ($u_*^2$)")
    a.set_title("fig. 22 law")
    a.legend()
    return _save(fig, figures, "fig22_law.png", made)


def fig23(plt, turb, s5, figures, made):
    """Measured <v_r^2> against eq. (5.16) with and without the forced part (fig. 23)."""
    if not s5:
        return None
    tau_f = analysis.tau_f()
    fig, ax = _fig(plt, 1, 1)
    x = [turb[r].config.tau_v / tau_f for r in s5]
    ax[0, 0].errorbar(x, [v["measured"] for v in s5.values()],
                      yerr=[v["measured_sem"] if np.isfinite(v["measured_sem"]) else 0 for v in s5.values()],
                      fmt="o", label=r"ffs $\langle v_y^2 + v_z^2\rangle$ (core)")
    ax[0, 0].plot(x, [v["predicted"] for v in s5.values()], "s", mfc="none",
                  label=r"eq. (5.16) + $\tau_v (D_{yy} + D_{zz})$")
    ax[0, 0].plot(x, [v["collisional"] for v in s5.values()], "^", mfc="none", label="eq. (5.16) alone")
    for r, xv, v in zip(s5, x, s5.values()):
        ax[0, 0].annotate(f"run {r}", (xv, v["measured"]), fontsize=5, xytext=(2, 2), textcoords="offset points")
    ax[0, 0].set_xlabel(TAU_RATIO)
    ax[0, 0].set_ylabel(r"$\langle v_r^2\rangle$ ($u_*^2$)")
    ax[0, 0].legend()
    return _save(fig, figures, "fig23_radial_mean_square.png", made)


def fig24(plt, turb, s5, figures, made):
    """f(v_r) of runs 1 and 7 (or the first two) against eq. (5.16) and a 2-D Gaussian (fig. 24),
    in v_r / sqrt(T_xx) as ``ffs theory`` draws it (f scaled by T_xx, so that
    2 pi int u f du = 1 still holds); the legend sits away from small v_r."""
    if not s5:
        return None
    fig, ax = _fig(plt, 1, 1, width=PAGE / 2, aspect=0.8)
    a = ax[0, 0]
    for r in [r for r in (1, 7) if r in s5] or list(s5)[:2]:
        e = s5[r]
        v, f, model, gauss = analysis.radial_curves(turb[r], e)
        T = e["T_xx"]
        u = np.asarray(v) / np.sqrt(T)
        line, = a.semilogy(u, np.asarray(f) * T, label=f"ffs run {r}")
        a.semilogy(u, np.asarray(model) * T, "-.", color=line.get_color(), lw=0.8,
                   label=rf"eq. (5.16), $\epsilon = {e['eps']:.3f}$")
        a.semilogy(u, np.asarray(gauss) * T, ":", color=line.get_color(), lw=0.8,
                   label=r"2-D Gaussian, same $\langle v_r^2\rangle$")
    _data_ylim(a)
    a.set_xlabel(r"$v_r / \sqrt{T_{xx}}$")
    a.set_ylabel(r"$T_{xx} f(v_r)$  ($2\pi\int v_r f\,dv_r = 1$)")
    a.legend(loc="upper right")
    return _save(fig, figures, "fig24_radial_pdf.png", made)


#: A snapshot is cut along x into strips (at most SNAPSHOT_STRIPS) of about this length / ly.
SNAPSHOT_ASPECT, SNAPSHOT_STRIPS = 5.0, 6
LENGTH = r"($\nu/u_*$)"


def fig_snapshot(plt, snap, path, made=None, slab=None):
    """The particles of a thin slab about z = lz/2 (:meth:`ffs.analysis.Snapshot.slab`) in the
    x-y plane, drawn at their diameter and coloured by v_x on a scale symmetric about 0 that
    holds every particle's v_x; a long box is cut along x into strips of equal aspect; the
    walls drawn when there are walls. Writes ``path`` (PNG) and returns it."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.collections import EllipseCollection
    from matplotlib.colors import Normalize

    mask, z0, width = snap.slab(slab)
    lx, ly, _ = snap.box
    d = snap.diameter
    strips = int(min(SNAPSHOT_STRIPS, max(1, np.ceil(lx / (SNAPSHOT_ASPECT * ly)))))
    seg = lx / strips
    w = PAGE if seg > 2.0 * ly else COLUMN
    # equal aspect: each strip as high as its width (less labels and colour bar) times ly / seg
    fig, axes = plt.subplots(strips, 1, figsize=(w, strips * (w - 0.9) * ly / seg + 0.1 * strips + 0.8),
                             squeeze=False)
    x, y, vx = snap.pos[mask, 0], snap.pos[mask, 1], snap.vel[mask, 0]
    top = float(np.max(np.abs(vx))) if vx.size else 0.0
    norm, cmap = Normalize(-(top or 1.0), top or 1.0), plt.get_cmap("RdBu_r")
    for k, ax in enumerate(axes[:, 0]):
        lo, hi = k * seg, (k + 1) * seg
        sel = (x >= lo - d) & (x <= hi + d)   # a sphere across a strip's edge shows in both
        circles = EllipseCollection(d, d, 0.0, units="xy", offsets=np.column_stack([x[sel], y[sel]]),
                                    offset_transform=ax.transData, cmap=cmap, norm=norm, lw=0.2, edgecolor="0.2")
        circles.set_array(vx[sel])
        ax.add_collection(circles)
        ax.set_xlim(lo, hi)
        ax.set_ylim(0.0, ly)
        ax.set_aspect("equal")
        if snap.y_boundary == "walls":
            for yw in (0.0, ly):
                ax.axhline(yw, color="k", lw=1.5)
        ax.set_ylabel(f"$y$ {LENGTH}")
    axes[-1, 0].set_xlabel(f"$x$ {LENGTH}")
    fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=axes[:, 0], label="$v_x$ ($u_*$)",
                 fraction=0.05 if strips > 1 else 0.08, pad=0.01)
    fig.suptitle(f"{snap.source}, step {snap.step}\n{int(mask.sum())} of {len(snap.pos)} particles, slab "
                 f"$|z - {z0:.4g}| \\leq {width / 2:.3g}$ ({width / d:.3g} $d$); walls: black lines"
                 if snap.y_boundary == "walls" else f"{snap.source}, step {snap.step}\n{int(mask.sum())} of "
                 f"{len(snap.pos)} particles, slab $|z - {z0:.4g}| \\leq {width / 2:.3g}$ ({width / d:.3g} $d$); "
                 f"{snap.y_boundary} in y")
    fig.savefig(path, format="png")
    if made is not None:
        made.append(path)
    return path


def snapshot_figure(source, out, frame=None, slab=None):
    """``ffs snapshot``: :func:`fig_snapshot` of a result file's final state or a trajectory's
    frame (:func:`ffs.analysis.snapshot`) in the package style, written atomically to ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ffs.particles.files import atomic_write

    out = os.fspath(out)
    if not out.lower().endswith(".png"):
        raise ValueError(f"--out: a PNG file name (.png), got {out!r}")
    if not os.path.isdir(os.path.dirname(os.path.abspath(out))):
        raise ValueError(f"--out: the folder of {out!r} does not exist")
    snap = analysis.snapshot(source, frame)
    with plt.style.context(STYLE):
        try:
            atomic_write(out, lambda tmp: fig_snapshot(plt, snap, tmp, slab=slab))
        finally:
            plt.close("all")
    return out
