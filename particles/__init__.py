"""Event-driven fluctuating-force particle simulator (eqs. 2.9-2.11 with hard-sphere collisions).

Public API (the contract of API.md)::

    cfg = particles.SimulationConfig.from_toml(path_or_text)   # or SimulationConfig(...)
    res = particles.simulate(cfg)
    res.summary(); res.profiles; res.to_netcdf(path); particles.SimulationResult.from_netcdf(path)
    ens = particles.run_ensemble(cfg, n_ensembles, workers=0)     # 0: in this process; N: Dask workers
    res.final_state.save(path); particles.State.load(path)       # the particle state, bit for bit
    particles.simulate(cfg.replace(warmup=0.0), initial_state=res.final_state)   # continues the run
    particles.simulate(cfg.replace(checkpoint_every=5000), checkpoint=path)   # resumable, bit for bit

The engine layer below ``simulate`` (parameters, state, time steps) is :mod:`ffs.particles.engine`.

Wall units throughout (length nu/u*, time nu/u*^2).
"""
from importlib.resources import files

from .run.checkpoint import CheckpointError
from .run.config import SimulationConfig
from .errors import ConfigError, EngineError
from ffs.flow.profiles import Flow
from .run.results import EnsembleResult, SimulationResult
from ffs.batch.tasks import ensemble_configs, run_ensemble, run_members
from .run.simulate import simulate
from .engine.state import State

__all__ = ["CheckpointError", "ConfigError", "EngineError", "SimulationConfig", "Flow", "SimulationResult",
           "EnsembleResult", "simulate", "run_ensemble", "run_members", "ensemble_configs", "default_config_path", "State"]


def default_config_path():
    """Path of the packaged example configuration (ffs/particles/data/default.toml, run 13 of Table 1)."""
    return str(files(__name__) / "data" / "default.toml")
