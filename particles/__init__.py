"""Event-driven fluctuating-force particle simulator (eqs. 2.9-2.11 with hard-sphere collisions).

Public API (the contract of API.md)::

    cfg = particles.SimulationConfig.from_toml(path_or_text)   # or SimulationConfig(...)
    res = particles.simulate(cfg)
    res.summary(); res.profiles; res.to_netcdf(path); particles.SimulationResult.from_netcdf(path)
    ens = particles.run_ensemble(cfg, n_ensembles, executor=None)  # None: in this process; or any Executor
    res.final_state.save(path); particles.State.load(path)       # the particle state, bit for bit
    particles.simulate(cfg.replace(warmup=0.0), initial_state=res.final_state)   # continues the run
    particles.simulate(cfg.replace(checkpoint_every=5000), checkpoint=path)   # resumable, bit for bit

The engine layer below ``simulate`` (parameters, state, time steps) is :mod:`ffs.particles.engine`.

Wall units throughout (length nu/u*, time nu/u*^2).
"""
from importlib.resources import files as _resources

from ffs.flow import Flow

from .engine.state import State
from .errors import ConfigError, EngineError
from .run.checkpoint import CheckpointError
from .run.config import SimulationConfig
from .run.ensemble import run_ensemble, run_members
from .run.results import EnsembleResult, SimulationResult
from .run.seeds import ensemble_configs
from .run.simulate import simulate

__all__ = ["CheckpointError", "ConfigError", "EngineError", "SimulationConfig", "Flow", "SimulationResult",
           "EnsembleResult", "simulate", "run_ensemble", "run_members", "ensemble_configs", "default_config_path", "State"]


def default_config_path():
    """Path of the packaged example configuration (particles/data/default.toml, run 13 of Table 1)."""
    return str(_resources(__name__) / "data" / "default.toml")
