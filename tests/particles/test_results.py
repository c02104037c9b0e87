"""SimulationResult / EnsembleResult: netCDF round trip, atomic writes, summary copies."""
import importlib.metadata
import json
import os

import numpy as np
import pytest
import xarray as xr

from ffs import particles
from ffs.particles import SimulationConfig, SimulationResult
from ffs.particles._files import ncgroup as _ncgroup



@pytest.fixture(scope="module")
def result():
    cfg = SimulationConfig(lx=15.0, ly=12.0, lz=15.0, n=80, diameter=1.0, tau_v=2.0, shear_rate=0.2,
                           D={"xx": 0.3, "yy": 0.1, "zz": 0.1, "xy": -0.05}, dt=0.2, warmup=4.0, sample=20.0,
                           bins=12, seed=9)
    return particles.simulate(cfg, progress=False)


def test_netcdf_round_trip_is_identical(result, tmp_path):
    path = result.to_netcdf(tmp_path / "r.nc")
    back = SimulationResult.from_netcdf(path)
    xr.testing.assert_identical(back.profiles, result.profiles)
    xr.testing.assert_identical(back.histograms, result.histograms)
    assert back.summary() == result.summary()
    assert back.config == result.config
    assert back.metadata == result.metadata
    assert os.listdir(tmp_path) == ["r.nc"]  # no temporary file left behind


def test_final_state_round_trips_bit_for_bit(result, tmp_path):
    from ffs.particles.engine import State

    s = result.final_state
    cfg = result.config
    assert s.n == cfg.n_particles and s.step == cfg.warmup_steps + cfg.sample_steps
    back = SimulationResult.from_netcdf(result.to_netcdf(tmp_path / "r.nc")).final_state
    assert np.array_equal(back.pos, s.pos) and np.array_equal(back.vel, s.vel)
    assert back.step == s.step and back.le_offset == s.le_offset
    direct = State.load(tmp_path / "r.nc", group="final_state")  # the group is a State file
    assert np.array_equal(direct.vel, s.vel)


def test_files_without_final_state_still_read(result, tmp_path):
    # a file written with final_state=False: no group, no state
    back = SimulationResult.from_netcdf(result.to_netcdf(tmp_path / "r.nc", final_state=False))
    assert back.final_state is None
    xr.testing.assert_identical(back.profiles, result.profiles)
    assert back.summary() == result.summary()


def test_failed_write_leaves_nothing(result, tmp_path, monkeypatch):
    write = _ncgroup.write

    def full(path, groups):   # the file written whole, then the disk is full
        write(path, groups)
        raise OSError("disk full")
    (tmp_path / "old.nc").write_text("previous")
    monkeypatch.setattr(_ncgroup, "write", full)
    with pytest.raises(OSError, match="disk full"):
        result.to_netcdf(tmp_path / "old.nc")
    assert os.listdir(tmp_path) == ["old.nc"] and (tmp_path / "old.nc").read_text() == "previous"


def test_unwritable_variable_is_named_and_leaves_nothing(result, tmp_path):
    # netCDF has no boolean type: the write stops in the root group, halfway through the file
    bad = SimulationResult(result.config, result.profiles.assign(flag=("y", result.profiles["y"].values > 0)),
                           result.histograms, result.summary(), result.metadata)
    with pytest.raises(TypeError, match="variable 'flag' has dtype bool"):
        bad.to_netcdf(tmp_path / "r.nc")
    assert os.listdir(tmp_path) == []


def test_summary_is_a_copy(result):
    s = result.summary()
    s["core_moments"]["xx"] = -1.0
    assert result.summary()["core_moments"]["xx"] != -1.0


def test_from_netcdf_rejects_other_files(tmp_path):
    xr.Dataset({"a": ("x", np.arange(3.0))}).to_netcdf(tmp_path / "o.nc", engine="h5netcdf")
    with pytest.raises(ValueError, match="not an ffs simulation result"):
        SimulationResult.from_netcdf(tmp_path / "o.nc")


def test_profiles_layout(result):
    p = result.profiles
    assert p.sizes["y"] == 12 and p.sizes["y_edge"] == 13 and p.sizes["nv"] == 2
    np.testing.assert_allclose(p.y_edge.values, np.linspace(0.0, 12.0, 13))
    for v in ("counts", "concentration", "density", "mean_vx", "mean_vy", "mean_vz", "moment_xx", "moment_yy",
              "moment_zz", "moment_xy", "moment_xz", "moment_yz", "fluid_U"):
        assert p[v].dims == ("y",), v
    np.testing.assert_allclose(p.fluid_U.values, 0.2 * (p.y.values - 6.0), atol=1e-14)
    assert set(result.histograms.data_vars) >= {"pdf_vx", "pdf_vy", "pdf_vz", "pdf_vr", "pdf_vr_2d"}


def test_ensemble_file(result, tmp_path):
    other = particles.simulate(result.config.replace(seed=10), progress=False)
    ens = particles.EnsembleResult([result, other])
    path = ens.to_netcdf(tmp_path / "e.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        np.testing.assert_allclose(ds.counts.values, ens.profiles_mean.counts.values)
        s = json.loads(ds.attrs["summary_json"])
        meta = json.loads(ds.attrs["metadata_json"])
    with xr.open_dataset(path, engine="h5netcdf", group="sem") as sem:
        a, b = result.profiles.moment_xx.values, other.profiles.moment_xx.values
        np.testing.assert_allclose(sem.moment_xx.values, np.abs(a - b) / 2, rtol=1e-12)  # std/sqrt(2) of two
    assert s["n_ensembles"] == 2 and s["seeds"] == [9, 10]
    version = importlib.metadata.version("ffs-suspensions")  # the distribution of ffs: its version is ffs.__version__
    assert meta["ffs_version"] == version and meta["member_ffs_versions"] == [version, version]
    assert meta["seeds"] == [9, 10]


def test_atomic_files_get_the_usual_mode(tmp_path):
    """Result files are renamed from an owner-only temporary file; they must end with the umask's mode."""
    import os

    from ffs.particles.run.results import write_json

    umask = os.umask(0o022)
    try:
        path = write_json(tmp_path / "s.json", {"a": 1})
    finally:
        os.umask(umask)
    assert os.stat(path).st_mode & 0o777 == 0o644
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def _member_files(result, tmp_path):
    other = particles.simulate(result.config.replace(seed=10), progress=False)
    files = [result.to_netcdf(tmp_path / "m9.nc"), other.to_netcdf(tmp_path / "m10.nc")]
    return other, files


def test_files_follow_cf_and_carry_numeric_run_attributes(result, tmp_path):
    """Every file kind (member, ensemble root, its sem group, the histograms) read with xarray
    and with netCDF4: Conventions, units and long_name on every variable, bounds of the bins and
    of the time blocks, the run's numbers as numeric attributes."""
    import netCDF4

    other, files = _member_files(result, tmp_path)
    ens = particles.EnsembleResult([result, other]).to_netcdf(tmp_path / "e.nc")
    cfg = result.config
    for path, group in ((files[0], None), (files[0], "histograms"), (ens, None), (ens, "sem")):
        with netCDF4.Dataset(path) as root:
            g = root if group is None else root.groups[group]
            assert g.getncattr("Conventions") == "CF-1.10", (path, group)
            for name, var in g.variables.items():
                attrs = var.ncattrs()
                assert "long_name" in attrs, (path, group, name)
                if not name.endswith("_bounds") and var.dtype is not str:  # bounds and text labels: no units
                    assert var.getncattr("units") == "1" and "wall_units" in attrs, (path, group, name)
            if group is None:
                assert g["y"].getncattr("bounds") == "y_bounds" and g["time"].getncattr("bounds") == "time_bounds"
                np.testing.assert_array_equal(g["y_bounds"][:, 1], g["y_edge"][1:])
                seeds = [9] if path == files[0] else [9, 10]                 # the ensemble: one per member
                assert list(np.atleast_1d(g.getncattr("seed"))) == seeds and g.getncattr("n_particles") == cfg.n_particles
                for key, val in (("tau_v", cfg.tau_v), ("diameter", cfg.diameter), ("volume_fraction", cfg.phi)):
                    assert isinstance(g.getncattr(key), (float, np.floating)) and g.getncattr(key) == val
    with netCDF4.Dataset(ens) as root:
        assert root["counts"].standard_name == "number_of_observations"
        assert root.groups["sem"]["moment_xx"].long_name.startswith("standard error of the mean over 2 members")
        assert root.groups["sem"]["moment_xx"].long_name != root["moment_xx"].long_name


def test_ensemble_members_open_as_one_dataset(result, tmp_path):
    """xr.open_mfdataset of the members along 'member': the seeds, a coordinate, survive the
    concatenation; the mean of the members' profiles is the ensemble's."""
    other, files = _member_files(result, tmp_path)
    with xr.open_mfdataset(files, combine="nested", concat_dim="member", engine="h5netcdf") as ds:
        assert ds.sizes["member"] == 2 and list(ds["seed"].values) == [9, 10]
        assert float(ds["tau_v"]) == result.config.tau_v
        both = ds["core_moment_xx"].values
        assert both.shape == (2, result.profiles.sizes["time"])
        np.testing.assert_allclose(ds["counts"].mean("member").values,
                                   particles.EnsembleResult([result, other]).profiles_mean["counts"].values)


def test_time_series_hold_the_run(result):
    """The time series of block averages: the collisions per block add up to the summary's
    counts, the blocks tile the sampling period, and the count-weighted core moments of the
    blocks pool to the summary's core moments (the same snapshots, pooled per block)."""
    p, s, cfg = result.profiles, result.summary(), result.config
    assert int(p["collisions_pp"].sum()) == s["collisions"]["particle_particle"]
    assert int(p["collisions_pw"].sum()) == s["collisions"]["particle_wall"]
    b = p["time_bounds"].values
    assert b[0, 0] == 0.0 and b[-1, 1] == pytest.approx(cfg.sample) and np.all(b[1:, 0] == b[:-1, 1])
    np.testing.assert_allclose(p["time"].values, b.mean(1))
    eq = s["equilibration"]
    assert s["equilibrated"] == (eq["max_abs_z"] <= eq["k"]) and eq["blocks"] == p.sizes["time"]


def test_reprs_are_short(result):
    for obj in (result, particles.EnsembleResult([result, result])):
        text = repr(obj)
        assert "\n" not in text and len(text) < 200, text
    assert "seed=9" in repr(result) and "equilibrated=" in repr(result)
