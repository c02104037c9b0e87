"""Numbers from saved results and from theory: what ``ffs report`` draws and tabulates.

Reads the result files of a sweep (:mod:`ffs.sweep`) into :class:`CaseData`, one per case
(the ``case`` stored in each file's metadata; members of a case are averaged), and computes
from them, with every estimate taken from :mod:`ffs.theory`:

- the collisionless homogeneous core moments :func:`theory.shear_temperature` at the
  measured particle shear rate (figs. 7, 12, 17);
- F of eq. (4.1) from paired runs with and without turbulence (:func:`theory.f_factor`);
- T_xx / (tau_v D_yy) of the D_xx = 0 runs and the fig. 22 law
  (:func:`theory.fig22_streamwise_temperature`);
- <v_r^2> and f(v_r) of section 5 (:func:`theory.collision_parameter`,
  :func:`theory.radial_mean_square_forced`, :func:`theory.radial_pdf`);
- the rows of Tables 1-4 beside the printed ones (:func:`theory.streamwise_sources`,
  :func:`theory.crossstream_sources`, :func:`theory.load_table`), and conservation checks.

Plain numbers only: :mod:`ffs.figures` draws them and :mod:`ffs.report` writes the markdown.
tau_v D_ij are the flow's values at the channel centre (y = delta); tau_f is the model's
centre streamwise integral time (particles.couette.DEFAULT_MODEL.tau_f, 54). Wall units.
"""
from __future__ import annotations

import glob
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ffs import particles, theory
from ffs.flow.couette import DEFAULT_MODEL
from ffs.particles.errors import field_location

from .cases import REGIMES, modified_fields, parse_case

__all__ = ["MOMENTS", "CaseData", "MixedEnsembleError", "load_cases", "by_variant", "in_regime", "tau_f", "printed_core",
           "collisionless_core", "f_factors",
           "fig21_law", "fig21_points", "fig22_points", "section5_rows", "gaussian_1d", "radial_curves",
           "runs_rows", "collision_rows", "table2_rows", "table3_rows", "table4_rows", "check_rows",
           "difference_ranges", "modified_cases", "not_equilibrated", "ENSEMBLE_FORMAT", "Snapshot", "snapshot",
           "snapshot_of", "SNAPSHOT_PARTICLES"]

MOMENTS = ("xx", "yy", "zz", "xy")


def tau_f():
    """The flow model's centre streamwise integral time tau_f (the abscissa tau_v / tau_f)."""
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
        return particles.EnsembleResult(self.results).profiles_mean

    @property
    def profiles_sem(self):
        """Standard errors of the profiles over the members (None for one member)."""
        if len(self.results) == 1:
            return None
        return particles.EnsembleResult(self.results).profiles_sem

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


def _case_data(case, results):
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
    return CaseData(case, results, run, variant, mean, sem)


#: The format of an ensemble's mean file (``ffs run --ensembles K``): its members are read instead.
ENSEMBLE_FORMAT = "ffs.EnsembleResult/1"


def _read_result(path):
    """The SimulationResult in ``path``; None for an ensemble's mean file; ValueError with one
    line for anything else (not netCDF, truncated, another format)."""
    try:
        return particles.SimulationResult.from_netcdf(path)
    except ValueError as err:
        if ENSEMBLE_FORMAT in str(err):
            return None
        if os.path.basename(os.fspath(path)) in str(err):  # the message names the file already
            raise
        raise ValueError(f"{os.fspath(path)}: {err}") from None
    except (OSError, KeyError) as err:
        first = (str(err).strip().splitlines() or [type(err).__name__])[0]
        raise ValueError(f"{os.fspath(path)} is not a readable ffs result file (truncated, or not netCDF: "
                         f"{first})") from None


class MixedEnsembleError(ValueError):
    """Members of one case that were run differently (configuration, ffs version or metadata version)."""


def _identity(res):
    """What members of one case share: the configuration but its seed (and checkpoint_every,
    which changes no result), the flow's tables, the ffs version and the metadata version."""
    cfg = res.config.replace(seed=0, checkpoint_every=None)
    ident = {field_location(k): v for k, v in cfg.to_dict().items()}
    ident["the flow tables"] = tuple(np.asarray(t).tobytes() for t in cfg.flow.tables())
    ident["ffs_version"] = res.metadata.get("ffs_version")
    ident["metadata_version"] = res.metadata.get("metadata_version")
    return ident


def _first_difference(a, b):
    return next((k for k in a if a[k] != b.get(k)), None)


def _split_mixed(case, members, allow_mixed):
    """The members of ``case`` ([(path, result)]) in groups run alike; without ``allow_mixed``
    a MixedEnsembleError names two files run differently and the first key where they differ."""
    groups = []
    for path, res in members:
        ident = _identity(res)
        for group in groups:
            key = _first_difference(group[0], ident)
            if key is None:
                group[1].append((path, res))
                break
            if not allow_mixed:
                shown = "" if key == "the flow tables" else f" ({group[0][key]!r} and {ident[key]!r})"
                raise MixedEnsembleError(
                    f"case {case}: {group[1][0][0]} and {path} were run differently, first in {key}{shown}; "
                    "their members cannot be averaged (ffs report --allow-mixed reports them apart)")
        else:
            groups.append((ident, [(path, res)]))
    return [g[1] for g in groups]


def load_cases(paths, allow_mixed=False):
    """Read result files (a folder, a glob, or a list of paths) into {case: CaseData}; the
    ensemble mean files of ``ffs run --ensembles`` are skipped (their members are averaged).

    Members of a case must have been run alike: the same configuration but the seed, ffs
    version and metadata version; else a :class:`MixedEnsembleError` (a ValueError) names two
    of the files and the first difference, or with ``allow_mixed`` each set of members run
    alike is a case of its own, the second and later named ``CASE (2)``, ... (and compared
    with no Table-1 run)."""
    if isinstance(paths, (str, os.PathLike)):
        p = os.fspath(paths)
        paths = sorted(glob.glob(os.path.join(p, "*.nc"))) if os.path.isdir(p) else sorted(glob.glob(p))
        paths = [q for q in paths if not q.endswith("_ensemble.nc")]  # aggregates of ffs run, not runs
    paths = list(paths)
    if not paths:
        raise ValueError("no result files (*.nc) to report on")
    groups = {}
    for path in paths:
        res = _read_result(path)
        if res is None:
            continue
        case = res.metadata.get("case") or os.path.splitext(os.path.basename(path))[0]
        groups.setdefault(case, []).append((os.fspath(path), res))
    if not groups:
        raise ValueError("no simulation result files to report on (only ensemble means)")
    out = {}
    for case, members in groups.items():
        for k, part in enumerate(_split_mixed(case, members, allow_mixed)):
            name = case if k == 0 else f"{case} ({k + 1})"
            out[name] = _case_data(name, [res for _, res in part])
    return out


def modified_cases(cases):
    """{case: [(field, value, Table-1 value, physical)]} of the Table-1 cases run with changed
    fields (:func:`ffs.cases.modified_fields`); cases run as in section 4 are left out."""
    out = {}
    for name, c in cases.items():
        diff = modified_fields(name, c.config)
        if diff:
            out[name] = diff
    return out


def not_equilibrated(cases):
    """{case: [(seed, max |z|, observable)]} of the members whose equilibration test failed."""
    out = {}
    for name, c in cases.items():
        bad = [(r.config.seed, r.summary()["equilibration"]["max_abs_z"], r.summary()["equilibration"]["worst"])
               for r in c.results if r.summary().get("equilibrated") is False]
        if bad:
            out[name] = bad
    return out


def by_variant(cases, variant, runs=None):
    """{run: CaseData} of the Table-1 cases of one variant (optionally only ``runs``), by run."""
    out = {c.run: c for c in cases.values() if c.run is not None and c.variant == variant}
    if runs is not None:
        out = {r: c for r, c in out.items() if r in runs}
    return dict(sorted(out.items()))


def in_regime(cases, regime):
    """{run: CaseData} of ``cases`` (by run) whose run is in a regime of Table 1."""
    return {r: c for r, c in cases.items() if r in REGIMES[regime]}


def printed_core():
    """The printed core moments against tau_v / tau_f: (x, T_xx) of Table 3 and (x, T_xy) of Table 4."""
    t3, t4 = theory.load_table("table3"), theory.load_table("table4")
    return (t3["tau_v"] / tau_f(), t3["T_xx"]), (t4["tau_v"] / tau_f(), t4["T_xy"])


def collisionless_core(c):
    """The collisionless homogeneous estimate of the core moments (3x3): theory.shear_temperature
    with the centre tau_v D and the measured particle shear rate (0 when none is measured)."""
    tau_v = c.config.tau_v
    return theory.shear_temperature(tau_v, c.centre_tau_D() / tau_v,
                                    c.shear_rate if np.isfinite(c.shear_rate) else 0.0)


def f_factors(turb, lam):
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


def fig21_law(St_gamma):
    """T_xx / (tau_v D_yy) of the fig. 22 law with D_xx = 0: 14 + 0.12 St_gamma^2 (fig. 21);
    NaN where St_gamma is not finite (no shear rate measured)."""
    St = np.asarray(St_gamma, dtype=float)
    ok = np.isfinite(St)
    return np.where(ok, theory.fig22_streamwise_temperature(0.0, 1.0, np.where(ok, St, 0.0)), np.nan)


def fig21_points(dxx0):
    """(St_gamma, T_xx / (tau_v D_yy)) arrays of the D_xx = 0 runs, in the order of ``dxx0``."""
    St = np.array([c.St_gamma for c in dxx0.values()])
    ratio = np.array([c.core("xx") / c.centre_tau_D()[1, 1] for c in dxx0.values()])
    return St, ratio


def fig22_points(sel):
    """(law, measured) lists of core T_xx: the fig. 22 law at each run's St_gamma, and ours."""
    law = []
    for c in sel.values():
        tD = c.centre_tau_D()
        law.append(float(theory.fig22_streamwise_temperature(tD[0, 0], tD[1, 1], c.St_gamma))
                   if np.isfinite(c.St_gamma) else math.nan)
    return law, [c.core("xx") for c in sel.values()]


def _section5_row(c):
    """Measured and predicted <v_r^2> of one run (fig. 23): eps from eq. (5.15) with the measured T_xx."""
    T_xx = c.core("xx")
    tD = c.centre_tau_D()
    eps = float(theory.collision_parameter(c.config.tau_v, c.number_density, c.config.diameter, T_xx))
    return {"T_xx": T_xx, "eps": eps, "collisional": float(theory.radial_mean_square(T_xx, eps)),
            "turbulent": tD[1, 1] + tD[2, 2],
            "predicted": float(theory.radial_mean_square_forced(T_xx, eps, tD[1, 1], tD[2, 2])),
            "measured": c.core("yy") + c.core("zz"),
            "measured_sem": math.hypot(c.core_sem("yy"), c.core_sem("zz"))}


def section5_rows(turb):
    """{run: row} of section 5 for the runs of regimes a and b with a positive core T_xx."""
    sel = {r: c for r, c in turb.items() if r in REGIMES["a"] + REGIMES["b"] and c.core("xx") > 0}
    return {r: _section5_row(c) for r, c in sel.items()}


def gaussian_1d(v, var):
    """The Gaussian of eq. (2.7) in one dimension with variance ``var``, at the speeds ``v``."""
    return theory.gaussian_pdf(np.asarray(v, dtype=float)[:, None], np.array([[var]]))


def radial_curves(c, row):
    """(v_r, measured f, eq. (5.16), 2-D Gaussian of the measured <v_r^2>) of one run (fig. 24)."""
    h = c.histograms
    v = h["vr"].values
    f = h["pdf_vr_2d"].values
    return (v, np.where(f > 0, f, np.nan), theory.radial_pdf(v, row["T_xx"], row["eps"]),
            theory.radial_gaussian_pdf(v, row["measured"]))


def runs_rows(cases):
    """Per case: (case, config, members, total wall seconds, particle-steps/s of the first member)."""
    rows = []
    for c in sorted(cases.values(), key=lambda c: (c.run or 99, c.variant or "", c.case)):
        rows.append((c.case, c.config, len(c.results), sum(r.summary()["wall_seconds"] for r in c.results),
                     c.results[0].summary().get("particle_steps_per_second")))
    return rows


def collision_rows(turb):
    """Per run: (run, (printed, ours) tau_c,pp, (printed, ours) tau_c,pw, tau_v) beside Table 1."""
    t1 = theory.load_table("table1")
    rows = []
    for r, c in turb.items():
        i = r - 1
        ct = c.summary.get("collision_times", {})
        rows.append((r, (t1["tau_c_pp"][i], ct.get("particle_particle", math.nan)),
                     (t1["tau_c_pw"][i], ct.get("particle_wall", math.nan)), t1["tau_v"][i]))
    return rows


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


def table2_rows(turb):
    """Per run 1-5: (run, [(printed, ours) of the seven columns of Table 2], our core T_xx)."""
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
        pairs = [(t2["St_gamma"][i], c.St_gamma), (t2["tau_Dxx"][i], tD[0, 0]), (t2["tau_Dyy"][i], tD[1, 1])]
        pairs += [(t2[k][i], float(s[k])) for k in ("tau_Dyy_St_gamma_sq", "gamma_d_sq",
                                                    "phi_gamma_d_sq_St_gamma_cubed")]
        rows.append((r, pairs, c.core("xx")))
    return rows


def table3_rows(turb):
    """Per run 1-5 with T_xx > 0: (run, [(printed, ours) of Table 3's columns], T_yy, eps)."""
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
        pairs = [(t3["tau_Dyy"][i], tD[1, 1]), (t3["gamma_d_sq"][i], float(s["gamma_d_sq"])),
                 (t3["phi_gamma_d_sq_St_gamma"][i], float(s["phi_gamma_d_sq_St_gamma"])), (t3["T_xx"][i], T),
                 (t3["phi_sqrtTxx_tau_over_d_Txx"][i], float(s["phi_sqrtTxx_tau_over_d_Txx"]))]
        rows.append((r, pairs, c.core("yy"), float(s["eps"])))
    return rows


def table4_rows(turb):
    """Per run 10-16: (run, printed tau_v, [(printed, ours) of Table 4's four columns])."""
    t4 = theory.load_table("table4")
    rows = []
    for i in range(t4["tau_v"].size):
        r = 10 + i
        if r not in turb:
            continue
        c = turb[r]
        tD = c.centre_tau_D()
        tr = (c.core("xx") + c.core("yy") + c.core("zz")) / 3.0
        rows.append((r, t4["tau_v"][i], [(t4["T_trace_over_3"][i], tr),
                                        (t4["tau_D_trace_over_3"][i], float(np.trace(tD)) / 3.0),
                                        (t4["T_xy"][i], c.core("xy")), (t4["tau_Dxy"][i], tD[0, 1])]))
    return rows


def check_rows(cases):
    """Per case: (case, N, int concentration dy, abs <v'_x v'_y> at the first/last bins, its max)."""
    rows = []
    for c in sorted(cases.values(), key=lambda c: (c.run or 99, c.variant or "")):
        p = c.profiles
        width = np.diff(p["y_edge"].values)
        total = float(np.sum(p["concentration"].values * width))
        xy = p["moment_xy"].values
        fin = np.flatnonzero(np.isfinite(xy))
        wall = float(np.nanmax(np.abs(xy[[fin[0], fin[-1]]]))) if fin.size else math.nan
        rows.append((c.case, c.config.n_particles, total, wall, np.nanmax(np.abs(xy))))
    return rows


def _collision_ranges(turb):
    t1 = theory.load_table("table1")
    out = {}
    for reg, runs in REGIMES.items():
        sel = [r for r in turb if r in runs]
        times = [turb[r].summary.get("collision_times", {}) for r in sel]
        out[reg] = (sel, [_nan(t.get("particle_particle")) / t1["tau_c_pp"][r - 1] - 1 for r, t in zip(sel, times)],
                    [_nan(t.get("particle_wall")) / t1["tau_c_pw"][r - 1] - 1 for r, t in zip(sel, times)])
    return out


def difference_ranges(turb, F, dxx0, s5):
    """Relative differences (ours / reference - 1) behind the report's summary, by topic.

    Returns a dict: "collision_times" {regime: (runs, particle-particle, particle-wall)},
    "T_xx_1_5", "trace_10_16", "T_xy_10_16" (lists), "F" {regime: values},
    "dxx0" (against the law of fig. 21), "radial_mean_square" (against eq. 5.16 + forcing).
    """
    t3, t4 = theory.load_table("table3"), theory.load_table("table4")
    return {
        "collision_times": _collision_ranges(turb),
        "T_xx_1_5": [turb[r].core("xx") / t3["T_xx"][r - 1] - 1 for r in turb if r <= 5],
        "trace_10_16": [(turb[r].core("xx") + turb[r].core("yy") + turb[r].core("zz")) / 3
                        / t4["T_trace_over_3"][r - 10] - 1 for r in turb if r >= 10],
        "T_xy_10_16": [turb[r].core("xy") / t4["T_xy"][r - 10] - 1 for r in turb if r >= 10],
        "F": {reg: [v for r, v in F.items() if r in REGIMES[reg]] for reg in ("a", "c")},
        "dxx0": [c.core("xx") / c.centre_tau_D()[1, 1] / fig21_law(c.St_gamma) - 1 for c in dxx0.values()],
        "radial_mean_square": [v["measured"] / v["predicted"] - 1 for v in s5.values()],
    }


# ---------------------------------------------------------------------------- snapshots
#: Particles a snapshot's slab holds on average when its width is left to :meth:`Snapshot.slab`.
SNAPSHOT_PARTICLES = 600


@dataclass(frozen=True)
class Snapshot:
    """One state of the particles: ``pos`` in the engine's coordinates (origin at the corner
    of the box, y = 0 and ly the walls), ``vel``, the box, ``diameter``, ``y_boundary``, the
    step counter and where it came from."""
    pos: np.ndarray
    vel: np.ndarray
    box: tuple
    diameter: float
    y_boundary: str
    step: int
    source: str

    def slab(self, width=None):
        """(mask, z0, width) of the slab z0 +- width/2 about the spanwise centre z0 = lz/2;
        ``width`` (wall units) by default the larger of 2 d and the width that holds about
        SNAPSHOT_PARTICLES particles on average, at most lz."""
        lz, n = self.box[2], len(self.pos)
        if width is None:
            width = max(2.0 * self.diameter, lz * SNAPSHOT_PARTICLES / max(n, 1))
        if not width > 0:
            raise ValueError(f"--slab must be > 0, got {width!r}")
        width, z0 = min(float(width), lz), 0.5 * lz
        return np.abs(self.pos[:, 2] - z0) <= 0.5 * width, z0, width


def snapshot(path, frame=None):
    """The :class:`Snapshot` of a result file's final state (``.nc``; ``frame`` must be None) or
    of frame ``frame`` (default the last; negative from the end) of a GSD trajectory (``.gsd``)."""
    path = os.fspath(path)
    if path.endswith(".gsd"):
        from ffs.particles.run import trajectory

        if not os.path.isfile(path):
            raise ValueError(f"{path!r}: not a file")
        try:
            f, log = trajectory.read_frame(path, -1 if frame is None else frame)
        except (OSError, RuntimeError) as err:
            raise ValueError(f"{path!r} is not a readable GSD trajectory ({err})") from None
        pos = log.get("particles/ffs/position")
        if pos is None:   # another program's file: HOOMD's box-centred float32 positions
            pos = np.asarray(f.particles.position, dtype=float) + np.asarray(f.configuration.box[:3]) / 2.0
        vel = log.get("particles/ffs/velocity", f.particles.velocity)
        d = float(f.particles.diameter[0]) if f.particles.N else 1.0
        return Snapshot(np.asarray(pos, dtype=float), np.asarray(vel, dtype=float),
                        tuple(float(x) for x in f.configuration.box[:3]), d,
                        trajectory.log_text(log, "ffs/y_boundary") or "periodic", int(f.configuration.step),
                        f"{os.path.basename(path)}, frame {frame if frame is not None else 'last'}")
    if frame is not None:
        raise ValueError(f"--frame: {path!r} is a result file, whose one state is its final state "
                         "(frames are for .gsd trajectories)")
    res = _read_result(path)
    if res is None:
        raise ValueError(f"{path}: an ensemble mean file holds no particles; give a member's file")
    return snapshot_of(res, f"{os.path.basename(path)}, final state")


def snapshot_of(res, source):
    """The :class:`Snapshot` of a SimulationResult's final state; ``source`` says whose."""
    c, s = res.config, res.final_state
    return Snapshot(np.asarray(s.pos), np.asarray(s.vel), (c.lx, c.ly, c.lz), c.diameter, c.y_boundary,
                    int(s.step), source)
