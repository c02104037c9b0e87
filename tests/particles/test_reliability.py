"""Reliability of runs and files: no stale result, no false "finished", no traceback on bad input,
no file that makes a reader open another file.

Independent references: the bytes of the profile files written here, the SHA-256 computed by
hashlib over the same bytes, the HDF5 layout read with h5py (offsets of a dataset's data), a
second lock taken on the lock file with filelock itself, and the engine's own Cholesky factor
(L L^T against D). Every simulation is 40 particles for 30 steps.
"""
import json
import os

import h5py
import numpy as np
import pytest
from filelock import FileLock

from ffs import particles
from ffs.particles import ConfigError, SimulationConfig, SimulationResult
from ffs.batch import outputs
from ffs.particles.engine import params
from ffs.batch import tasks as runner
from ffs.particles._files.integrity import CHECKSUM_ATTR, IntegrityError, seal, verify
from ffs.particles._files.io import atomic_write
from ffs.flow.couette import couette_profile
from ffs.flow.profiles import Flow
from ffs.runs import run_config

LY = 12.0
BASE = dict(lx=15.0, ly=LY, lz=15.0, n=40, diameter=1.0, tau_v=2.0, dt=0.2, warmup=2.0, sample=4.0, seed=3, bins=6)
CONFIG = SimulationConfig(**BASE, shear_rate=0.1, D={"xx": 0.2, "yy": 0.1, "zz": 0.1})


def write_profile(path, u_scale=1.0, header="y,U,D_xx,D_yy,D_zz,D_xy"):
    y = np.linspace(0.0, LY, 5)
    rows = [f"{v:.17g},{u_scale * 0.1 * (v - LY / 2):.17g},0.2,0.1,0.1,0.0" for v in y]
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


def profile_config(profile):
    return SimulationConfig(**BASE, profile=str(profile))


# ---------------------------------------------------------------- a changed profile is a changed run
def test_a_changed_profile_file_is_not_finished(tmp_path):
    prof = write_profile(tmp_path / "prof.csv")
    task = runner.Task(profile_config(prof), tmp_path / "run.nc")
    assert [o.status for o in runner.run_tasks([task], progress=False)] == ["ran"]
    assert runner.is_finished(runner.Task(profile_config(prof), task.path))
    write_profile(prof, u_scale=2.0)                       # U doubled, path unchanged
    changed = runner.Task(profile_config(prof), task.path)
    assert not runner.is_finished(changed)
    assert [o.status for o in runner.run_tasks([changed], progress=False)] == ["ran"]
    wall_u = SimulationResult.from_netcdf(task.path).config.flow.mean_velocity(0.0)
    assert float(wall_u) == pytest.approx(2.0 * 0.1 * (0.0 - LY / 2), rel=1e-12)


# ---------------------------------------------------------------- a result reads itself only
def test_loading_a_result_opens_no_other_file(tmp_path):
    prof = write_profile(tmp_path / "prof.csv")
    cfg = profile_config(prof)
    res = particles.simulate(cfg, progress=False)
    res.to_netcdf(tmp_path / "r.nc")
    prof.write_text("secret-first-line: not a profile\n")     # the profile path now names another file
    back = SimulationResult.from_netcdf(tmp_path / "r.nc")
    assert back.config.flow.same_tables(cfg.flow) and back.config.profile == str(prof)
    os.remove(prof)
    assert SimulationResult.from_netcdf(tmp_path / "r.nc").config.flow.same_tables(cfg.flow)


@pytest.mark.parametrize("config_toml", ["/etc/hostname", '[fluid]\nprofile = "/dev/zero"\n'])
def test_paths_inside_a_result_are_never_opened(tmp_path, config_toml):
    res = particles.simulate(CONFIG, progress=False)
    path = res.to_netcdf(tmp_path / "r.nc")
    with h5py.File(path, "r+") as f:
        f.attrs["config_toml"] = config_toml
    seal(path)                                 # a consistent, crafted file
    with pytest.raises(ValueError, match="r.nc") as err:
        SimulationResult.from_netcdf(path)
    assert "secret" not in str(err.value)


def test_external_links_are_refused_in_results_and_profiles(tmp_path):
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["U"] = np.zeros(3)
    res = particles.simulate(CONFIG, progress=False)
    path = res.to_netcdf(tmp_path / "r.nc")
    with h5py.File(path, "r+") as f:
        f["histograms"]["leak"] = h5py.ExternalLink(str(other), "/U")
    with pytest.raises(ValueError, match="link to another file"):
        SimulationResult.from_netcdf(path)
    prof = tmp_path / "prof.nc"
    with h5py.File(prof, "w") as f:
        for name in ("y", "D_xx", "D_yy", "D_zz", "D_xy"):
            f[name] = np.linspace(0.0, LY, 3) if name == "y" else np.full(3, 0.1)
        f["U"] = h5py.ExternalLink(str(other), "/U")
    with pytest.raises(ConfigError, match=r"\[fluid\] profile: .*link to another file"):
        profile_config(prof)


# ---------------------------------------------------------------- damaged files and summaries
def _data_offset(path, name):
    with h5py.File(path, "r") as f:
        return f[name].id.get_offset(), f[name].id.get_storage_size()


def test_a_zeroed_block_is_detected_and_redone(tmp_path):
    task = runner.Task(CONFIG, tmp_path / "m.nc")
    runner.run_tasks([task], progress=False)
    start, size = _data_offset(task.path, "final_state/pos")
    assert size >= 40 * 3 * 8 and start is not None
    data = bytearray(open(task.path, "rb").read())
    data[start:start + 640] = bytes(640)                 # 640 bytes of positions zeroed
    open(task.path, "wb").write(bytes(data))
    assert runner.stored_hash(task.path) == task.sha256  # the metadata is intact ...
    with pytest.raises(IntegrityError, match="m.nc.*checksum does not match"):
        SimulationResult.from_netcdf(task.path)
    assert not runner.is_finished(task)                  # ... but the payload is not
    assert [o.status for o in runner.run_tasks([task], progress=False)] == ["ran"]
    assert verify(task.path) and runner.is_finished(task)


def test_the_checksum_is_the_sha256_of_the_payload(tmp_path):
    path = particles.simulate(CONFIG, progress=False).to_netcdf(tmp_path / "r.nc")
    with h5py.File(path, "r") as f:
        stored = f.attrs[CHECKSUM_ATTR]
    assert verify(path) == stored and len(stored) == 64
    with h5py.File(path, "r+") as f:                     # one changed summary value: another digest
        s = json.loads(f.attrs["summary_json"])
        s["particle_steps"] += 1
        f.attrs["summary_json"] = json.dumps(s)
    with pytest.raises(IntegrityError, match="checksum does not match"):
        verify(path)


@pytest.mark.parametrize("damage", ["missing", "garbage", "other"])
def test_a_missing_or_damaged_summary_is_written_again(tmp_path, damage):
    task = runner.Task(CONFIG, tmp_path / "m.nc", case="c", member=0)
    runner.run_tasks([task], progress=False)
    good = json.loads(open(task.summary_path).read())
    assert good["case"] == "c"
    if damage == "missing":
        os.remove(task.summary_path)
    else:
        open(task.summary_path, "w").write("{" if damage == "garbage" else '{"core_moments": 1}')
    assert [o.status for o in runner.run_tasks([task], progress=False)] == ["kept"]
    assert json.loads(open(task.summary_path).read()) == good


# ---------------------------------------------------------------- output folders
def test_a_second_run_into_a_locked_folder_is_refused(tmp_path):
    task = runner.Task(CONFIG, tmp_path / "out" / "m.nc")
    os.makedirs(tmp_path / "out")
    with FileLock(str(tmp_path / "out" / outputs.LOCK_NAME), timeout=0):
        with pytest.raises(outputs.OutputBusyError, match=str(tmp_path / "out")):
            runner.run_tasks([task], progress=False)
    assert not os.path.exists(task.path)
    assert [o.status for o in runner.run_tasks([task], progress=False)] == ["ran"]


def test_stale_temporaries_are_removed_and_others_kept(tmp_path):
    stale = [tmp_path / ".m.nc.abcd1234.tmp", tmp_path / ".m.summary.json.x_Y9zzzz.tmp"]
    keep = [tmp_path / ".n.nc.abcd1234.tmp", tmp_path / "m.nc.abcd1234.tmp", tmp_path / "notes.txt"]
    for p in stale + keep:
        p.write_bytes(b"x" * 100)
    runner.run_tasks([runner.Task(CONFIG, tmp_path / "m.nc")], progress=False)
    assert not any(p.exists() for p in stale) and all(p.exists() for p in keep)


def test_atomic_write_never_follows_a_planted_temporary(tmp_path):
    target = tmp_path / "victim.txt"
    target.write_text("keep")
    path = tmp_path / "r.json"
    for i in range(20):  # whatever name it picks, it is a new file (O_EXCL), not the link
        os.symlink(target, tmp_path / f".r.json.{i:08d}.tmp")
    atomic_write(path, lambda tmp: open(tmp, "w").write("new"))
    assert target.read_text() == "keep" and path.read_text() == "new"


def test_output_paths_are_checked_before_work(tmp_path):
    (tmp_path / "file").write_text("x")
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.to_toml())
    with pytest.raises(ValueError, match="is a file, not a folder"):
        run_config(str(cfg), str(tmp_path / "file"), echo=lambda s: None)
    os.makedirs(tmp_path / "out" / "c.nc")
    with pytest.raises(ValueError, match="is a folder"):
        runner.run_tasks([runner.Task(CONFIG, tmp_path / "out" / "c.nc")], progress=False)


# ---------------------------------------------------------------- configuration files
def test_a_path_with_an_equals_sign_is_a_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "run=1.toml").write_text(CONFIG.to_toml())
    assert SimulationConfig.from_toml("run=1.toml") == CONFIG
    assert SimulationConfig.from_toml(CONFIG.to_toml()) == CONFIG
    assert SimulationConfig.from_toml_text(CONFIG.to_toml()) == CONFIG
    with pytest.raises(ConfigError, match="cannot read the configuration file 'n = 5'"):
        SimulationConfig.from_toml("n = 5")


def test_unreadable_configuration_files_are_named(tmp_path):
    bad = tmp_path / "latin.toml"
    bad.write_bytes(CONFIG.to_toml().encode() + b"# caf\xe9\n")
    with pytest.raises(ConfigError, match="latin.toml.*not UTF-8"):
        SimulationConfig.from_toml(bad)
    deep = tmp_path / "deep.toml"
    deep.write_text("[box]\nlx = " + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(ConfigError, match="deep.toml"):
        SimulationConfig.from_toml(deep)


# ---------------------------------------------------------------- bounds, before any work
BOUND_CASES = [
    (dict(tau_v=1e-200, profile="couette"), r"\[fluid\] tau_v"),
    (dict(tau_v=1e200, profile="couette"), r"\[fluid\] tau_v"),
    (dict(dt=1e-308), r"\[run\] dt"),
    (dict(volume_fraction=1e-120, diameter=1e-120), r"\[particles\] diameter"),
    (dict(volume_fraction=0.3, diameter=1e-5), r"\[particles\] volume_fraction"),
    (dict(bins=2 * 10 ** 9), r"\[output\] bins"),
    (dict(hist_bins=2 * 10 ** 9), r"\[output\] hist_bins"),
    (dict(core_bins=2 ** 63 - 1), r"\[output\] core_bins"),
    (dict(diameter=5e-324), r"\[particles\] diameter"),
    (dict(lx=2.0), r"\[box\] lx"),
    (dict(D={"xx": 1e200, "yy": 1.0, "zz": 1.0}), r"\[fluid\] D"),
    (dict(shear_rate=1e300), r"\[fluid\] shear_rate"),
    (dict(lx=1e300), r"\[box\] lx"),
    (dict(threads=10 ** 6), r"\[run\] threads"),
]


@pytest.mark.parametrize("change, field", BOUND_CASES)
def test_numeric_extremes_are_config_errors(change, field):
    kw = {**BASE, "D": {"xx": 0.2, "yy": 0.1, "zz": 0.1}, **change}
    if "profile" in change:
        kw.pop("D")
    if "volume_fraction" in change:
        kw.pop("n")
    with pytest.raises(ConfigError, match=field):
        SimulationConfig(**kw)


def test_the_smallest_period_the_check_accepts_runs():
    cfg = SimulationConfig(lx=2.00001, ly=10.0, lz=2.00001, n=1, diameter=1.0, tau_v=1.0, D={}, turbulence=False,
                           collisions=False, dt=0.1, warmup=0.0, sample=0.5)
    assert particles.simulate(cfg, progress=False).summary()["particle_steps"] == 5


# ---------------------------------------------------------------- profiles
def test_a_netcdf3_profile_is_read(tmp_path):
    import scipy.io

    y = np.linspace(0.0, LY, 5)
    with scipy.io.netcdf_file(tmp_path / "p3.nc", "w") as f:
        f.createDimension("y", y.size)
        for name, vals in {"y": y, "U": 0.1 * (y - LY / 2), "D_xx": 0.2 + 0 * y, "D_yy": 0.1 + 0 * y,
                           "D_zz": 0.1 + 0 * y, "D_xy": 0 * y}.items():
            f.createVariable(name, "d", ("y",))[:] = vals
    cfg = profile_config(tmp_path / "p3.nc")
    assert float(cfg.flow.mean_velocity(LY)) == pytest.approx(0.1 * LY / 2, rel=1e-12)
    (tmp_path / "junk.nc").write_bytes(b"GIF89a" + bytes(100))
    with pytest.raises(ConfigError, match="junk.nc.*not a netCDF file"):
        profile_config(tmp_path / "junk.nc")


def test_profile_columns_twice_and_huge_values_are_refused(tmp_path):
    text = write_profile(tmp_path / "p.csv").read_text()
    lines = text.splitlines()   # every column there, and U a second time with other values
    (tmp_path / "twice.csv").write_text("\n".join([lines[0] + ",U"] + [ln + ",7.0" for ln in lines[1:]]) + "\n")
    with pytest.raises(ConfigError, match=r"\['U'\] appear more than once"):
        profile_config(tmp_path / "twice.csv")
    (tmp_path / "p.csv").write_text(text.replace("0.2,", "1e200,"))
    with pytest.raises(ConfigError, match="column D_xx is larger than 1e100"):
        profile_config(tmp_path / "p.csv")


def test_a_long_profile_is_refused_quickly(tmp_path):
    import time

    rows = params.BOUNDS["profile_rows"] + 1
    y = np.linspace(0.0, LY, rows)
    with open(tmp_path / "long.csv", "w") as fh:
        fh.write("y,U,D_xx,D_yy,D_zz,D_xy\n")
        fh.writelines(f"{v!r},0,0.1,0.1,0.1,0\n" for v in y)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="long.csv.*more than 20000 rows"):
        profile_config(tmp_path / "long.csv")
    assert time.perf_counter() - t0 < 2.0


@pytest.mark.parametrize("tau_v", [1.0, 100.0, 1000.0])
def test_the_packaged_flow_at_33_points_passes_and_the_engine_factor_agrees(tau_v):
    from ffs.particles._kernels.kicks import _chol3_psd

    p = couette_profile(tau_v, n_points=33)
    flow = Flow.from_arrays(**{k: p[k] for k in ("y", "U", "D_xx", "D_yy", "D_zz", "D_xy")}, ly=p["y"][-1])
    y = np.linspace(0.0, p["y"][-1], 4001)
    d = flow.diffusion(y)
    scale = np.max(np.abs(d))
    worst = 0.0
    for m in d:   # the covariance the engine draws, L L^T, differs from D by < 1e-8 max|D|
        l00, l10, l11, l20, l21, l22 = _chol3_psd(m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2])
        L = np.array([[l00, 0, 0], [l10, l11, 0], [l20, l21, l22]])
        worst = max(worst, float(np.max(np.abs(L @ L.T - m))))
    assert worst < 1e-8 * scale
    with pytest.raises(ValueError, match="not positive semi-definite"):   # a real violation still fails
        Flow.uniform(10.0, D={"xx": 1.0, "yy": 1.0, "xy": 1.0 + 1e-7})
