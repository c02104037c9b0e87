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
from . import channel_moments as hierarchy
from . import channel_hermite as hermite
from . import channel_ops as ops
from .channel_hermite import DEFAULT_VX_TERMS
from .channel_profiles import ChannelSolution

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


def _flow_at(flow, y):
    try:
        U = np.asarray(flow.mean_velocity(y), dtype=float)
        D = np.asarray(flow.diffusion(y), dtype=float)
    except AttributeError:
        raise TypeError("flow must offer mean_velocity(y) and diffusion(y) (e.g. an ffs.particles.Flow)") from None
    if U.shape != y.shape or D.shape != y.shape + (3, 3):
        raise ValueError(f"flow: mean_velocity(y) must have shape {y.shape} and diffusion(y) {y.shape + (3, 3)}, "
                         f"got {U.shape} and {D.shape}")
    if not (np.all(np.isfinite(U)) and np.all(np.isfinite(D))):
        raise ValueError("flow: U(y) and D(y) must be finite across the channel")
    return U, D


def _check(flow, tau_v, marginal, boundary, ly, gap, y_cells, kappa, pdf):
    if marginal not in hierarchy.ORDERS:
        raise ValueError(f"marginal must be one of {sorted(hierarchy.ORDERS)}, got {marginal!r}")
    if boundary not in _BOUNDARIES:
        raise ValueError(f"boundary must be one of {_BOUNDARIES}, got {boundary!r}")
    if not (isinstance(tau_v, (int, float, np.floating)) and np.isfinite(tau_v) and tau_v > 0):
        raise ValueError(f"tau_v must be a finite number > 0, got {tau_v!r}")
    ly = getattr(flow, "ly", None) if ly is None else ly
    if ly is None or not (np.isfinite(ly) and ly > 0):
        raise ValueError(f"ly must be a finite number > 0 (give ly= when the flow has none), got {ly!r}")
    if not (np.isfinite(gap) and 0.0 <= gap < ly):
        raise ValueError(f"gap (the particle diameter: centres stay d/2 from the walls) must lie in [0, ly), got {gap!r}")
    if boundary == "periodic" and gap != 0.0:
        raise ValueError("gap must be 0 with boundary='periodic' (no walls)")
    if int(y_cells) != y_cells or y_cells < 4:
        raise ValueError(f"y_cells must be an integer >= 4, got {y_cells!r}")
    if not -1.0 <= kappa <= 1.0:
        raise ValueError(f"kappa must lie in [-1, 1], got {kappa!r}")
    if pdf not in ("marginal", "full") or (pdf == "full" and marginal not in ("xy", "xyz")):
        raise ValueError(f"pdf must be 'marginal', or 'full' with marginal 'xy' or 'xyz', got {pdf!r} with {marginal!r}")
    return float(ly)


def channel_solution(flow, tau_v, *, marginal="xy", boundary="walls", ly=None, gap=0.0,
                     y_cells=DEFAULT_Y_CELLS, v_cells=DEFAULT_V_CELLS, extent=DEFAULT_EXTENT, v_max=None,
                     y_grading=None, v_grading=None, v_fine=None, v_fraction=DEFAULT_V_FRACTION,
                     v_switch=DEFAULT_V_SWITCH, kappa=DEFAULT_KAPPA, pdf="marginal", vx_terms=DEFAULT_VX_TERMS):
    """Solve the steady collisionless channel equation for the moments of one marginal of f(y, v).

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
        that ``sol.pdf(y, (v_x, v_y))`` is the (y, v_x, v_y) marginal.

    Returns
    -------
    ChannelSolution
        With ``info`` keys seconds, multiplier (the border's, 0 up to round-off), y_cells, v_cells.
    """
    ly = _check(flow, tau_v, marginal, boundary, ly, gap, y_cells, kappa, pdf)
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
    if v_max is None:
        v_max = extent * np.sqrt(tau_v * np.max(D[:, 1, 1]))
        if not v_max > 0:
            raise ValueError("flow: D_yy is zero across the channel; the v_y distribution has no width")
    elif not (np.isfinite(v_max) and v_max > 0):
        raise ValueError(f"v_max must be a finite number > 0, got {v_max!r}")
    if v_grading is None and v_fine is None:
        v_fine = max(DEFAULT_V_FINE * np.sqrt(tau_v * np.min(D[:, 1, 1])), 1e-5 * v_max)
    grid = ops.velocity_grid(v_max, v_cells, v_grading or 0.0, v_fine if v_grading is None else None, v_fraction)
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


def solve_channel(flow, tau_v, *, bins=40, n_particles=1.0, marginal="xy", **options):
    """Collisionless profiles across the channel, binned as ``ffs.particles.run.simulate(cfg).profiles``.

    ``marginal`` and the other keywords go to :func:`channel_solution` (``gap`` = the particle
    diameter puts the walls of the centres at d/2; "xyz" gives every moment). Variables the marginal
    does not give are NaN. ``n_particles`` sets the units of ``concentration`` and ``counts``.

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
    return channel_solution(flow, tau_v, marginal=marginal, **options).profiles(bins, n_particles)
