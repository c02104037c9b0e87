"""Steady collisionless particle phase across the channel: eq. (2.1) in (y, v) with walls.

:func:`channel_solution` solves one closed marginal of the steady collisionless equation

    v_y df/dy = d/dv_i [ (v_i - U_i(y)) f / tau_v ] + D_ij(y) d2f/dv_i dv_j,   lo <= y <= hi,

(:mod:`ffs.kinetic.channel_ops` has the discretisation) with specular walls f(v_y) = f(-v_y) at
y = lo and y = hi, or periodic in y (with the Lees-Edwards shift f(y + L, v_x) = f(y, v_x - dU)
when U jumps by dU over the period). The marginals (docs/kinetic.md): "xy" over v_z gives n,
U_p, T_xx, T_xy, T_yy; "yz" over v_x gives T_yy, T_zz, T_yz; "y" gives n and T_yy. The mass is fixed
by the bordered system of :mod:`ffs.kinetic.steady`. :func:`solve_channel` returns the profiles
of :meth:`ChannelSolution.profiles`, binned as ``ffs.particles`` bins its samples.
Wall units; index 0 = x, 1 = y, 2 = z.
"""
from __future__ import annotations

import time

import numpy as np
from . import channel_moments as hierarchy
from . import channel_ops as ops
from .channel_profiles import ChannelSolution, raw_from_pdf

__all__ = ["channel_solution", "solve_channel", "ChannelSolution", "DEFAULT_Y_CELLS", "DEFAULT_V_CELLS"]

DEFAULT_Y_CELLS = 120          #: finite-volume cells across the channel
DEFAULT_V_CELLS = {0: 40, 1: 16, 2: 16}   #: P2 intervals per velocity axis (x, y, z)
DEFAULT_EXTENT = 6.0           #: half-width of the velocity domain in standard deviations
DEFAULT_KAPPA = 1.0 / 3.0      #: upwind-biased reconstruction (third-order fluxes)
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


def _check(flow, tau_v, marginal, boundary, ly, gap, y_cells, kappa):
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
    return float(ly)


def _velocity_bounds(axes, tau_v, U, D, extent, jump, cells):
    """Per axis (lo, hi): v_y, v_z symmetric, extent sqrt(max tau D_ii); v_x over U's range."""
    bounds = []
    for c in axes:
        s = np.sqrt(tau_v * np.max(D[:, c, c]))
        if not s > 0:
            raise ValueError(f"flow: D_{'xyz'[c] * 2} is zero across the channel; the velocity distribution has no width")
        if c == 0:
            lo, hi = np.min(U) - extent * s, np.max(U) + extent * s
            if jump != 0.0:      # node spacing dividing the Lees-Edwards jump exactly
                nodes = 2 * cells[axes.index(0)]
                dv = abs(jump) / max(1, round(abs(jump) / ((hi - lo) / nodes)))
                mid = 0.5 * (lo + hi)
                lo, hi = mid - 0.5 * nodes * dv, mid + 0.5 * nodes * dv
            bounds.append((lo, hi))
        else:
            bounds.append((-extent * s, extent * s))
    return bounds


def _setup(flow, tau_v, axes, boundary, ly, gap, y_cells, v_cells, extent, v_bounds):
    """Cells, U and D at their centres, the jump of U over a period and the velocity grid."""
    cells = [DEFAULT_V_CELLS[c] for c in axes] if v_cells is None else \
        [int(x) for x in np.broadcast_to(v_cells, len(axes))]
    lo, hi = 0.5 * gap, ly - 0.5 * gap
    edges = np.linspace(lo, hi, y_cells + 1)
    U, D = _flow_at(flow, 0.5 * (edges[1:] + edges[:-1]))
    jump = 0.0
    if boundary == "periodic":
        Ue, _ = _flow_at(flow, np.array([lo, hi]))
        jump = float(Ue[1] - Ue[0])
    grid_jump = jump if 0 in axes else 0.0
    bounds = _velocity_bounds(axes, tau_v, U, D, extent, grid_jump, cells) if v_bounds is None else list(v_bounds)
    grid = ops.velocity_grid(axes, bounds, cells)
    steps = 0
    if grid_jump != 0.0:
        dv = grid.lines[axes.index(0)].nodes[1] - grid.lines[axes.index(0)].nodes[0]
        steps = int(round(jump / dv))
        if abs(steps * dv - jump) > 1e-9 * abs(jump):
            raise ValueError(f"v_bounds: the v_x node spacing {dv:g} must divide the jump of U over the period {jump:g}")
    return edges, U, D, jump, grid, steps


def channel_solution(flow, tau_v, *, marginal="xy", method="moments", boundary="walls", ly=None, gap=0.0,
                     y_cells=DEFAULT_Y_CELLS, v_cells=None, extent=DEFAULT_EXTENT, v_bounds=None,
                     kappa=DEFAULT_KAPPA):
    """Solve the steady collisionless channel equation for one marginal of f(y, v).

    Parameters
    ----------
    flow : object with ``mean_velocity(y)`` and ``diffusion(y)`` (an ``ffs.particles.Flow``)
        U(y) (streamwise) and D_ij(y) (3 x 3) across the channel.
    tau_v : float
        Viscous relaxation time (> 0).
    marginal : {"xy", "yz", "y", "xyz"}
        Velocity components kept (module doc); "xyz" (all moments) needs method="moments".
    method : {"moments", "tensor"}
        "moments": the exact v_x, v_z moment hierarchy of :mod:`ffs.kinetic.channel_moments`, a few
        (y, v_y) solves; the pdf is the (y, v_y) marginal. "tensor": finite elements over all the
        velocity axes of the marginal (the pdf in (y, v_x, v_y) or (y, v_y, v_z); costly in 3-D).
    boundary : {"walls", "periodic"}
        Specular walls at y = gap/2 and ly - gap/2, or periodic over [0, ly] (Lees-Edwards shifted
        when U(ly) != U(0)).
    ly : float, optional
        Channel width (default ``flow.ly``).
    gap : float
        Particle diameter d: the centres stay in [d/2, ly - d/2].
    y_cells : int
        Finite-volume cells in y.
    v_cells : int or sequence, optional
        P2 intervals per velocity axis (DEFAULT_V_CELLS by default).
    extent : float
        Half-width of the velocity domain in standard deviations sqrt(tau_v max D_ii).
    v_bounds : sequence of (lo, hi), optional
        Velocity domain per axis, instead of the one ``extent`` gives.
    kappa : float
        Reconstruction of the kappa-scheme (-1 linear upwind, 0 Fromm, 1/3 third-order fluxes).

    Returns
    -------
    ChannelSolution
        With ``info`` keys n_dofs, assemble_s, solve_s, multiplier.
    """
    ly = _check(flow, tau_v, marginal, boundary, ly, gap, y_cells, kappa)
    if method not in ("moments", "tensor"):
        raise ValueError(f"method must be 'moments' or 'tensor', got {method!r}")
    if method == "tensor" and marginal == "xyz":
        raise ValueError("marginal 'xyz' needs method='moments' (the tensor method solves 'xy' or 'yz')")
    t0 = time.perf_counter()
    y_cells = int(y_cells)
    axes = (1,) if method == "moments" else ops.AXES[marginal]
    edges, U, D, jump, grid, steps = _setup(flow, tau_v, axes, boundary, ly, gap, y_cells, v_cells, extent, v_bounds)
    h = float(edges[1] - edges[0])
    if method == "moments":
        g, lam = hierarchy.solve_hierarchy(grid, hierarchy.ORDERS[marginal], tau_v, U, D, h, kappa, boundary, jump)
        F, raw = g[(0, 0)], hierarchy.raw_moments(grid, g)
    else:
        A = ops.transport_matrix(grid, y_cells, h, kappa, boundary, steps) + ops.source_matrix(grid, tau_v, U, D)
        F, lam = hierarchy.pinned_null_vector(A.tocsc(), (y_cells // 2) * grid.size + grid.size // 2)
        F = F.reshape(y_cells, grid.size) / (h * np.sum(F.reshape(y_cells, grid.size) @ grid.weights))
        raw = raw_from_pdf(grid, F)
    t1 = time.perf_counter()
    info = {"n_dofs": int(F.size) * (len(raw) if method == "moments" else 1), "seconds": t1 - t0,
            "multiplier": lam, "y_cells": y_cells, "v_cells": grid.cells, "kappa": kappa, "boundary": boundary,
            "shift_steps": steps, "method": method, "marginal": marginal}
    return ChannelSolution(grid=grid, edges=edges, F=F, raw=raw, tau_v=float(tau_v), ly=ly, flow=flow, info=info)


def solve_channel(flow, tau_v, *, bins=40, n_particles=1.0, marginal="xy", **options):
    """Collisionless profiles across the channel, binned as ``ffs.particles.simulate(cfg).profiles``.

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
