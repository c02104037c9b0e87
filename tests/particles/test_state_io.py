"""State.save / State.load: a run interrupted, written out and resumed gives the bits of an
uninterrupted run; bad files are refused with the variable and the file named."""
import importlib.metadata
import os
import pickle

import numpy as np
import pytest
import xarray as xr

from ffs.particles._files import ncgroup as _ncgroup
from ffs.particles.engine import EngineParams, Flow, State, Stepper, advance, initial_state, read_state_file


def _system(ybc, g=0.0):
    """About 300 spheres with forcing, drag, mean shear and inelastic collisions."""
    p = EngineParams(lx=40.0, ly=20.0, lz=30.0, diameter=1.5, tau_v=8.0, dt=0.5, y_boundary=ybc,
                     shear_rate=g, seed=77, restitution=0.95)
    D = np.array([[0.4, -0.1, 0.0], [-0.1, 0.2, 0.05], [0.0, 0.05, 0.3]])
    tab = Flow.uniform(p.ly, 0.02 if ybc == "walls" else g, D)
    return p, tab, initial_state(p, tab, 300)


@pytest.mark.parametrize("ybc, g", [("walls", 0.0), ("lees-edwards", 0.05)])
def test_saved_and_loaded_run_continues_bit_for_bit(ybc, g, tmp_path):
    p, tab, s0 = _system(ybc, g)
    a, ca = advance(s0, p, tab, 40)                      # run A: uninterrupted
    stepper = Stepper(p, tab)
    b1, cb1 = stepper.advance(s0, 20)                    # run B: 20 steps, save, load, 20 more
    path = b1.save(tmp_path / "state.nc", params=p, flow=tab)
    loaded = State.load(path, params=p, flow=tab)
    np.testing.assert_array_equal(loaded.pos, b1.pos)
    np.testing.assert_array_equal(loaded.vel, b1.vel)
    assert loaded.step == 20 and loaded.le_offset == b1.le_offset
    b2, cb2 = Stepper(p, tab).advance(loaded, 20)        # a fresh process would have a fresh Stepper
    assert ca[0] > 0                                     # collisions did happen
    assert np.array_equal(a.pos, b2.pos) and np.array_equal(a.vel, b2.vel)
    assert a.step == b2.step == 40 and a.le_offset == b2.le_offset
    np.testing.assert_array_equal(ca, cb1 + cb2)
    if ybc == "lees-edwards":
        assert 0.0 < b1.le_offset < p.lx
    assert os.listdir(tmp_path) == ["state.nc"]          # no temporary file left behind


def test_file_holds_params_tables_and_version(tmp_path):
    p, tab, s0 = _system("lees-edwards", 0.05)
    s0.save(tmp_path / "s.nc", params=p, flow=tab)
    state, params, flow = read_state_file(tmp_path / "s.nc")
    assert params == p and isinstance(flow, Flow) and flow.same_tables(tab)
    assert all(np.array_equal(a, b) for a, b in zip(flow.tables(), tab.tables()))
    with xr.open_dataset(tmp_path / "s.nc", engine="h5netcdf") as ds:
        assert ds.attrs["ffs_version"] == importlib.metadata.version("ffs-suspensions")
        assert ds.pos.dtype == ds.vel.dtype == np.float64
    # only the state: no params, no tables
    s0.save(tmp_path / "bare.nc")
    state, params, flow = read_state_file(tmp_path / "bare.nc")
    assert params is None and flow is None and np.array_equal(state.vel, s0.vel)
    # threads change no number and may differ; any other field may not
    State.load(tmp_path / "s.nc", params=EngineParams(**{**_fields(p), "threads": 2}))
    with pytest.raises(ValueError, match="seed"):
        State.load(tmp_path / "s.nc", params=EngineParams(**{**_fields(p), "seed": 78}))
    with pytest.raises(ValueError, match="table_knots"):
        State.load(tmp_path / "s.nc", flow=Flow.uniform(p.ly, 0.0, np.eye(3)))
    # the tables alone serve as well as the Flow
    State.load(tmp_path / "s.nc", params=p, flow=tab.tables())


def _fields(p):
    return {f: getattr(p, f) for f in p.__dataclass_fields__}


def test_pickled_state_stays_read_only():
    from ffs import particles

    assert particles.State is State
    _, _, s0 = _system("walls")
    s = pickle.loads(pickle.dumps(s0))
    assert np.array_equal(s.pos, s0.pos) and s.step == s0.step
    with pytest.raises(ValueError):
        s.vel[0, 0] = 1.0


def _good():
    return State(np.full((4, 3), 0.5), np.zeros((4, 3)), 7, 0.25).to_dataset()


def _write(ds, path):
    ds.to_netcdf(path, engine="h5netcdf")
    return path


@pytest.mark.parametrize("change, match", [
    (lambda ds: ds.drop_vars("vel"), r"'vel' is missing"),
    (lambda ds: ds.drop_vars("step"), r"'step' is missing"),
    (lambda ds: ds.isel(component=[0, 1]), r"'pos' must have shape \(N, 3\)"),
    (lambda ds: ds.assign(vel=(("other", "component"), ds.vel.values[:2])), r"'vel' must have the shape of pos"),
    (lambda ds: ds.assign(vel=ds.vel.astype(np.float32)), r"'vel' must be float64"),
    (lambda ds: ds.assign(step=ds.step.astype(np.float64)), r"'step' must be an integer"),
    (lambda ds: ds.assign(le_offset=-ds.le_offset), r"'le_offset' must be a finite"),
    (lambda ds: ds.assign_attrs(format="something else"), r"is not an ffs particle state"),
    (lambda ds: ds.assign_attrs(params_json='{"lx": 1.0}'), r"'params_json' is not valid"),
])
def test_bad_files_are_refused_naming_variable_and_file(change, match, tmp_path):
    path = _write(change(_good()), tmp_path / "bad.nc")
    with pytest.raises(ValueError, match=match) as err:
        State.load(path)
    assert "bad.nc" in str(err.value)


def test_not_a_netcdf_file_and_missing_file(tmp_path):
    (tmp_path / "text.nc").write_text("not netCDF")
    with pytest.raises(ValueError, match="text.nc.*not a readable netCDF-4"):
        State.load(tmp_path / "text.nc")
    with pytest.raises(FileNotFoundError, match="none.nc"):
        State.load(tmp_path / "none.nc")
    _write(_good(), tmp_path / "ok.nc")
    with pytest.raises(ValueError, match="group 'final_state'"):
        State.load(tmp_path / "ok.nc", group="final_state")


def test_failed_save_leaves_nothing(tmp_path, monkeypatch):
    write = _ncgroup.write

    def full(path, groups):   # the file written whole, then the disk is full
        write(path, groups)
        raise OSError("disk full")
    (tmp_path / "old.nc").write_text("previous")
    monkeypatch.setattr(_ncgroup, "write", full)
    with pytest.raises(OSError, match="disk full"):
        State(np.zeros((2, 3)), np.zeros((2, 3))).save(tmp_path / "old.nc")
    assert os.listdir(tmp_path) == ["old.nc"] and (tmp_path / "old.nc").read_text() == "previous"
