"""The netCDF groups written without xarray (ffs.particles._files.ncgroup) against xarray's own writer.

The oracle is xarray's ``Dataset.to_netcdf`` (engine netcdf4): the same groups written by both
must have the same payload checksum (ffs.particles._files.integrity: every dataset's dtype, shape and
values and every attribute, over all groups) and read back identical.
"""
import subprocess
import sys

import h5py
import numpy as np
import pytest
import xarray as xr

from ffs import particles
from ffs.particles import EnsembleResult, SimulationConfig
from ffs.particles._files import integrity as _integrity
from ffs.particles._files import ncgroup as _ncgroup
from ffs.particles._files.ncgroup import Group


@pytest.fixture(scope="module")
def results():
    cfg = SimulationConfig(lx=15.0, ly=12.0, lz=15.0, n=60, diameter=1.0, tau_v=2.0, shear_rate=0.2,
                           D={"xx": 0.3, "yy": 0.1, "zz": 0.1, "xy": -0.05}, dt=0.2, warmup=2.0, sample=8.0,
                           bins=8, seed=4)
    return [particles.simulate(cfg.replace(seed=s), progress=False) for s in (4, 5)]


def _digest(path):
    with h5py.File(path, "r") as f:
        return _integrity._digest(f, str(path))


def _through_xarray(path, groups):
    for k, (name, g) in enumerate(groups.items()):
        g.to_xarray().to_netcdf(path, mode="a" if k else "w", engine="netcdf4", group=name or None)
    return path


def _both(tmp_path, groups):
    ours = tmp_path / "ours.nc"
    _ncgroup.write(ours, groups)
    return _digest(ours), _digest(_through_xarray(tmp_path / "xarray.nc", groups))


def test_result_file_is_xarrays(results, tmp_path):
    # profiles with scalar run coordinates and bounds, histograms with text coordinates, the
    # final state and the flow tables (float variables without _FillValue)
    groups = results[0]._groups()
    assert list(groups) == ["", "histograms", "final_state", "flow"]
    ours, theirs = _both(tmp_path, groups)
    assert ours == theirs


def test_ensemble_file_is_xarrays(results, tmp_path):
    ours, theirs = _both(tmp_path, EnsembleResult(results)._groups())
    assert ours == theirs


def test_state_file_is_xarrays(results, tmp_path):
    res = results[0]
    params = res.config.engine_params
    ours, theirs = _both(tmp_path, {"": res.final_state.to_group(params, res.config.flow)})
    assert ours == theirs


def test_coordinates_attributes_are_xarrays(tmp_path):
    # an auxiliary coordinate of a data variable's dimensions goes to that variable's
    # "coordinates", one of no variable's dimensions to the group's; an explicit one is kept
    g = Group({"title": "t", "levels": np.array([1, 2], dtype=np.int32), "names": ["a", "b"]})
    g.add("x", "x", np.arange(3.0), coord=True).add("x_label", "x", np.array(["p", "q", "r"]), coord=True)
    g.add("grid", ("x", "w"), np.ones((3, 2), dtype=np.float32), coord=True)
    g.add("scalar", (), np.int64(7), coord=True).add("u", "x", np.arange(3, dtype=np.uint16))
    g.add("v", ("x", "w"), np.zeros((3, 2)), {"coordinates": "scalar"})
    g.add("nofill", "x", np.array([1.0, np.nan, 3.0]), fill=False)
    ours, theirs = _both(tmp_path, {"": g, "inner": Group().add("z", "z", np.arange(2.0), coord=True)})
    assert ours == theirs
    with xr.open_dataset(tmp_path / "ours.nc", engine="h5netcdf") as back:
        # (reading moves the explicit "coordinates" of v into the coordinates)
        xr.testing.assert_identical(back.drop_vars("v"), g.to_xarray().drop_vars("v"))
        assert back["nofill"].encoding.get("_FillValue") is None and np.isnan(back["nofill"].values[1])


def test_from_xarray_round_trips(results):
    ds = results[0].profiles
    xr.testing.assert_identical(Group.from_xarray(ds).to_xarray(), ds)
    state = results[0].final_state.to_dataset()
    back = Group.from_xarray(state)
    assert not back["pos"].fill and back.attrs == state.attrs


def test_bad_groups_are_refused_by_name(tmp_path):
    g = Group()
    g.add("a", "x", np.zeros(3))
    with pytest.raises(ValueError, match="variable 'b': dimension 'x' has size 4 here and 3"):
        g.add("b", "x", np.zeros(4))
    with pytest.raises(ValueError, match="variable 'c': 2 dimension names"):
        g.add("c", ("x", "w"), np.zeros(3))
    with pytest.raises(ValueError, match=r"both groups hold the variables \['a'\]"):
        g.merge(Group().add("a", "x", np.ones(3)))
    for attrs, match in (({"flag": True}, "attribute 'flag' is a bool"), ({"d": {}}, "attribute 'd' is a dict")):
        with pytest.raises(TypeError, match=match):
            _ncgroup.write(tmp_path / "bad.nc", {"": Group(attrs)})
    with pytest.raises(TypeError, match="group 'g', variable 'when' has dtype datetime64"):
        _ncgroup.write(tmp_path / "bad.nc", {"": g, "g": Group().add("when", "t", np.array(["2026"], "M8[D]"))})


def test_a_run_and_its_file_import_no_xarray_or_dask(tmp_path):
    """simulate() and SimulationResult.to_netcdf() use neither (their imports cost a run about
    1.5 s); the file reads back through xarray."""
    code = ("import sys\n"
            "from ffs.particles import SimulationConfig, simulate\n"
            "cfg = SimulationConfig(lx=15.0, ly=12.0, lz=15.0, n=40, diameter=1.0, tau_v=2.0, dt=0.2,"
            " D={'xx': 0.3, 'yy': 0.1, 'zz': 0.1}, warmup=1.0, sample=2.0, bins=6, seed=1)\n"
            f"simulate(cfg, progress=False).to_netcdf({str(tmp_path / 'r.nc')!r})\n"
            "print(sorted(m for m in ('xarray', 'pandas', 'dask', 'distributed') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"
    back = particles.SimulationResult.from_netcdf(tmp_path / "r.nc")
    assert back.profiles["counts"].sum() > 0


def test_result_datasets_are_built_once_and_written_as_changed(results, tmp_path):
    res = particles.simulate(results[0].config, progress=False)
    assert res.profiles is res.profiles                          # built at the first access, then kept
    res.profiles = res.profiles.assign(extra=("y", np.arange(res.profiles.sizes["y"], dtype=np.int64)))
    back = particles.SimulationResult.from_netcdf(res.to_netcdf(tmp_path / "r.nc"))
    xr.testing.assert_identical(back.profiles, res.profiles)
