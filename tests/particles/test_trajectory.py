"""GSD trajectories of simulate(cfg, trajectory=PATH): the field, the frames against states of
independent runs, HOOMD's box convention (by hand, and with freud when it is installed), the
last frame bit for bit, the size announced before a large run, and nothing under the final
name before the last frame."""
import os
import warnings

import gsd.hoomd
import numpy as np
import pytest

from ffs.particles import ConfigError, SimulationConfig, simulate
from ffs.particles.run import trajectory as traj

BASE = dict(lx=12.0, ly=8.0, lz=10.0, n=60, diameter=1.0, tau_v=2.0, shear_rate=0.2,
            D={"xx": 0.2, "yy": 0.1, "zz": 0.1}, dt=0.05, warmup=0.5, sample=1.45, sample_every=4, seed=5)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10", np.bool_(True)])
def test_trajectory_every_must_be_an_integer_of_at_least_one(bad):
    with pytest.raises(ConfigError, match=r"^\[output\] trajectory_every: "):
        SimulationConfig(**BASE, trajectory_every=bad)
    cfg = SimulationConfig(**BASE, trajectory_every=np.int64(7))
    assert cfg.trajectory_every == 7 and type(cfg.trajectory_every) is int
    assert SimulationConfig.from_toml_text(cfg.to_toml()) == cfg


@pytest.mark.parametrize("text", ["0", "-3", "2.5", "true", '"10"'])
def test_trajectory_every_in_a_file(text):
    toml = SimulationConfig(**BASE, trajectory_every=7).to_toml().replace("trajectory_every = 7",
                                                                         f"trajectory_every = {text}")
    with pytest.raises(ConfigError, match=r"^\[output\] trajectory_every: "):
        SimulationConfig.from_toml_text(toml)


def test_a_trajectory_needs_its_field_and_a_folder_before_any_work(tmp_path):
    with pytest.raises(ValueError, match=r"\[output\] trajectory_every"):
        simulate(SimulationConfig(**BASE), progress=False, trajectory=tmp_path / "t.gsd")
    with pytest.raises(ValueError, match="existing folder"):
        simulate(SimulationConfig(**BASE, trajectory_every=5), progress=False, trajectory=tmp_path / "no" / "t.gsd")
    assert os.listdir(tmp_path) == []


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    cfg = SimulationConfig(**BASE, trajectory_every=6)   # 29 sampling steps: frames at 0, 6, ..., 24 and 29
    path = tmp_path_factory.mktemp("traj") / "run.gsd"
    res = simulate(cfg, progress=False, trajectory=path)
    with gsd.hoomd.open(str(path)) as f:
        frames = list(f)
    return cfg, res, path, frames


def test_frames_are_the_states_of_independent_runs(run):
    """Frame j is the state of a run (no trajectory) that samples for the frame's offset:
    counter-based random numbers make it the same path."""
    cfg, res, path, frames = run
    offsets = [0, 6, 12, 18, 24, 29]
    assert list(traj.frame_offsets(cfg)) == offsets and len(frames) == len(offsets)
    start = cfg.warmup_steps
    assert [int(f.configuration.step) for f in frames] == [start + o for o in offsets]
    plain = cfg.replace(trajectory_every=None)
    for j in (1, 4):
        other = simulate(plain.replace(sample=offsets[j] * cfg.dt), progress=False).final_state
        assert np.array_equal(frames[j].log["particles/ffs/position"], other.pos)
        assert np.array_equal(frames[j].log["particles/ffs/velocity"], other.vel)
    ref = simulate(plain, progress=False)     # the cut chunks leave every bit of the result
    assert np.array_equal(ref.final_state.pos, res.final_state.pos)
    assert np.array_equal(ref.profiles["moment_xx"].values, res.profiles["moment_xx"].values, equal_nan=True)
    for j, f in enumerate(frames):
        assert f.log["ffs/time"][0] == f.configuration.step * cfg.dt
        assert f.log["ffs/sampling_time"][0] == offsets[j] * cfg.dt


def test_last_frame_is_the_final_state_bit_for_bit(run):
    cfg, res, path, frames = run
    last, state = frames[-1], res.final_state
    assert last.configuration.step == state.step
    assert np.array_equal(last.log["particles/ffs/position"], state.pos)       # float64, engine coordinates
    assert np.array_equal(last.log["particles/ffs/velocity"], state.vel)
    centre = np.array([cfg.lx, cfg.ly, cfg.lz]) / 2.0
    assert last.particles.position.dtype == np.float32
    assert np.array_equal(last.particles.position, (state.pos - centre).astype(np.float32))
    assert np.array_equal(last.particles.velocity, state.vel.astype(np.float32))
    assert not os.path.exists(traj.partial_path(path))


def test_box_convention_walls_and_configuration(run):
    """HOOMD's box: [lx, ly, lz, 0, 0, 0] with the origin at its centre, every position in
    [-L/2, L/2); the walls and the configuration in the first frame's log."""
    cfg, res, path, frames = run
    half = np.array([cfg.lx, cfg.ly, cfg.lz]) / 2.0
    for f in frames:
        assert list(f.configuration.box) == [cfg.lx, cfg.ly, cfg.lz, 0.0, 0.0, 0.0]
        p = f.particles.position
        assert np.all(p >= -half) and np.all(p < half)
        assert f.particles.N == cfg.n_particles and list(f.particles.types) == [traj.TYPE_NAME]
        assert np.all(f.particles.typeid == 0) and np.all(f.particles.diameter == np.float32(cfg.diameter))
    first = frames[0].log
    assert traj.log_text(first, "ffs/y_boundary") == "walls" and list(first["ffs/walls"]) == [-4.0, 4.0]
    # centres stay d/2 from the walls: within [-ly/2 + d/2, ly/2 - d/2] in the frame's y
    y = frames[-1].log["particles/ffs/position"][:, 1] - half[1]
    assert y.min() >= first["ffs/walls"][0] + cfg.diameter / 2 and y.max() <= first["ffs/walls"][1] - cfg.diameter / 2
    assert list(first["ffs/origin"]) == list(half)
    assert SimulationConfig.from_toml_text(traj.log_text(first, "ffs/config_toml")) == cfg
    assert traj.log_text(first, "ffs/format") == traj.TRAJECTORY_FORMAT
    # the first frame's entries are written once and read back for every frame
    with gsd.hoomd.open(str(path)) as f:
        assert f.file.chunk_exists(frame=0, name="log/ffs/config_toml")
        assert not f.file.chunk_exists(frame=1, name="log/ffs/config_toml")


def test_freud_reads_the_box_as_hoomd_does(run):
    """freud's periodic distances in the frame's box equal the minimum-image distances taken
    by hand in the engine's coordinates (x and z periodic; pairs closer than ly/2 in y)."""
    freud = pytest.importorskip("freud")
    cfg, res, path, frames = run
    f = frames[-1]
    box = freud.box.Box.from_box(f.configuration.box)
    assert box.Lx == cfg.lx and box.Ly == cfg.ly and box.Lz == cfg.lz and not box.is2D
    pos = f.log["particles/ffs/position"]
    i, j = np.triu_indices(len(pos), 1)
    d = pos[j] - pos[i]
    keep = np.abs(d[:, 1]) < cfg.ly / 2
    L = np.array([cfg.lx, cfg.ly, cfg.lz])
    d = d - L * np.round(d / L) * np.array([1, 0, 1])
    ours = np.linalg.norm(d[keep], axis=1)
    p = f.particles.position.astype(np.float64)
    theirs = box.compute_distances(p[i[keep]], p[j[keep]])
    np.testing.assert_allclose(theirs, ours, atol=1e-5)
    assert np.all(box.contains(p))


def test_size_is_announced_before_any_work_and_the_estimate_holds(run, tmp_path):
    cfg, res, path, frames = run
    size = os.path.getsize(path)
    assert 0.8 * size < traj.estimated_bytes(cfg) < 1.25 * size
    big = SimulationConfig(lx=200.0, ly=200.0, lz=200.0, n=20000, diameter=1.0, tau_v=1.0, D={"xx": 1.0},
                           y_boundary="periodic", dt=0.01, warmup=0.0, sample=10.0, trajectory_every=1)
    expected = 1001 * (20000 * traj.BYTES_PER_PARTICLE + 1024)
    assert traj.estimated_bytes(big) == expected > traj.SIZE_WARNING
    with pytest.warns(traj.TrajectorySizeWarning, match=f"about {expected / 1e9:.3g} GB"):
        with pytest.raises(ValueError, match="initial_state"):   # the warning comes first, then the check
            simulate(big, progress=False, initial_state="not a state", trajectory=tmp_path / "big.gsd")
    assert os.listdir(tmp_path) == []
    with warnings.catch_warnings():
        warnings.simplefilter("error", traj.TrajectorySizeWarning)
        traj.check_size(cfg, path)     # small: no warning


def test_an_unfinished_trajectory_has_no_final_name(tmp_path, monkeypatch):
    """A run stopped after its second frame leaves PATH.part (readable, two frames) and no PATH."""
    cfg = SimulationConfig(**BASE, trajectory_every=6)
    real = traj.TrajectoryWriter.write

    def stop_after_two(self, state, offset):
        real(self, state, offset)
        if self.written == 2:
            raise KeyboardInterrupt
    monkeypatch.setattr(traj.TrajectoryWriter, "write", stop_after_two)
    with pytest.raises(KeyboardInterrupt):
        simulate(cfg, progress=False, trajectory=tmp_path / "t.gsd")
    assert sorted(os.listdir(tmp_path)) == ["t.gsd.part"]
    with gsd.hoomd.open(str(tmp_path / "t.gsd.part")) as f:
        assert len(f) == 2
