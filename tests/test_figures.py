"""Every figure of ffs report, rendered from a tiny sweep and checked through matplotlib's
objects: math-text labels with units, error bands from the ensembles, the paper's printed
points and quoted bands, points labelled by run, the journal sizes of the package style."""
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from ffs import analysis, figures as figs, sweep, theory  # noqa: E402


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    out = tmp_path_factory.mktemp("figs")
    tiny = dict(progress=False, n=40, warmup=20.0, sample=30.0)
    paths = sweep.run_sweep(["table1:1"], out / "runs", ensembles=2, **tiny)      # two members: bands
    paths += sweep.run_sweep(["table1:1:laminar", "table1:1:dxx0", "table1:7"], out / "runs", **tiny)
    cases = analysis.load_cases(paths)
    turb, lam = analysis.by_variant(cases, "turbulent"), analysis.by_variant(cases, "laminar")
    dxx0 = analysis.by_variant(cases, "dxx0")
    F, s5 = analysis.f_factors(turb, lam), analysis.section5_rows(turb)
    style = plt.style.context([figs.STYLE, {"savefig.dpi": 50}])   # the objects are checked, not the pixels
    style.__enter__()
    made, result = [], {}
    calls = {"profiles": lambda: figs.fig_profiles(plt, turb, out, made),
             "core": lambda: figs.fig_core(plt, turb, out, made),
             "distributions": lambda: figs.fig_distributions(plt, turb, out, made),
             "f": lambda: figs.fig_f(plt, F, turb, out, made),
             "fig21": lambda: figs.fig21(plt, dxx0, out, made),
             "fig22": lambda: figs.fig22(plt, turb, out, made),
             "fig23": lambda: figs.fig23(plt, turb, s5, out, made),
             "fig24": lambda: figs.fig24(plt, turb, s5, out, made)}
    for name, call in calls.items():
        before = set(plt.get_fignums())
        assert call() is not None, name
        result[name] = [plt.figure(n) for n in sorted(set(plt.get_fignums()) - before)]
    yield result, turb, F, s5
    plt.close("all")
    style.__exit__(None, None, None)


def _labels(fig):
    return [t for a in fig.axes for t in (a.get_xlabel(), a.get_ylabel()) if t]


def test_every_label_is_math_text_with_units(drawn):
    figures = drawn[0]
    for name, fs in figures.items():
        for fig in fs:
            labels = _labels(fig)
            assert labels and all("$" in t for t in labels), (name, labels)
            for t in labels:   # no ASCII spelling left
                assert not re.search(r"<v|(?<!\\)tau_|(?<!\\)St_gamma|delta", t.replace("\\delta", "")), (name, t)
    core = figures["core"][0].axes[0]
    assert core.get_ylabel().endswith("($u_*^2$)") and core.get_xlabel() == figs.TAU_RATIO


def test_style_sizes_a_column_and_a_page(drawn):
    figures = drawn[0]
    assert matplotlib.rc_params_from_file(figs.STYLE, use_default_template=False)["savefig.dpi"] == 300
    w, _ = figures["fig21"][0].get_size_inches()
    assert w == pytest.approx(figs.COLUMN)
    assert figures["core"][0].get_size_inches()[0] == pytest.approx(figs.PAGE)
    w24 = figures["fig24"][0].get_size_inches()[0]
    assert w24 * 300 > 1000                                  # 1050 px wide at the style's 300 dpi


def test_profiles_have_ensemble_bands(drawn):
    """Two members per case: a band of +- one standard error, as wide as the members' spread."""
    figures, turb = drawn[0], drawn[1]
    ax = figures["profiles"][0].axes[2]                       # moment_xx of regime a
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert bands
    c = turb[1]
    p, sem = c.profiles["moment_xx"].values, c.profiles_sem["moment_xx"].values
    a, b = (r.profiles["moment_xx"].values for r in c.results)
    np.testing.assert_allclose(sem, np.abs(a - b) / 2, rtol=1e-12, equal_nan=True)   # std/sqrt(2) of two
    verts = np.concatenate([path.vertices for path in bands[0].get_paths()])
    ok = np.isfinite(p + sem)
    assert verts[:, 1].max() == pytest.approx(np.max((p + sem)[ok]), rel=1e-12)


def test_paper_points_bands_and_run_labels(drawn):
    figures, turb, F, s5 = drawn
    core = figures["core"][0].axes[0]
    t3 = theory.load_table("table3")
    paper = [ln for ln in core.get_lines() if ln.get_label() == "paper (Table 3)"][0]
    np.testing.assert_array_equal(paper.get_ydata(), t3["T_xx"])
    f_ax = figures["f"][0].axes[0]
    lo, hi = figs.F_BANDS["a"]
    band = [p for p in f_ax.patches if p.get_label() == "paper: 0.3-0.8"][0]
    ys = band.get_path().transformed(band.get_patch_transform()).vertices[:, 1] if hasattr(band, "get_patch_transform") \
        else band.get_xy()[:, 1]
    assert min(ys) == pytest.approx(lo) and max(ys) == pytest.approx(hi)
    lo_f, hi_f = f_ax.get_ylim()
    values = [v for r in F if r <= 5 for v in F[r] if np.isfinite(v)]
    assert lo_f <= min([0.0] + values) and hi_f >= max([1.0] + values)    # [0, 1], widened to every point
    assert all(ln.get_linestyle() == "None" for ln in f_ax.get_lines())   # points, not a trend line
    assert {t.get_text() for t in f_ax.texts} == {f"run {r}" for r in F if r <= 5}
    law_ax = figures["fig22"][0].axes[0]
    assert "fig. 22" not in law_ax.get_xlabel() and {t.get_text() for t in law_ax.texts} >= {"run 1", "run 7"}
    assert any(ln.get_label() == "paper (Table 3)" for ln in law_ax.get_lines())


def test_fig24_uses_the_scaled_radial_velocity(drawn):
    figures, turb, _, s5 = drawn
    ax = figures["fig24"][0].axes[0]
    assert ax.get_xlabel() == r"$v_r / \sqrt{T_{xx}}$"
    r = next(iter(s5))
    line = ax.get_lines()[0]
    v, f, _, _ = analysis.radial_curves(turb[r], s5[r])
    T = s5[r]["T_xx"]
    np.testing.assert_allclose(line.get_xdata(), np.asarray(v) / np.sqrt(T), rtol=1e-13)
    u, g = line.get_xdata(), np.asarray(line.get_ydata(), dtype=float)
    ok = np.isfinite(g)
    # the scaled density keeps the normalisation of eq. (5.17) over the histogram's range
    assert 2 * np.pi * np.trapezoid((u * g)[ok], u[ok]) == pytest.approx(
        2 * np.pi * np.trapezoid((np.asarray(v) * np.asarray(f))[ok], np.asarray(v)[ok]), rel=1e-12)
    assert ax.get_legend()._loc == 1                          # upper right, away from small v_r


def test_no_figure_leaves_a_point_off_its_axes(drawn):
    """Every data point (a marker, or a solid data line) of every figure lies inside its axes'
    limits; theory curves (dashed, dotted) may leave a log axis."""
    for name, fs in drawn[0].items():
        for fig in fs:
            for ax in fig.axes:
                (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
                for ln in ax.get_lines():
                    if ln.get_marker() in ("None", "", None) and ln.get_linestyle() != "-":
                        continue
                    x, y = (np.asarray(a, dtype=float) for a in ln.get_data())
                    ok = np.isfinite(x) & np.isfinite(y)
                    assert np.all((x[ok] >= x0) & (x[ok] <= x1) & (y[ok] >= y0) & (y[ok] <= y1)), (name, ln.get_label())


def test_f_factor_axis_holds_a_point_above_one(drawn, tmp_path):
    """F_x = 1.85 (as run 5 gave) and a negative F_z are drawn inside a widened axis."""
    turb = drawn[1]
    F = {1: (1.85, 0.5, -0.1)}
    with plt.style.context([figs.STYLE, {"savefig.dpi": 50}]):
        figs.fig_f(plt, F, turb, str(tmp_path), [])
        ax = plt.gcf().axes[0]
        lo, hi = ax.get_ylim()
        assert lo < -0.1 and hi > 1.85 and hi < 2.0
        pts = [y for ln in ax.get_lines() for y in ln.get_ydata()]
        assert sorted(pts) == [-0.1, 0.5, 1.85]
        assert [t.xy[1] for t in ax.texts] == [1.85]                   # the label at the point itself
        plt.close(plt.gcf())
