"""The one notion of each kind of scalar input (ffs.particles.convert), and that config, params,
state, engine and the application share it: NumPy integers accepted and stored as int, bool
refused, NaN and inf refused, bounds inclusive and named."""
import math

import numpy as np
import pytest

from ffs import particles
from ffs.particles import ConfigError, SimulationConfig, convert
from ffs.particles.engine import EngineParams, Flow, State, initial_state
from ffs.particles.errors import ParameterError

BASE = dict(n=10, diameter=1.0, tau_v=10.0, D={"xx": 1e-3, "yy": 1e-3, "zz": 1e-3})


@pytest.mark.parametrize("value", [3, np.int64(3), np.int32(3), np.uint8(3)])
def test_numpy_integers_are_integers_and_come_back_as_int(value):
    out = convert.integer("k", value, lo=0, hi=3)
    assert out == 3 and type(out) is int


@pytest.mark.parametrize("value", [True, False, np.bool_(True), 3.0, "3", None, np.float64(3.0)])
def test_bool_float_and_text_are_not_integers(value):
    with pytest.raises(ParameterError, match="^k: must be an integer"):
        convert.integer("k", value)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan"), np.inf])
def test_reals_are_finite(value):
    with pytest.raises(ParameterError, match="^x: must be finite"):
        convert.real("x", value)


@pytest.mark.parametrize("value", [True, np.bool_(False), "1.0", None, 1j])
def test_bool_and_text_are_not_reals(value):
    with pytest.raises(ParameterError, match="^x: must be a number"):
        convert.real("x", value)


def test_bounds_are_inclusive_unless_open_and_named():
    assert convert.integer("k", 5, lo=5, hi=5) == 5
    assert convert.real("x", 1.0, lo=0.0, hi=1.0) == 1.0 and convert.unit_interval("e", 0.0) == 0.0
    for call, text in ((lambda: convert.integer("k", 4, lo=5), "^k: must be >= 5, got 4$"),
                       (lambda: convert.integer("k", 6, hi=5, bound=True), r"^k: must be <= 5 \(docs/configuration.md, Bounds\)"),
                       (lambda: convert.positive("x", 0.0), "^x: must be > 0"),
                       (lambda: convert.real("x", 1.0, hi=1.0, hi_open=True), "^x: must be < 1.0"),
                       (lambda: convert.unit_interval("e", 1.0 + 1e-12), "^e: must be <= 1.0"),
                       (lambda: convert.count("n", 0), "^n: must be >= 1")):
        with pytest.raises(ParameterError, match=text):
            call()
    assert type(convert.positive("x", np.float32(2.5))) is float


def test_flags_are_bools_only():
    assert convert.flag("c", np.bool_(True)) is True
    for bad in (1, 0, "true", None):
        with pytest.raises(ParameterError, match="^c: must be true or false"):
            convert.flag("c", bad)


def test_every_layer_takes_numpy_integers_and_refuses_bools():
    """The configuration, the engine's parameters and state, the engine's calls and the ensemble."""
    cfg = SimulationConfig(**{**BASE, "n": np.int64(10), "seed": np.int64(5), "bins": np.int32(4),
                              "threads": np.int64(1)})
    assert (type(cfg.n), type(cfg.seed), type(cfg.bins)) == (int, int, int)
    assert SimulationConfig.from_toml(cfg.to_toml()) == cfg            # np.int64 seed writes as TOML
    for field in ("n", "seed", "bins", "threads", "sample_every"):
        with pytest.raises(ConfigError, match=rf"\] {field}: must be an integer.*, got True"):
            SimulationConfig(**{**BASE, field: True})
    for field, bad in (("dt", math.nan), ("tau_v", math.inf), ("restitution", math.nan)):
        with pytest.raises(ConfigError, match=rf"\] {field}: must be finite"):
            SimulationConfig(**{**BASE, field: bad})
    p = EngineParams(lx=20.0, ly=10.0, lz=20.0, diameter=1.0, tau_v=1.0, dt=0.1, seed=np.int64(3),
                     threads=np.int64(1))
    assert type(p.seed) is int and type(p.threads) is int
    with pytest.raises(ParameterError, match="^threads: must be an integer"):
        EngineParams(lx=20.0, ly=10.0, lz=20.0, diameter=1.0, tau_v=1.0, dt=0.1, threads=True)
    with pytest.raises(ParameterError, match="^dt: must be finite"):
        EngineParams(lx=20.0, ly=10.0, lz=20.0, diameter=1.0, tau_v=1.0, dt=math.nan)
    s = State(np.full((1, 3), 5.0), np.zeros((1, 3)), step=np.int64(7))
    assert type(s.step) is int
    with pytest.raises(ParameterError, match="^step: must be an integer"):
        State(np.full((1, 3), 5.0), np.zeros((1, 3)), step=True)
    flow = Flow.uniform(p.ly, 0.0, {"xx": 1e-3, "yy": 1e-3, "zz": 1e-3})
    assert initial_state(p, flow, np.int64(3)).n == 3
    with pytest.raises(ParameterError, match="^n: must be an integer"):
        initial_state(p, flow, True)
    with pytest.raises(ParameterError, match="^n_ensembles: must be >= 2"):
        particles.run_ensemble(cfg, np.int64(1))


def test_le_offset_has_one_home():
    """State.check_fits: the Lees-Edwards offset in [0, lx), and the centres in the box."""
    p = EngineParams(lx=20.0, ly=10.0, lz=20.0, diameter=1.0, tau_v=1.0, dt=0.1)
    s = State(np.full((1, 3), 5.0), np.zeros((1, 3)), le_offset=20.0)
    with pytest.raises(ValueError, match=r"^state: le_offset = 20.0 must lie in \[0, lx = 20.0\)"):
        s.check_fits(p)
    with pytest.raises(ValueError, match="^here: particle 0 has y = 9.75"):
        State(np.array([[5.0, 9.75, 5.0]]), np.zeros((1, 3))).check_fits(p, "here")
    assert State(np.array([[5.0, 9.5, 5.0]]), np.zeros((1, 3))).check_fits(p).n == 1
