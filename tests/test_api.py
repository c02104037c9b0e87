"""Every public name of the published contract exists, with the keywords it promises.

The names users' scripts call; a rename keeps an alias, and this test fails on a name that
went away or a keyword that was dropped.
"""
import inspect

import pytest

from ffs import flow, kinetic, particles, theory

#: name -> keywords each callable must accept
CONTRACT = {
    theory: {"temperature": (), "gaussian_pdf": (), "shear_temperature": (), "relaxation_time": ("rho_f",),
             "collision_parameter": (), "radial_pdf": (), "radial_mean_square": (), "streamwise_sources": (),
             "crossstream_sources": ()},
    kinetic: {"solve_steady": ("shear_rate",), "solve_transient": ("shear_rate",),
              "solve_channel": ("bins", "marginal")},
    particles: {"SimulationConfig": (), "simulate": (), "SimulationResult": (), "run_ensemble": ("executor",),
                "State": (), "Flow": ()},
    flow: {"Flow": ()},
}


@pytest.mark.parametrize("module, name", [(m, n) for m, names in CONTRACT.items() for n in names],
                         ids=lambda x: getattr(x, "__name__", x))
def test_public_name_exists_with_its_keywords(module, name):
    obj = getattr(module, name)
    assert callable(obj)
    params = inspect.signature(obj).parameters
    for kw in CONTRACT[module][name]:
        assert kw in params, f"{module.__name__}.{name} lost its keyword {kw!r}"


def test_methods_and_aliases():
    assert particles.Flow is flow.Flow
    for cls, methods in ((particles.SimulationConfig, ("from_toml", "to_toml", "replace")),
                         (particles.SimulationResult, ("from_netcdf", "to_netcdf", "summary")),
                         (particles.State, ("load", "save"))):
        for m in methods:
            assert callable(getattr(cls, m)), f"{cls.__name__}.{m}"
    cfg = particles.SimulationConfig(n=10, diameter=1.0, tau_v=10.0, D={"xx": 1e-3, "yy": 1e-3, "zz": 1e-3})
    assert isinstance(cfg.flow, flow.Flow)
