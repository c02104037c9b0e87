"""Steady collisionless particle phase across the channel: eq. (2.1) in (y, v) with walls.

:func:`channel_solution` solves the steady collisionless equation

    v_y df/dy = d/dv_i [ (v_i - U_i(y)) f / tau_v ] + D_ij(y) d2f/dv_i dv_j,   lo <= y <= hi,

with specular walls f(v_y) = f(-v_y) at y = lo = d/2 and y = hi = ly - d/2, or periodic in y (with
the Lees-Edwards shift f(y + L, v_x) = f(y, v_x - dU) when U jumps by dU over the period), for the
moments of a marginal: "xy" (over v_z: n, U_p, T_xx, T_xy, T_yy), "yz" (over v_x: n, T_yy, T_zz,
T_yz), "y" (n, T_yy) or "xyz" (all). The v_x, v_z moments of f obey an exact triangular hierarchy
of (y, v_y) problems (:mod:`ffs.kinetic.channel_moments`), discretised by
:mod:`ffs.kinetic.channel_ops`; the mass is fixed by pinning one cell. :func:`solve_channel`
returns the profiles of :meth:`ChannelSolution.profiles`, binned as ``ffs.particles`` bins its
samples, with its CF attributes. ``pdf="full"`` adds f itself in v_x: the exact Hermite
hierarchy of :mod:`ffs.kinetic.channel_hermite`. docs/kinetic.md has the reductions, the method and its checks.
Wall units; index 0 = x, 1 = y, 2 = z.
"""
from __future__ import annotations

import time

import numpy as np

from ffs import theory
from ffs.theory.validation import symmetric_matrix

from . import channel_moments as hierarchy
from . import channel_hermite as hermite
from . import channel_ops as ops
from .channel_hermite import DEFAULT_VX_TERMS
from . import channel_collisions as fixed_point
from .channel_profiles import ChannelSolution
from .collisions import HardSpheres

__all__ = ["channel_solution", "solve_channel", "ChannelSolution", "DEFAULT_Y_CELLS", "DEFAULT_V_CELLS", "DEFAULT_VX_TERMS"]

DEFAULT_Y_CELLS = 300          #: finite-volume cells across the channel (graded)
DEFAULT_V_CELLS = 768          #: finite-volume cells in v_y (graded)
DEFAULT_EXTENT = 6.0           #: half-width of the v_y range in standard deviations sqrt(tau_v max D_yy)
DEFAULT_KAPPA = 1.0 / 3.0      #: upwind-biased reconstruction (third-order fluxes)
DEFAULT_Y_GRADING = 0.95       #: y cells 39 times finer at the walls than at the centre
DEFAULT_V_FINE = 0.3           #: finest v_y scale of the mixed map, in sqrt(tau_v min_y D_yy) (the narrowest local width)
DEFAULT_V_FRACTION = 0.5       #: share of the v_y cells in the logarithmic part of the mixed map
DEFAULT_V_SWITCH = 0.5         #: cell Peclet number above which the v_y drift flux is the upwind quadratic
_BOUNDARIES = ("walls", "periodic")
TAU_BOUNDS = (1e-6, 1e9)       #: tau_v range, as the simulator's (docs/configuration.md, Bounds)
MAX_BINS = 10 ** 5             #: profile bins: each is a pass over the y cells
MAX_CELLS = 10 ** 5            #: y or v_y cells; their product is bounded by MAX_UNKNOWNS
MAX_UNKNOWNS = 2 * 10 ** 7     #: y cells x v_y cells: the sparse LU of more does not fit in memory


def _flow_at(flow, y):
    try:
        U, D = flow.mean_velocity(y), flow.diffusion(y)
    except AttributeError:
        raise TypeError("flow must offer mean_velocity(y) and diffusion(y) (e.g. an ffs.particles.Flow)") from None
    try:
        U = np.asarray(U, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"flow: mean_velocity(y) (U) must return numbers, got {U!r:.80}") from None
    try:
        D = np.asarray(D, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"flow: diffusion(y) (the tensor D) must return numbers, got {D!r:.80}") from None
    if U.shape != y.shape or D.shape != y.shape + (3, 3):
        raise ValueError(f"flow: mean_velocity(y) must have shape {y.shape} and diffusion(y) (D) {y.shape + (3, 3)}, "
                         f"got {U.shape} and {D.shape}")
    if not (np.all(np.isfinite(U)) and np.all(np.isfinite(D))):
        raise ValueError("flow: U(y) and D(y) must be finite across the channel")
    bad = np.flatnonzero(_not_psd(D))
    if bad.size:
        i = bad[0]
        try:                                        # the check of solve_steady, with its message
            symmetric_matrix(D[i], "D", semidefinite=True, dims=(3,))
            reason = "D must be symmetric positive semi-definite"
        except ValueError as err:
            reason = str(err)
        raise ValueError(f"flow: D(y) at y = {y[i]:.6g}: {reason}")
    return U, D


def _not_psd(D):
    """(ny,) True where D (ny, 3, 3) is not symmetric positive semi-definite (the tolerance of
    :func:`ffs.theory.validation.symmetric_matrix`)."""
    scale = np.maximum(np.max(np.abs(D), axis=(1, 2)), np.finfo(float).tiny)
    asym = np.max(np.abs(D - np.swapaxes(D, 1, 2)), axis=(1, 2)) > 1e-12 * scale
    low = np.linalg.eigvalsh(0.5 * (D + np.swapaxes(D, 1, 2)))[:, 0] < -1e-12 * scale
    return asym | low


def _integer(x, name, low, high, reason):
    """An integer (NumPy's included, bool not) in [low, high]; ``reason`` says why the bound."""
    if isinstance(x, (bool, np.bool_)) or not isinstance(x, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {type(x).__name__} {x!r}")
    if not low <= x <= high:
        raise ValueError(f"{name} must lie in [{low}, {high}]{reason}, got {x!r}")
    return int(x)


def _tau(tau_v):
    if isinstance(tau_v, (bool, np.bool_)) or not isinstance(tau_v, (int, float, np.integer, np.floating)):
        raise ValueError(f"tau_v must be a real number, got {type(tau_v).__name__} {tau_v!r}")
    if not (np.isfinite(tau_v) and TAU_BOUNDS[0] <= tau_v <= TAU_BOUNDS[1]):
        raise ValueError(f"tau_v must be a finite number in [{TAU_BOUNDS[0]:g}, {TAU_BOUNDS[1]:g}] (the simulator's "
                         f"bound: 1/tau_v, tau_v D and the v_y range stay far from under- and overflow), got {tau_v!r}")
    return float(tau_v)


def _check(flow, tau_v, marginal, boundary, ly, gap, y_cells, kappa, pdf):
    if marginal not in hierarchy.ORDERS:
        raise ValueError(f"marginal must be one of {sorted(hierarchy.ORDERS)}, got {marginal!r}")
    if boundary not in _BOUNDARIES:
        raise ValueError(f"boundary must be one of {_BOUNDARIES}, got {boundary!r}")
    _tau(tau_v)
    ly = getattr(flow, "ly", None) if ly is None else ly
    if ly is None or not (np.isfinite(ly) and ly > 0):
        raise ValueError(f"ly must be a finite number > 0 (give ly= when the flow has none), got {ly!r}")
    if not (np.isfinite(gap) and 0.0 <= gap < ly):
        raise ValueError(f"gap (the particle diameter: centres stay d/2 from the walls) must lie in [0, ly), got {gap!r}")
    if boundary == "periodic" and gap != 0.0:
        raise ValueError("gap must be 0 with boundary='periodic' (no walls)")
    _integer(y_cells, "y_cells", 4, MAX_CELLS, " (a bound on the size of the sparse LU)")
    if not -1.0 <= kappa <= 1.0:
        raise ValueError(f"kappa must lie in [-1, 1], got {kappa!r}")
    if pdf not in ("marginal", "full") or (pdf == "full" and marginal not in ("xy", "xyz")):
        raise ValueError(f"pdf must be 'marginal', or 'full' with marginal 'xy' or 'xyz', got {pdf!r} with {marginal!r}")
    return float(ly)


def _cell_profiles(sol):
    """(y, (n, mean (ny, 3), T (ny, 3, 3))) of a solution's cells."""
    n, mean, cov = sol.cell_moments()
    T = np.empty(n.shape + (3, 3))
    for k, (i, j) in enumerate(((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))):
        T[:, i, j] = T[:, j, i] = cov[:, k]
    return sol.y, (n, mean, T)


def _interpolated(src, y):
    """Profiles (n, mean, T) of ``src`` = (y_src, profiles) at ``y``, linear between centres."""
    ys, prof = src
    return tuple(np.apply_along_axis(lambda a: np.interp(y, ys, a), 0, p) for p in prof)


def _collisional_start(flow, tau_v, y_cells, v_cells, extent, v_max, spheres, options):
    """Start and v_y scale of the collisional fixed point: the profiles of a coarse collisional solve
    (a quarter of the y cells, an eighth of the v_y cells) that itself starts from the coarse
    collisionless solution, and sd = sqrt(max_y max(T_yy, Lambda_yy)). The first coarse v_y range
    is extent (max T_yy max_i T_ii)^(1/4) of the collisionless solution (collisions move T_yy toward
    T_iso), redone (at most twice) with the collisional sd while the two differ by more than 25 %."""
    coarse = dict(options, y_cells=max(16, y_cells // 4), v_cells=max(32, 2 * (v_cells // 8)), extent=extent)
    src = _cell_profiles(channel_solution(flow, tau_v, marginal="xyz", **coarse))
    T = src[1][2]
    sd = float((np.max(T[:, 1, 1]) * np.max(np.diagonal(T, axis1=1, axis2=2))) ** 0.25)
    for _ in range(3):
        sol = channel_solution(flow, tau_v, **coarse, v_max=extent * sd if v_max is None else v_max, collisions=spheres,
                               _start=src[1])
        src = _cell_profiles(sol)
        T = src[1][2]
        Lyy = (1 - theory.ESBGK_B) * np.trace(T, axis1=1, axis2=2) / 3 + theory.ESBGK_B * T[:, 1, 1]
        sd_new = float(np.sqrt(np.max(np.maximum(T[:, 1, 1], Lyy))))
        done = v_max is not None or 0.8 < sd / sd_new < 1.25
        sd = sd_new
        if done:
            break
    return src, sd


def channel_solution(flow, tau_v, *, marginal="xy", boundary="walls", ly=None, gap=0.0,
                     y_cells=DEFAULT_Y_CELLS, v_cells=DEFAULT_V_CELLS, extent=DEFAULT_EXTENT, v_max=None,
                     y_grading=None, v_grading=None, v_fine=None, v_fraction=DEFAULT_V_FRACTION,
                     v_switch=DEFAULT_V_SWITCH, kappa=DEFAULT_KAPPA, pdf="marginal", vx_terms=DEFAULT_VX_TERMS,
                     collisions=None, tol=fixed_point.DEFAULT_TOL, memory=fixed_point.DEFAULT_MEMORY,
                     max_iter=fixed_point.DEFAULT_MAX_ITER, _start=None):
    """Solve the steady channel equation for the moments of one marginal of f(y, v), without collisions
    or with the ES-BGK hard-sphere collisions of :mod:`ffs.kinetic.collisions`.

    Parameters
    ----------
    flow : object with ``mean_velocity(y)`` and ``diffusion(y)`` (an ``ffs.particles.Flow``)
        U(y) (streamwise) and D_ij(y) (3 x 3) across the channel.
    tau_v : float
        Viscous relaxation time (> 0).
    marginal : {"xy", "yz", "y", "xyz"}
        Moments wanted: "xy" the (y, v_x, v_y) marginal (n, U_p, T_xx, T_yy, T_xy), "yz" the
        (y, v_y, v_z) marginal (n, T_yy, T_zz, T_yz), "y" (n, T_yy), "xyz" all of them.
    boundary : {"walls", "periodic"}
        Specular walls at y = gap/2 and ly - gap/2, or periodic over [0, ly] (Lees-Edwards shifted
        by U(ly) - U(0) in v_x).
    ly : float, optional
        Channel width (default ``flow.ly``).
    gap : float
        Particle diameter d: the centres stay in [d/2, ly - d/2].
    y_cells, v_cells : int
        Finite-volume cells in y and in v_y (v_cells even).
    extent : float
        Half-width of the v_y range in standard deviations sqrt(tau_v max_y D_yy).
    v_max : float, optional
        Half-width of the v_y range, instead of the one ``extent`` gives.
    y_grading : float in [0, 1), optional
        Clustering of the y cells at the walls (:func:`ffs.kinetic.channel_ops.channel_map`);
        DEFAULT_Y_GRADING with walls, 0 when periodic.
    v_grading : float >= 0, optional
        The sinh map of the v_y cells with this clustering at v_y = 0, instead of the mixed map
        (:func:`ffs.kinetic.channel_ops.velocity_grid`).
    v_fine, v_fraction : float, optional
        The mixed map: finest scale (default DEFAULT_V_FINE sqrt(tau_v min_y D_yy), at least
        1e-5 v_max) and the share of cells in its logarithmic part.
    v_switch : float
        Cell Peclet number above which the v_y drift flux is upwind quadratic, not Scharfetter-Gummel
        (inf: SG everywhere; :func:`ffs.kinetic.channel_ops.drift_diffusion_matrix`).
    kappa : float
        Reconstruction in y of the kappa-scheme (-1 linear upwind, 0 Fromm, 1/3 third-order fluxes).
    pdf : {"marginal", "full"}
        "full" (marginal "xy" or "xyz"): also the distribution in v_x, the Hermite series of
        :mod:`ffs.kinetic.channel_hermite` with ``vx_terms`` + 1 terms (one more LU per term), so
        that ``sol.pdf(y, (v_x, v_y))`` is the (y, v_x, v_y) marginal. Not with collisions.
    collisions : HardSpheres, optional
        The particles of the collision model (number density per unit volume of the whole channel,
        width ly, diameter); None: collisionless. With collisions every moment is computed whatever
        the marginal (G needs T_zz), and by default the v_y range covers ``extent`` standard deviations
        of the largest T_ii of a coarse collisionless solve (the start of the fixed point).
    tol, memory, max_iter : float, int, int
        The fixed point with collisions (:mod:`ffs.kinetic.channel_collisions`): stop when a sweep
        changes n, U_p and T_ij by less than ``tol`` of their maxima; Anderson memory; sweeps.

    Returns
    -------
    ChannelSolution
        With ``info`` keys seconds, multiplier (the border's, 0 up to round-off), y_cells, v_cells;
        with collisions also iterations (sweeps), factorisations (LU sets), change (the last sweep's),
        converged and nu (the collision frequency per y cell).
    """
    ly = _check(flow, tau_v, marginal, boundary, ly, gap, y_cells, kappa, pdf)
    if collisions is not None:
        if not isinstance(collisions, HardSpheres):
            raise ValueError(f"collisions must be None or a kinetic.HardSpheres, got {type(collisions).__name__}")
        if pdf == "full":
            raise ValueError("pdf='full' is not available with collisions (the v_x series has no collision sources)")
    t0 = time.perf_counter()
    y_cells = int(y_cells)
    lo, hi = 0.5 * gap, ly - 0.5 * gap
    if y_grading is None:
        y_grading = DEFAULT_Y_GRADING if boundary == "walls" else 0.0
    edges = ops.channel_map(lo, hi, y_cells, y_grading, boundary)
    U, D = _flow_at(flow, 0.5 * (edges[1:] + edges[:-1]))
    if np.any(D[:, 1, 1] < 0):
        raise ValueError("flow: D_yy must be >= 0 across the channel")
    jump = 0.0
    if boundary == "periodic":
        Ue, _ = _flow_at(flow, np.array([lo, hi]))
        jump = float(Ue[1] - Ue[0])
    if collisions is not None and _start is None:
        src, sd = _collisional_start(flow, tau_v, y_cells, v_cells, extent, v_max, collisions, dict(
            boundary=boundary, ly=ly, gap=gap, y_grading=y_grading, v_grading=v_grading, v_fine=v_fine,
            v_fraction=v_fraction, v_switch=v_switch, kappa=kappa))
        _start = _interpolated(src, 0.5 * (edges[1:] + edges[:-1]))
        v_max = extent * sd if v_max is None else v_max
    if v_max is None:
        v_max = extent * np.sqrt(tau_v * np.max(D[:, 1, 1]))
        if not v_max > 0:
            raise ValueError("flow: D_yy is zero across the channel; the v_y distribution has no width")
    elif not (np.isfinite(v_max) and v_max > 0):
        raise ValueError(f"v_max must be a finite number > 0, got {v_max!r}")
    if v_grading is None and v_fine is None:
        v_fine = max(DEFAULT_V_FINE * np.sqrt(tau_v * np.min(D[:, 1, 1])), 1e-5 * v_max)
    grid = ops.velocity_grid(v_max, v_cells, v_grading or 0.0, v_fine if v_grading is None else None, v_fraction)
    if collisions is not None:
        g, cinfo = fixed_point.solve_collisional(grid, float(tau_v), U, D, np.diff(edges), kappa, boundary, jump,
                                                 v_switch, collisions, ly, _start, tol, memory, max_iter)
        info = {"seconds": time.perf_counter() - t0, "multiplier": 0.0, "y_cells": y_cells, "v_cells": grid.size,
                "kappa": kappa, "boundary": boundary, "y_grading": y_grading, "v_grading": v_grading,
                "v_fine": v_fine, "v_switch": v_switch, "marginal": "xyz", "n_dofs": int(g[(0, 0)].size * len(g)),
                "collisions": collisions, "v_max": v_max, **cinfo}
        return ChannelSolution(grid=grid, edges=edges, F=g[(0, 0)], raw=hierarchy.raw_moments(grid, g),
                               tau_v=float(tau_v), ly=ly, flow=flow, info=info)
    g, lam, work = hierarchy.solve_hierarchy(grid, hierarchy.ORDERS[marginal], float(tau_v), U, D, np.diff(edges),
                                             kappa, boundary, jump, v_switch)
    info = {"seconds": time.perf_counter() - t0, "multiplier": lam, "y_cells": y_cells, "v_cells": grid.size,
            "kappa": kappa, "boundary": boundary, "y_grading": y_grading, "v_grading": v_grading, "v_fine": v_fine,
            "v_switch": v_switch, "marginal": marginal, "n_dofs": int(g[(0, 0)].size * len(g))}
    raw = hierarchy.raw_moments(grid, g)
    vx = None
    if pdf == "full":
        n, first, second = raw
        c = first[:, 0] / n
        s = np.sqrt(np.maximum(second[:, 0] / n - c * c, 1e-300))
        h = hermite.hermite_coefficients(grid, int(vx_terms), float(tau_v), U, D, 0.5 * (edges[1:] + edges[:-1]),
                                         np.diff(edges), g[(0, 0)], c, s, work["operator"], kappa, boundary, ly, jump)
        vx = (c, s, h)
        info["seconds"] = time.perf_counter() - t0
    return ChannelSolution(grid=grid, edges=edges, F=g[(0, 0)], raw=raw, tau_v=float(tau_v), ly=ly, flow=flow,
                           info=info, vx=vx)


def solve_channel(flow, tau_v, bins=40, gap=0.0, marginal="xy", collisions=None, *, n_particles=1.0, **options):
    """Profiles across the channel, binned as ``ffs.particles.run.simulate(cfg).profiles``.

    ``gap``, ``marginal``, ``collisions`` (None or a :class:`HardSpheres`) and the other keywords go to
    :func:`channel_solution` (``gap`` = the particle diameter puts the walls of the centres at d/2;
    "xyz" gives every moment, and so does any marginal with collisions). Variables the marginal does
    not give are NaN. ``n_particles`` sets the units of ``concentration`` and ``counts``. ``bins``
    (an integer in [1, MAX_BINS]) and the rest are checked before any work.

    Returns
    -------
    xarray.Dataset
        The variables of :meth:`ChannelSolution.profiles`.

    Examples
    --------
    >>> import numpy as np
    >>> class Still:      # U = 0, D = 0.01 I
    ...     ly = 10.0
    ...     def mean_velocity(self, y): return np.zeros_like(y)
    ...     def diffusion(self, y): return np.broadcast_to(0.01 * np.eye(3), np.shape(y) + (3, 3))
    >>> prof = solve_channel(Still(), 50.0, bins=5, marginal="xyz", y_cells=20)
    >>> np.round(prof.density.values, 12), round(float(prof.moment_zz[2]), 12)   # tau_v D
    (array([1., 1., 1., 1., 1.]), 0.5)
    """
    bins = _integer(bins, "bins", 1, MAX_BINS, " (each bin is a pass over the y cells; more bins than that resolve "
                    "nothing the cells do not)")
    if isinstance(n_particles, (bool, np.bool_, str)) or not (np.isfinite(n_particles) and n_particles > 0):
        raise ValueError(f"n_particles must be a finite number > 0, got {n_particles!r}")
    return channel_solution(flow, tau_v, marginal=marginal, gap=gap, collisions=collisions,
                            **options).profiles(bins, n_particles)
