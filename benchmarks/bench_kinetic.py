"""Error against wall time: kinetic.solve_steady beside FiPy and fplanck, measured in one run.

Run:  python benchmarks/bench_kinetic.py            (FIPY_SOLVERS=scipy is set below)
      python benchmarks/bench_kinetic.py --channel  (kinetic.solve_channel: error against wall time)
      python benchmarks/bench_kinetic.py --collisions [RUN ...]  (with ES-BGK collisions: seconds per
            Table 1 case and the error of each profile against a solve with twice the cells each way)
Needs the optional extra ``bench`` (fipy, fplanck): pip install -e .[bench]

Cases (wall units, steady states, reference = the Gaussian of ffs.theory):
  A  2-D, D with D_xy != 0 (tau_v = 2, D = [[0.5, -0.2], [-0.2, 0.3]]): ours, FiPy
  B  2-D, diagonal D (D = diag(0.5, 0.3)): ours, fplanck
  C  2-D, diagonal D with shear_rate = 0.5 (reference theory.shear_temperature): ours, fplanck
  D  3-D, the tensor of section 3.1 (tau_v^2 D = 210.34, 4.46, 31.51, -17.40; tau_v = 223.2): ours
Errors: ours, the continuous relative L2 norm of f_h - f_exact over the domain; FiPy and
fplanck (finite volumes), the discrete relative L2 norm at the cell centres.
"""
import os
import time
import warnings

os.environ.setdefault("FIPY_SOLVERS", "scipy")
import numpy as np  # noqa: E402

from ffs import kinetic  # noqa: E402
from ffs import theory  # noqa: E402

TAU = 2.0
D_OFF = np.array([[0.5, -0.2], [-0.2, 0.3]])
D_DIAG = np.diag([0.5, 0.3])
SHEAR = 0.5
TAU3 = 223.2
D3 = np.array([[210.34, -17.40, 0.0], [-17.40, 4.46, 0.0], [0.0, 0.0, 31.51]]) / TAU3 ** 2
EXTENT = 6.0          # half-width of every domain in standard deviations


def ours(tau, D, shear, cells, **kw):
    T = theory.shear_temperature(tau, D, shear) if shear else theory.temperature(tau, D)
    t = time.perf_counter()
    sol = kinetic.solve_steady(tau, D, shear, cells=cells, **kw)
    wall = time.perf_counter() - t
    err = sol.relative_l2(lambda v: theory.gaussian_pdf(v, T))
    return wall, err, sol.info["n_dofs"]


def fipy_case(tau, D, n_cells):
    import fipy
    T = theory.temperature(tau, D)
    half = EXTENT * np.sqrt(np.diag(T))
    dx, dy = 2 * half / n_cells
    t = time.perf_counter()
    mesh = fipy.Grid2D(dx=dx, dy=dy, nx=n_cells, ny=n_cells) + ((-half[0],), (-half[1],))
    f = fipy.CellVariable(mesh=mesh, value=1.0 / np.prod(2 * half))
    xf, yf = mesh.faceCenters
    b = fipy.FaceVariable(mesh=mesh, rank=1)
    b.setValue((-xf / tau, -yf / tau))
    eq = (fipy.TransientTerm() == fipy.DiffusionTerm(coeff=[D]) - fipy.CentralDifferenceConvectionTerm(coeff=b))
    # Implicit Euler with dt = 1000 tau, repeated: FiPy treats the off-diagonal (tangential)
    # part of an anisotropic diffusion tensor explicitly, so the solves are a fixed-point
    # iteration; stop when one more solve changes f by < 1e-9 relative (at most 400 solves).
    for sweeps in range(1, 401):
        old = np.array(f.value)
        eq.solve(var=f, dt=1000.0 * tau)
        if np.linalg.norm(np.asarray(f.value) - old) < 1e-9 * np.linalg.norm(old):
            break
    wall = time.perf_counter() - t
    x, y = mesh.cellCenters
    fe = theory.gaussian_pdf(np.stack([np.asarray(x), np.asarray(y)], axis=-1), T)
    fv = np.asarray(f.value)
    return wall, float(np.linalg.norm(fv - fe) / np.linalg.norm(fe)), n_cells ** 2


def fplanck_case(tau, D, shear, n_cells):
    if not hasattr(np, "product"):  # fplanck 0.2 calls np.product, removed in NumPy 2
        np.product = np.prod
    import fplanck
    from scipy import constants
    T = theory.shear_temperature(tau, D, shear) if shear else theory.temperature(tau, D)
    half = EXTENT * np.sqrt(np.diag(T))
    res = 2 * half / n_cells
    t = time.perf_counter()
    shift = np.zeros(2)             # fplanck's grid is centred on 0

    def force(x, y):                # drag = 1: drift = force
        vx, vy = x - shift[0], y - shift[1]
        return np.array([-vx / tau - shear * vy, -vy / tau])

    sim = fplanck.fokker_planck(temperature=np.diag(D) / constants.k, drag=1.0, extent=2 * half,
                                resolution=res, boundary=fplanck.boundary.reflecting, force=force)
    p = sim.steady_state() / np.prod(res)
    wall = time.perf_counter() - t
    v = np.stack([sim.grid[0] - shift[0], sim.grid[1] - shift[1]], axis=-1)
    fe = theory.gaussian_pdf(v, T)
    return wall, float(np.linalg.norm(p - fe) / np.linalg.norm(fe)), int(np.prod(p.shape))


class _Rows(list):
    def append(self, row):
        case, method, wall, err, n = row
        print(f"| {case} | {method} | {n} | {wall:.3f} | {err:.2e} |", flush=True)
        super().append(row)


def main():
    warnings.filterwarnings("ignore")
    rows = _Rows()
    print("| case | method | unknowns | wall s | rel. L2 error |")
    print("|---|---|---|---|---|")
    for cells in (16, 24, 32, 48, 64, 96):
        rows.append(("A off-diagonal", f"ours Q2, {cells}^2 cells", *ours(TAU, D_OFF, 0.0, cells)))
    for n in (40, 80, 160):
        rows.append(("A off-diagonal", f"FiPy {n}^2", *fipy_case(TAU, D_OFF, n)))
    for case, shear in (("B diagonal", 0.0), ("C sheared", SHEAR)):
        for cells in (16, 32, 48, 64, 96):
            rows.append((case, f"ours Q2, {cells}^2 cells", *ours(TAU, D_DIAG, shear, cells)))
        for n in (40, 80, 160):
            rows.append((case, f"fplanck {n}^2", *fplanck_case(TAU, D_DIAG, shear, n)))
    for cells in (16, 24, 32):
        rows.append(("D 3-D paper tensor", f"ours Q2, {cells}^3 cells (tensor)", *ours(TAU3, D3, 0.0, cells)))
    rows.append(("D 3-D sheared St=10", "ours Q2, 24^3 cells (tensor)", *ours(TAU3, D3, 10.06 / TAU3, 24)))



# ---------------------------------------------------------------- the channel solver
CHANNEL_RUNS = (1,)                     # Table 1 runs (tau_v and d), embedded Couette flow
FORMER = {"v_grading": 5.0, "v_switch": float("inf")}   # sinh map, Scharfetter-Gummel everywhere
CHANNEL_GRIDS = ((200, 512, FORMER), (100, 256, {}), (100, 512, {}), (200, 512, {}), (200, 768, {}), (300, 768, {}),
                 (300, 1024, {}))   # (y cells, v_y cells, options); (300, 768) is the default
CHANNEL_REFERENCE = ((400, 1024), (200, 1024))     # extrapolated in y (observed order 2: ratio 4.0 of differences)
CHANNEL_VARIABLES = ("density", "mean_vx", "moment_xx", "moment_yy", "moment_xy")
WALL_BINS = [0, 1, -2, -1]


def channel_profiles(run, y_cells, v_cells, options=None):
    """Wall time and the 40-bin profiles of the (y, v_x, v_y) moments of run ``run`` without collisions."""
    from ffs import cases

    cfg = cases.case_config(f"table1:{run}:nocoll")
    t = time.perf_counter()
    prof = kinetic.solve_channel(cfg.flow, cfg.tau_v, bins=40, marginal="xy", gap=cfg.diameter,
                                 y_cells=y_cells, v_cells=v_cells, **(options or {}))
    return time.perf_counter() - t, np.stack([prof[v].values for v in CHANNEL_VARIABLES])


def channel_errors(prof, ref, bins=slice(None)):
    """Largest error over ``bins`` per variable, relative to the largest |value| of the reference profile."""
    d = np.abs(prof - ref)[:, bins]
    return np.max(d, axis=1) / np.max(np.abs(ref), axis=1)


def channel_main():
    """Error against wall time of kinetic.solve_channel, marginal "xy", against a fine reference:
    wall bins (the two at each wall) and core (bins 3-38) separately."""
    print("| run | y x v_y cells | wall s | " + " | ".join(f"{v} wall / core" for v in CHANNEL_VARIABLES) + " | worst |")
    print("|---|---|---|" + "---|" * (len(CHANNEL_VARIABLES) + 1))
    for run in CHANNEL_RUNS:
        (_, fine), (_, coarse) = (channel_profiles(run, *g) for g in CHANNEL_REFERENCE)
        ref = (4.0 * fine - coarse) / 3.0
        for grid in CHANNEL_GRIDS:
            wall, prof = channel_profiles(run, *grid)
            ew, ec = channel_errors(prof, ref, WALL_BINS), channel_errors(prof, ref, slice(2, -2))
            label = f"{grid[0]} x {grid[1]}" + (" (sinh map a = 5, SG: the former scheme)" if grid[2] else "")
            print(f"| {run} | {label} | {wall:.1f} | " + " | ".join(f"{a:.1e} / {b:.1e}" for a, b in zip(ew, ec))
                  + f" | {max(ew.max(), ec.max()):.1e} |", flush=True)


COLLISION_GRIDS = ((150, 384), (300, 768))      # (y cells, v_y cells): the timed grid, then the reference
COLLISION_VARIABLES = ("density", "mean_vx", "moment_xx", "moment_yy", "moment_zz", "moment_xy")


def collision_main(runs):
    """Seconds per Table 1 case with collisions (kinetic.HardSpheres of the run) and the largest error over
    the 40 bins per profile, relative to its max, against the solve on twice the cells in y and v_y."""
    from ffs import cases

    print("| run | y x v_y cells | wall s | sweeps | LU sets | " + " | ".join(COLLISION_VARIABLES) + " |")
    print("|---|---|---|---|---|" + "---|" * len(COLLISION_VARIABLES))
    for run in runs:
        cfg = cases.case_config(f"table1:{run}")
        spheres = kinetic.HardSpheres(cfg.n_particles / (cfg.lx * cfg.ly * cfg.lz), cfg.diameter)
        out = []
        for y_cells, v_cells in COLLISION_GRIDS:
            t = time.perf_counter()
            prof = kinetic.solve_channel(cfg.flow, cfg.tau_v, 40, cfg.diameter, collisions=spheres, y_cells=y_cells,
                                         v_cells=v_cells)
            out.append((time.perf_counter() - t, prof))
        (wall, prof), (_, ref) = out
        errs = [float(np.max(np.abs(prof[v] - ref[v])) / np.max(np.abs(ref[v]))) for v in COLLISION_VARIABLES]
        print(f"| {run} | {COLLISION_GRIDS[0][0]} x {COLLISION_GRIDS[0][1]} | {wall:.1f} | {prof.attrs['iterations']} | "
              f"{prof.attrs['factorisations']} | " + " | ".join(f"{e:.1e}" for e in errs) + " |", flush=True)


if __name__ == "__main__":
    import sys

    if "--collisions" in sys.argv:
        collision_main([int(a) for a in sys.argv[sys.argv.index("--collisions") + 1:]] or [1, 7, 10, 13])
    else:
        channel_main() if "--channel" in sys.argv else main()
