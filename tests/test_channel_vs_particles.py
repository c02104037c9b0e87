"""The collisionless simulator against kinetic.solve_channel (docs/examples/channel_kinetic_vs_particles.py,
small): the strongly inhomogeneous ``bump`` profile, its wall migration, every bin wall bins included.

Tolerance in standard errors of the ensemble mean (K = 12 members, sample standard deviation): with
6 variables x 12 bins, |z| > 3 is allowed in at most 3 bins (P(|t_11| > 3) = 1.2 %: about 0.9
expected), none above 5, and the mean of z^2 (about 1.2 for t_11) below 1.8.
"""
import importlib.util
import pathlib

import numpy as np
import pytest
from scipy.stats import t as t_dist

ROOT = pathlib.Path(__file__).resolve().parents[1]
K = 12


@pytest.fixture(scope="module")
def bump():
    mp = pytest.MonkeyPatch()
    env = dict(FFS_CH_CASES="bump", FFS_CH_N=250, FFS_CH_K=K, FFS_CH_BINS=12, FFS_CH_WARMUP=8, FFS_CH_SAMPLE=16,
               FFS_CH_YCELLS=100, FFS_CH_VCELLS=256)
    try:
        for k, v in env.items():
            mp.setenv(k, str(v))
        spec = importlib.util.spec_from_file_location("channel_example", ROOT / "docs/examples/channel_kinetic_vs_particles.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        yield mod, mod.results["bump"]
    finally:
        mp.undo()


def test_every_bin_within_the_standard_errors(bump):
    mod, r = bump
    z = np.stack([(r["sim"][v].values - r["kin"][v].values) / r["sem"][v].values for v in mod.VARIABLES])
    assert np.all(np.isfinite(z))
    assert np.sum(np.abs(z) > 3.0) <= 3, np.round(z, 1)
    assert np.max(np.abs(z)) < 5.0, np.round(z, 1)
    expected = t_dist(K - 1).var()
    assert np.mean(z ** 2) < 1.5 * expected, np.mean(z ** 2)


def test_the_wall_migration_is_large_and_resolved(bump):
    """The case is the one the comparison needs: the wall bins hold ten times the centre's density."""
    _, r = bump
    n = r["kin"].density.values
    assert n[0] > 10.0 * n[n.size // 2]
    assert float(r["kin"].density.mean()) == pytest.approx(1.0, rel=1e-12)


def test_the_two_datasets_carry_the_same_cf_attributes():
    """Every variable and coordinate the kinetic Dataset shares with simulate(cfg).profiles has the
    same CF attributes (units, wall_units, long_name, standard_name, bounds)."""
    from ffs import kinetic, particles

    cfg = particles.SimulationConfig(lx=10.0, ly=8.0, lz=10.0, y_boundary="walls", n=50, diameter=0.1,
                                     collisions=False, tau_v=2.0, shear_rate=0.2,
                                     D={"xx": 0.3, "yy": 0.2, "zz": 0.25, "xy": -0.05},
                                     dt=0.1, warmup=1.0, sample=2.0, bins=8, seed=1)
    sim = particles.simulate(cfg, progress=False).profiles
    kin = kinetic.solve_channel(cfg.flow, cfg.tau_v, bins=8, marginal="xyz", gap=cfg.diameter, ly=cfg.ly,
                                n_particles=cfg.n_particles, y_cells=24, v_cells=16)
    shared = sorted(set(kin.variables) & set(sim.variables))
    assert {"counts", "concentration", "density", "mean_vx", "moment_xy", "fluid_D_yy", "y", "y_bounds"} <= set(shared)
    for name in shared:
        own = {k: v for k, v in kin[name].attrs.items() if k != "comment"}
        assert own == sim[name].attrs, name
        assert name.endswith("_bounds") or own["units"] == "1", name
    for name in kin.data_vars:                               # the cell values too
        assert kin[name].attrs["units"] == "1" and kin[name].attrs["wall_units"], name
    assert kin.attrs["Conventions"] == "CF-1.10"
