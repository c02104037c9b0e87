"""The kinetic profiles beside the simulated ones, for ``ffs report``.

:func:`collisionless_section` takes the results of a sweep (case name -> ``SimulationResult`` or
``EnsembleResult``), keeps the cases run without particle-particle collisions (the ``:nocoll``
variant), solves each deterministically with ``ffs.kinetic.solve_channel`` on the same flow, tau_v,
bins and excluded layer d/2, and returns the markdown and the figure. :func:`collisional_section`
does the same for the cases with collisions that it is asked for, with the ES-BGK model of
``kinetic.HardSpheres`` at the run's number density and diameter (docs/kinetic.md; some tens of
seconds per case on the grid of ``benchmarks/bench_kinetic.py --collisions``). Deviations are
counted in standard errors of the ensemble where one is given. Wall units.
"""
from __future__ import annotations

import os

import numpy as np

from ffs import kinetic

__all__ = ["collisionless_section", "collisional_section", "kinetic_profiles", "PANELS", "COLLISION_GRID"]

#: Profile variables drawn and tabulated, with their labels.
PANELS = (("density", "n / n_mean"), ("mean_vx", "U_p"), ("moment_xx", "<v'x v'x>"), ("moment_yy", "<v'y v'y>"),
          ("moment_zz", "<v'z v'z>"), ("moment_xy", "<v'x v'y>"))


#: (y cells, v_y cells) of the solves with collisions: a discretisation error below 1e-3 of each
#: profile's maximum for the cases of Table 1 (benchmarks/bench_kinetic.py --collisions).
COLLISION_GRID = (150, 384)


def kinetic_profiles(cfg, bins, collisions=False, **options):
    """The deterministic profiles of a configuration (walls: the centres in [d/2, ly - d/2]); with
    ``collisions``, those of hard spheres of the run's number density and diameter (ES-BGK)."""
    gap = cfg.diameter if cfg.y_boundary == "walls" else 0.0
    boundary = "walls" if cfg.y_boundary == "walls" else "periodic"
    if collisions:
        spheres = kinetic.HardSpheres(cfg.n_particles / (cfg.lx * cfg.ly * cfg.lz), cfg.diameter)
        options = {"collisions": spheres, "y_cells": COLLISION_GRID[0], "v_cells": COLLISION_GRID[1], **options}
    return kinetic.solve_channel(cfg.flow, cfg.tau_v, bins=bins, n_particles=cfg.n_particles, marginal="xyz",
                                 gap=gap, boundary=boundary, ly=cfg.ly, **options)


def _members(result):
    """(config, mean profiles, standard errors or None) of a SimulationResult or EnsembleResult."""
    if hasattr(result, "profiles_mean"):
        return result.results[0].config, result.profiles_mean, result.profiles_sem
    return result.config, result.profiles, None


def _row(name, sim, sem, kin):
    cells = [name]
    for var, _ in PANELS:
        d = np.abs(sim[var].values - kin[var].values)
        if sem is None:
            cells.append(f"{np.nanmax(d / np.maximum(np.abs(kin[var].values), 1e-300)):.2g} (rel.)")
        else:
            cells.append(f"{np.nanmax(d / sem[var].values):.2f}")
    return "| " + " | ".join(cells) + " |"


def _draw(panels, path, kind):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(12, 6.4), constrained_layout=True)
    for ax, (var, label) in zip(axes.ravel(), PANELS):
        for name, sim, sem, kin in panels:
            y = sim.y.values
            err = None if sem is None else 3.0 * sem[var].values
            ax.errorbar(y, sim[var].values, yerr=err, fmt=".", ms=3, label=f"{name} simulated")
            ax.plot(kin.y.values, kin[var].values, "-", lw=1, label=f"{name} {kind}")
        ax.set_xlabel("y (wall units)")
        ax.set_ylabel(label)
    axes[0, 0].legend(fontsize=6)
    from ffs.particles.files import atomic_write

    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)
    return path


def collisionless_section(results, figures_dir, **options):
    """(markdown, figure path or None) for the collisionless cases of ``results``.

    ``results`` maps case names to ``SimulationResult`` or ``EnsembleResult``; a case counts when its
    configuration has collisions = false. ``options`` go to :func:`ffs.kinetic.solve_channel`.
    """
    chosen = {name: r for name, r in results.items() if not _members(r)[0].collisions}
    return _section(chosen, figures_dir, False, options)


def collisional_section(results, figures_dir, **options):
    """(markdown, figure path or None) for the cases of ``results`` run with collisions, beside the
    kinetic solution with the ES-BGK collision model (``options`` go to ``solve_channel``)."""
    chosen = {name: r for name, r in results.items() if _members(r)[0].collisions}
    return _section(chosen, figures_dir, True, options)


def _section(results, figures_dir, collisions, options):
    panels = []
    for name, result in results.items():
        cfg, sim, sem = _members(result)
        panels.append((name, sim, sem, kinetic_profiles(cfg, sim.sizes["y"], collisions, **options)))
    if not panels:
        return "", None
    kind = "kinetic (ES-BGK)" if collisions else "kinetic"
    stem = "collisional_kinetic_vs_particles.png" if collisions else "collisionless_kinetic_vs_particles.png"
    path = _draw(panels, os.path.join(figures_dir, stem), kind)
    unit = "standard errors of the ensemble" if all(p[2] is not None for p in panels) else "relative deviation"
    head = "| case | " + " | ".join(label for _, label in PANELS) + " |"
    if collisions:
        title = "## Profiles with collisions: kinetic solution (ES-BGK) and simulation"
        what = ("The kinetic equation with the ES-BGK model of hard-sphere collisions (`ffs.kinetic.solve_channel`"
                " with `kinetic.HardSpheres` of the run's number density and d; docs/kinetic.md), same flow,")
    else:
        title = "## Collisionless profiles: kinetic solution and simulation"
        what = "The steady collisionless kinetic equation (`ffs.kinetic.solve_channel`, same flow,"
    lines = [title, "", what, f"tau_v, bins and excluded layer d/2, beside the simulated profiles; largest deviation "
             f"over the bins, in {unit}.", "", head, "|" + " --- |" * (len(PANELS) + 1)]
    lines += [_row(name, sim, sem, kin) for name, sim, sem, kin in panels]
    label = "profiles with collisions" if collisions else "collisionless profiles"
    lines += ["", f"![{label}]({os.path.basename(path)})", ""]
    return "\n".join(lines), path
