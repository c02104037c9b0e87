"""The parameter rules (params.py) and the public engine layer around them: one rule, one
home, the same reason from EngineParams and from SimulationConfig; the engine takes a Flow or
its tables; the bare kick loop and the rng entry points against their twins."""
import math
import tomllib

import numpy as np
import pytest

import naive
from ffs import theory
from ffs.particles import SimulationConfig
from ffs.flow import couette
from ffs.particles.engine import rng
from ffs.particles.engine import EngineParams, Flow, State, advance, initial_state, kick_steps
from ffs.particles.errors import ConfigError, ParameterError
from ffs.particles.engine.params import SEED_LIMIT

BOX = dict(lx=40.0, ly=20.0, lz=30.0, diameter=1.0, tau_v=10.0, dt=0.5)
CFG = dict(BOX, n=50, D={"xx": 2e-3, "yy": 1e-3, "zz": 1e-3})


@pytest.mark.parametrize("change, field", [
    (dict(y_boundary="sticky"), "y_boundary"),
    (dict(scheme="rk4"), "scheme"),
    (dict(scheme="euler", dt=25.0), "dt"),
    (dict(seed=2 ** 63), "seed"),
    (dict(ly=0.9), "ly"),
])
def test_a_rule_gives_the_same_reason_to_engine_and_config(change, field):
    with pytest.raises(ParameterError) as eng:
        EngineParams(**{**BOX, **change})
    assert eng.value.field == field and str(eng.value).startswith(f"{field}: ")
    with pytest.raises(ConfigError) as cfg:
        SimulationConfig(**{**CFG, **change})
    section = {"y_boundary": "box", "ly": "box", "scheme": "run", "dt": "run", "seed": "run"}[field]
    assert str(cfg.value) == f"[{section}] {field}: {eng.value.reason}"


def test_seed_bound_is_what_toml_can_hold():
    # TOML integers are signed 64-bit: the largest seed round-trips through the config text
    assert SEED_LIMIT == 2 ** 63
    cfg = SimulationConfig(**CFG, seed=SEED_LIMIT - 1)
    assert tomllib.loads(cfg.to_toml())["run"]["seed"] == SEED_LIMIT - 1
    assert SimulationConfig.from_toml(cfg.to_toml()) == cfg
    assert EngineParams(**BOX, seed=SEED_LIMIT - 1).seed == SEED_LIMIT - 1
    assert cfg.engine_params == EngineParams(**BOX, seed=SEED_LIMIT - 1)


def test_placement_rule_names_n_or_volume_fraction():
    p = EngineParams(lx=10.0, ly=10.0, lz=10.0, diameter=1.0, tau_v=1.0, dt=0.1, y_boundary="periodic")
    with pytest.raises(ParameterError, match="random placement cannot exceed about 0.29") as err:
        initial_state(p, Flow.uniform(10.0, 0.0, np.eye(3)), 700)      # 0.367 of the box
    assert err.value.field == "n"
    with pytest.raises(ConfigError, match=r"^\[particles\] n: 700 particles"):
        SimulationConfig(**{**CFG, "lx": 10.0, "ly": 10.0, "lz": 10.0, "y_boundary": "periodic", "n": 700})


def test_default_box_is_the_papers():
    box = theory.paper_box()
    cfg = SimulationConfig(n=10, diameter=1.0, tau_v=10.0, D={})
    assert (cfg.lx, cfg.ly, cfg.lz) == box == (couette.LX, couette.LY, couette.LZ)
    assert box[0] == 10 * math.pi * 52.7 and box[2] == 4 * math.pi * 52.7


def test_uniform_flow_from_a_matrix_or_a_mapping_has_the_same_tables():
    D = np.array([[3e-3, -1e-3, 2e-4], [-1e-3, 2e-3, 1e-4], [2e-4, 1e-4, 2.5e-3]])
    a = Flow.uniform(20.0, 0.3, D)
    b = Flow.uniform(20.0, 0.3, {"xx": 3e-3, "yy": 2e-3, "zz": 2.5e-3, "xy": -1e-3, "xz": 2e-4, "yz": 1e-4})
    assert a.same_tables(b)
    knots, coef = a.tables()
    assert np.array_equal(knots, [0.0, 20.0])
    assert coef[0, 0, 0] == -0.5 * 0.3 * 20.0 and coef[0, 0, 1] == 0.3     # U = 0.3 (y - 10)


def test_engine_takes_a_flow_or_its_tables_with_the_same_bits():
    p = EngineParams(**BOX, seed=4)
    flow = Flow.uniform(p.ly, 0.0, np.diag([0.3, 0.2, 0.1]))
    s0 = initial_state(p, flow, 200)
    assert np.array_equal(s0.vel, initial_state(p, flow.tables(), 200).vel)
    a, ca = advance(s0, p, flow, 20)
    b, cb = advance(s0, p, flow.tables(), 20)
    assert np.array_equal(a.pos, b.pos) and np.array_equal(a.vel, b.vel) and np.array_equal(ca, cb)
    with pytest.raises(ValueError, match="Flow or its tables"):
        advance(s0, p, "couette", 1)
    with pytest.raises(ValueError, match="cover"):
        advance(s0, p, Flow.uniform(5.0, 0.0, np.eye(3)), 1)


@pytest.mark.parametrize("scheme", ["exact", "euler"])
def test_bare_kick_loop_matches_the_twin(scheme):
    p = EngineParams(**BOX, scheme=scheme, seed=11)
    flow = Flow.uniform(p.ly, 0.05, np.array([[0.4, -0.1, 0.0], [-0.1, 0.2, 0.05], [0.0, 0.05, 0.3]]))
    s = initial_state(p, flow, 50)
    pos, vel = np.array(s.pos), np.array(s.vel)
    kick_steps(pos, vel, p, flow, 2, step0=3)
    h, tau = p.dt, p.tau_v      # eq. (2.10) / the exact OU step, written out
    c = ((1 - h / tau, math.sqrt(2 * h)) if scheme == "euler"
         else (math.exp(-h / tau), math.sqrt(tau * (1 - math.exp(-2 * h / tau)))))
    knots, coef = flow.tables()
    want = naive.kick(pos, naive.kick(pos, np.array(s.vel), knots, coef, *c, 11, 3), knots, coef, *c, 11, 4)
    np.testing.assert_allclose(vel, want, rtol=1e-12, atol=1e-14)   # round-off of two updates
    assert np.array_equal(pos, s.pos)                                # positions frozen
    with pytest.raises(ValueError, match="vel"):
        kick_steps(pos, np.array(s.vel)[:, :2], p, flow, 1)


def test_rng_entry_points_match_the_twins():
    seed, index, step, stream = 2 ** 40 + 7, 123, 2 ** 33 + 5, 1
    words = rng.counter_words(seed, index, step, stream)
    ctr = (index, step & 0xFFFFFFFF, step >> 32, stream)
    assert [int(w) for w in words] == naive.philox4x32_10(ctr, (seed & 0xFFFFFFFF, seed >> 32))
    assert list(rng.gauss3(seed, index, step, stream)) == naive.gauss4(seed, index, step, stream)[:3]
    out = np.empty((3, 3))
    rng.gauss3_rows(seed, np.array([5, index, 9]), step, stream, out)
    assert list(out[1]) == list(rng.gauss3(seed, index, step, stream))


def test_state_is_the_package_state():
    from ffs import particles

    assert particles.State is State
