"""simulate() and run_ensemble(): statistics against theory/, conservation, the summary contract.

Statistical tolerances are in standard errors from batch means over the 10 time blocks of
the sampling period (each block >= 20 tau_v, so the blocks are independent); with 9
degrees of freedom |t| > 4.5 has probability 1.5e-3 per component.
"""
import concurrent.futures
import importlib.metadata
import multiprocessing
import json

import numpy as np
import pytest

from ffs import particles
from ffs import theory
from ffs.particles import ConfigError, SimulationConfig


PAIRS = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}
API_KEYS = {"core_moments", "mean_velocity_core", "shear_rate_core", "collisions", "collision_times",
            "particle_steps", "wall_seconds", "min_gap_over_d"}
K_SE = 4.5


def _tensor(D):
    return np.array([[D.get("xx", 0), D.get("xy", 0), D.get("xz", 0)],
                     [D.get("xy", 0), D.get("yy", 0), D.get("yz", 0)],
                     [D.get("xz", 0), D.get("yz", 0), D.get("zz", 0)]], dtype=float)


def _assert_moments(summary, T, k=K_SE):
    for key, (i, j) in PAIRS.items():
        got, se = summary["core_moments"][key], summary["core_moments_sem"][key]
        assert abs(got - T[i, j]) < k * se, (key, got, T[i, j], se)


@pytest.mark.parametrize("tau_v", [0.5, 3.0])
def test_homogeneous_core_moments_match_temperature(tau_v):
    # section 3.1 / fig. 3: no mean flow, no collisions, tau_v^2 D = (210.34, 4.46, 31.51, -17.40)
    D = {k: v / tau_v ** 2 for k, v in dict(xx=210.34, yy=4.46, zz=31.51, xy=-17.40).items()}
    cfg = SimulationConfig(lx=30.0, ly=30.0, lz=30.0, y_boundary="periodic", n=800, diameter=1.0, collisions=False,
                           tau_v=tau_v, D=D, dt=0.1 * tau_v, warmup=5 * tau_v, sample=250 * tau_v,
                           seed=11 + int(10 * tau_v))  # the case is scale-free in t/tau_v: new seeds
    res = particles.simulate(cfg, progress=False)
    s = res.summary()
    T = theory.temperature(tau_v, _tensor(D)[:2, :2])  # eq. (2.8); x-y block, zz below
    T = np.pad(T, (0, 1)) + np.diag([0.0, 0.0, tau_v * D["zz"]])
    _assert_moments(s, T)
    # the core histograms (about the pilot reference line) carry the same variance: their
    # second moment agrees with the pooled moment to the binning (Sheppard) correction, < 1 %
    h = res.histograms
    for comp, key in (("vx", "xx"), ("vy", "yy"), ("vz", "zz")):
        width = float(h[f"{comp}_edge"][1] - h[f"{comp}_edge"][0])
        pdf = h[f"pdf_{comp}"].values
        assert pdf.sum() * width == pytest.approx(1.0, abs=1e-4)  # +-6 sigma holds all but 2e-9
        m2 = float((h[comp].values ** 2 * pdf).sum() * width) - width ** 2 / 12
        assert m2 == pytest.approx(s["core_moments"][key], rel=0.01)
    assert s["collisions"] == {"particle_particle": 0, "particle_wall": 0}
    assert s["collision_times"] == {"particle_particle": None, "particle_wall": None}


def test_euler_scheme_through_simulate_has_its_own_stationary_covariance():
    # eq. (2.10), v <- (1 - a) v + sqrt(2 dt) L zeta with a = dt / tau_v, is stationary at
    # 2 dt D / (1 - (1 - a)^2) = tau_v D / (1 - a / 2) (docs/particles.md): 11 % above eq. (2.8)
    tau_v, a = 1.0, 0.2
    D = {k: v / 50.0 for k, v in dict(xx=210.34, yy=4.46, zz=31.51, xy=-17.40).items()}
    cfg = SimulationConfig(lx=30.0, ly=30.0, lz=30.0, y_boundary="periodic", n=800, diameter=1.0, collisions=False,
                           tau_v=tau_v, D=D, dt=a * tau_v, warmup=5 * tau_v, sample=250 * tau_v, scheme="euler",
                           seed=23)
    s = particles.simulate(cfg, progress=False).summary()
    _assert_moments(s, tau_v * _tensor(D) / (1 - a / 2))
    for key, (i, j) in (("xx", (0, 0)), ("zz", (2, 2))):   # and it is not eq. (2.8)'s tau_v D
        assert abs(s["core_moments"][key] - tau_v * _tensor(D)[i, j]) > K_SE * s["core_moments_sem"][key]


def test_uniform_shear_lees_edwards_matches_shear_temperature():
    # no collisions: the covariance of the sheared OU process (theory.shear_temperature);
    # shear_rate * dt = 0.005 keeps the O(dt) error of the time step below 0.5 of an SE
    D = {"xx": 1.0, "yy": 0.5, "zz": 0.7, "xy": -0.2}
    cfg = SimulationConfig(lx=20.0, ly=20.0, lz=20.0, y_boundary="lees-edwards", shear_rate=0.5, n=600,
                           diameter=1.0, collisions=False, tau_v=1.0, D=D, dt=0.01, warmup=5.0, sample=200.0,
                           sample_every=50, seed=5)
    s = particles.simulate(cfg, progress=False).summary()
    _assert_moments(s, theory.shear_temperature(1.0, _tensor(D), 0.5))
    assert abs(s["shear_rate_core"] - 0.5) < K_SE * s["shear_rate_core_sem"]
    assert abs(s["mean_velocity_core"]) < K_SE * s["mean_velocity_core_sem"]


@pytest.fixture(scope="module")
def couette_walls():
    # 4 tau_v of warm-up (section 4): with 1.8 the equilibration test warned (T_yy still relaxing)
    cfg = SimulationConfig(n=3000, diameter=2.682, tau_v=223.2, profile="couette", collisions=True, warmup=900.0,
                           sample=1200.0, bins=40, seed=3)
    return particles.simulate(cfg, progress=False)


def test_walls_concentration_integrates_to_n(couette_walls):
    p, cfg = couette_walls.profiles, couette_walls.config
    width = np.diff(p.y_edge.values)
    # every particle is in [d/2, ly - d/2] at every snapshot: the integral is N to round-off
    assert float((p.concentration.values * width).sum()) == pytest.approx(cfg.n_particles, rel=1e-12)
    assert float((p.density.values * width).sum()) == pytest.approx(cfg.ly, rel=1e-12)
    assert couette_walls.summary()["collisions"]["particle_wall"] > 0


def test_walls_particle_shear_stress_vanishes_at_the_walls(couette_walls):
    # specular elastic walls make f(d/2, v) even in v_y, so <v'_x v'_y> = 0 at contact; the
    # wall bins (width 2.6, half of it reachable) are within 15 % of the peak of |<v'_x v'_y>|
    xy = couette_walls.profiles.moment_xy.values
    peak = np.nanmax(np.abs(xy))
    assert peak > 0
    assert abs(xy[0]) < 0.15 * peak and abs(xy[-1]) < 0.15 * peak


def test_summary_keys_and_json(couette_walls):
    s = couette_walls.summary()
    assert API_KEYS <= set(s)
    assert {"xx", "yy", "zz", "xy"} <= set(s["core_moments"])
    assert set(s["collisions"]) == set(s["collision_times"]) == {"particle_particle", "particle_wall"}
    json.loads(json.dumps(s, allow_nan=False))  # plain JSON, no NaN
    cfg = couette_walls.config
    assert s["particle_steps"] == cfg.n_particles * (cfg.warmup_steps + cfg.sample_steps)
    assert isinstance(s["particle_steps"], int) and s["wall_seconds"] > 0
    # the step loop's time is part of the run's, and the rate is measured on it
    assert 0 < s["step_seconds"] < s["wall_seconds"]
    assert s["particle_steps_per_second"] == pytest.approx(s["particle_steps"] / s["step_seconds"], rel=1e-12)
    assert s["min_gap_over_d"] >= 1 - 1e-9  # collisions on: no overlap
    T = cfg.sample_steps * cfg.dt
    n_pp, n_pw = s["collisions"]["particle_particle"], s["collisions"]["particle_wall"]
    assert s["collision_times"]["particle_wall"] == pytest.approx(cfg.n_particles * T / n_pw, rel=1e-12)
    if n_pp:
        assert s["collision_times"]["particle_particle"] == pytest.approx(cfg.n_particles * T / (2 * n_pp), rel=1e-12)
    assert couette_walls.metadata["seed"] == 3
    # ffs.__version__, which the installed distribution reads (pyproject.toml)
    assert couette_walls.metadata["ffs_version"] == importlib.metadata.version("ffs-suspensions")


def test_same_seed_same_result_other_seed_differs():
    # thread independence is the engine's test (tests/particles/test_engine.py)
    cfg = SimulationConfig(lx=15.0, ly=15.0, lz=15.0, n=60, diameter=1.0, tau_v=2.0, shear_rate=0.1,
                           D={"xx": 0.2, "yy": 0.1, "zz": 0.1}, dt=0.2, warmup=2.0, sample=6.0, seed=4)
    a, b = (particles.simulate(cfg, progress=False) for _ in range(2))
    c = particles.simulate(cfg.replace(seed=5), progress=False)
    for var in ("counts", "mean_vx", "moment_xy"):
        np.testing.assert_array_equal(a.profiles[var].values, b.profiles[var].values)
    assert not np.array_equal(a.profiles.mean_vx.values, c.profiles.mean_vx.values, equal_nan=True)


def test_engine_placement_error_becomes_config_error(monkeypatch):
    from ffs.particles.engine import stepping as engine

    def refuse(params, tables, n):
        raise ValueError("cannot place 50 particles")
    monkeypatch.setattr(engine, "initial_state", refuse)
    cfg = SimulationConfig(lx=15.0, ly=15.0, lz=15.0, n=50, diameter=1.0, tau_v=2.0, D={}, sample=1.0)
    with pytest.raises(ConfigError, match=r"^\[particles\] n: cannot place 50"):
        particles.simulate(cfg, progress=False)


def test_ensemble_mean_and_standard_error():
    cfg = SimulationConfig(lx=15.0, ly=15.0, lz=15.0, y_boundary="periodic", n=40, diameter=1.0, collisions=False,
                           tau_v=1.0, D={"xx": 1.0, "yy": 1.0, "zz": 1.0}, dt=0.1, warmup=1.0, sample=5.0, seed=20)
    ens = particles.run_ensemble(cfg, 3)
    assert [r.config.seed for r in ens.results] == [c.seed for c in particles.ensemble_configs(cfg, 3)]
    xs = np.array([r.summary()["core_moments"]["xx"] for r in ens.results])
    s = ens.summary()
    assert s["mean"]["core_moments"]["xx"] == pytest.approx(xs.mean(), rel=1e-12)
    assert s["sem"]["core_moments"]["xx"] == pytest.approx(xs.std(ddof=1) / np.sqrt(3), rel=1e-12)
    np.testing.assert_allclose(ens.profiles_mean.counts.values,
                               np.mean([r.profiles.counts.values for r in ens.results], axis=0))
    with pytest.raises(ValueError, match="n_ensembles"):
        particles.run_ensemble(cfg, 1)


@pytest.mark.slow  # each spawned worker loads or compiles the engine: 5 s warm, ~100 s with a cold numba cache
def test_ensemble_in_processes_gives_the_same_members():
    cfg = SimulationConfig(lx=15.0, ly=15.0, lz=15.0, y_boundary="periodic", n=30, diameter=1.0, collisions=False,
                           tau_v=1.0, D={"xx": 1.0, "yy": 1.0, "zz": 1.0}, dt=0.1, warmup=1.0, sample=3.0, seed=2)
    with concurrent.futures.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        a = particles.run_ensemble(cfg, 2, executor=pool)
    b = particles.run_ensemble(cfg, 2)
    for x, y in zip(a.results, b.results):
        assert x.config == y.config
        for var in ("counts", "moment_xx", "mean_vx"):
            np.testing.assert_array_equal(x.profiles[var].values, y.profiles[var].values)


def test_turbulence_off_reaches_the_engine():
    # no force, no mean flow, no collisions: the initial state is U(y) = 0 exactly and stays so
    cfg = SimulationConfig(lx=15.0, ly=15.0, lz=15.0, y_boundary="periodic", n=50, diameter=1.0, collisions=False,
                           tau_v=1.0, D={"xx": 1.0, "yy": 1.0, "zz": 1.0}, turbulence=False, dt=0.1, warmup=1.0,
                           sample=2.0)
    res = particles.simulate(cfg, progress=False)
    assert all(v == 0.0 for v in res.summary()["core_moments"].values())
    assert res.summary()["mean_velocity_core"] == 0.0
    # a degenerate pilot gives unit histogram ranges: all samples in the centre bins of vx
    h = res.histograms
    assert float(h.vx_edge[-1]) == cfg.hist_width and int(h.counts_vx.sum()) == 50 * 2  # 20 steps, a snapshot every 10


def test_progress_bar_when_asked(capsys):
    cfg = SimulationConfig(lx=15.0, ly=15.0, lz=15.0, y_boundary="periodic", n=20, diameter=1.0, collisions=False,
                           tau_v=1.0, D={"xx": 1.0}, dt=0.1, warmup=1.0, sample=1.0)
    particles.simulate(cfg, progress=True)
    assert "step" in capsys.readouterr().err  # tqdm's unit
    particles.simulate(cfg, progress=False)
    assert capsys.readouterr().err == ""


def _small_walls(**kw):
    return SimulationConfig(lx=15.0, ly=12.0, lz=15.0, n=80, diameter=1.0, tau_v=2.0, shear_rate=0.2,
                            D={"xx": 0.3, "yy": 0.1, "zz": 0.1, "xy": -0.05}, dt=0.2, seed=9, **kw)


@pytest.mark.parametrize("ybc", ["walls", "lees-edwards"])
def test_continued_run_ends_in_the_state_of_one_run(ybc):
    # 10 warm-up + 20 sampling steps at once, against 10 + 10 and then 10 more from the final state
    whole = particles.simulate(_small_walls(warmup=2.0, sample=4.0, y_boundary=ybc), progress=False)
    first = particles.simulate(_small_walls(warmup=2.0, sample=2.0, y_boundary=ybc), progress=False)
    cont_cfg = _small_walls(warmup=0.0, sample=2.0, y_boundary=ybc)
    cont = particles.simulate(cont_cfg, progress=False, initial_state=first.final_state)
    a, b = whole.final_state, cont.final_state
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel)
    assert a.step == b.step == 30 and a.le_offset == b.le_offset
    if ybc == "lees-edwards":
        assert a.le_offset > 0
    assert cont.metadata["initial_step"] == 20 and cont.metadata["resumed"] is True
    assert whole.metadata["initial_step"] == 0 and whole.metadata["resumed"] is False
    assert cont.summary()["particle_steps"] == 80 * 10   # this call's steps
    assert whole.summary()["collisions"]["particle_particle"] > 0


def test_bad_initial_state_is_refused_before_the_run():
    from ffs.particles.engine import State

    cfg = _small_walls(warmup=0.0, sample=1.0)
    pos = np.random.default_rng(0).uniform(1.0, 11.0, (80, 3))
    with pytest.raises(ValueError, match="initial_state must be"):
        particles.simulate(cfg, progress=False, initial_state=pos)
    with pytest.raises(ValueError, match="initial_state has 79 particles"):
        particles.simulate(cfg, progress=False, initial_state=State(pos[:79], np.zeros((79, 3))))
    out = pos.copy()
    out[5, 1] = 0.2  # below the wall contact y = d/2
    with pytest.raises(ValueError, match="particle 5 has y = 0.2"):
        particles.simulate(cfg, progress=False, initial_state=State(out, np.zeros((80, 3))))
    both = pos.copy()
    both[1] = both[0] + [0.5, 0.0, 0.0]
    with pytest.raises(ValueError, match="overlap"):
        particles.simulate(cfg, progress=False, initial_state=State(both, np.zeros((80, 3))))


def test_default_progress_bar_waits_before_showing(monkeypatch):
    sim = importlib.import_module("ffs.particles.run.progress")

    monkeypatch.setattr(sim.sys.stderr, "isatty", lambda: True, raising=False)
    bar = sim.progress_bar(10, None, "x")
    try:
        assert bar.delay == sim.PROGRESS_DELAY >= 2.0   # short runs show no bar
    finally:
        bar.close()
    bar = sim.progress_bar(10, True, "x")              # asked for: at once
    try:
        assert bar.delay == 0
    finally:
        bar.close()
    monkeypatch.setattr(sim.sys.stderr, "isatty", lambda: False, raising=False)
    assert sim.progress_bar(10, None, "x") is None      # not a terminal: none


def test_equilibration_test_flags_a_relaxing_run_and_not_a_stationary_one():
    """Collisionless OU particles without shear started from their exact stationary Gaussian
    N(0, tau_v D) are stationary: the halves agree (|z| <= k). Started instead with no
    fluctuation (D = 0 during an initial state drawn by another config) they relax as
    T(t) = tau_v D (1 - exp(-2 t / tau_v)) (eq. 2.8 with a cold start), and sampled over the
    relaxation the run is flagged, with an EquilibrationWarning."""
    import warnings

    from ffs.particles import SimulationConfig, simulate
    from ffs.particles.run.simulate import EquilibrationWarning

    base = dict(lx=20.0, ly=20.0, lz=20.0, y_boundary="periodic", n=200, diameter=1.0, collisions=False,
                tau_v=1.0, D={"xx": 1.0, "yy": 0.5, "zz": 0.5}, dt=0.05, warmup=0.0, seed=4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", EquilibrationWarning)
        s = simulate(SimulationConfig(**base, sample=20.0), progress=False).summary()
    assert s["equilibrated"] and s["equilibration"]["max_abs_z"] <= s["equilibration"]["k"] == 4.0
    cold = simulate(SimulationConfig(**{**base, "D": {"xx": 1e-12, "yy": 1e-12, "zz": 1e-12}}, sample=1.0),
                    progress=False).final_state
    with pytest.warns(EquilibrationWarning, match="not in the steady state"):   # 2 tau_v, 20 snapshots
        r = simulate(SimulationConfig(**{**base, "dt": 0.01}, sample=2.0, sample_every=10), progress=False,
                     initial_state=cold)
    eq = r.summary()["equilibration"]
    assert not r.summary()["equilibrated"] and eq["max_abs_z"] > 4.0
    # the time series shows the relaxation: T_xx of the last block above the first by many sigma
    T = r.profiles["core_moment_xx"].values
    assert T[-1] > 3 * T[0]
