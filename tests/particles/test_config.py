"""SimulationConfig: validation naming [section] key and the reason, TOML round trip."""
import math
import pathlib

import numpy as np
import pytest

from ffs import particles
from ffs.particles.run.config import ConfigError, SimulationConfig

BASE = dict(lx=40.0, ly=20.0, lz=30.0, n=50, diameter=1.0, tau_v=10.0,
            D={"xx": 2e-3, "yy": 1e-3, "zz": 1e-3, "xy": -5e-4})


def _csv(path, y, rows=None):
    y = np.asarray(y, dtype=float)
    lines = ["# a test profile", "y, U, D_xx, D_yy, D_zz, D_xy"]
    for i, yi in enumerate(y):
        r = rows[i] if rows is not None else (0.1 * yi, 2.0, 1.0, 1.0, -0.5)
        lines.append(", ".join(repr(float(v)) for v in (yi, *r)))
    path.write_text("\n".join(lines) + "\n")
    return str(path)


@pytest.mark.parametrize("change, where, reason", [
    (dict(tau_v=0.0), "[fluid] tau_v", "> 0"),
    (dict(tau_v=-1.0), "[fluid] tau_v", "> 0"),
    (dict(tau_v=math.inf), "[fluid] tau_v", "finite"),
    (dict(tau_v=None), "[fluid] tau_v", "required"),
    (dict(dt=0.0), "[run] dt", "> 0"),
    (dict(dt=-0.5), "[run] dt", "> 0"),
    (dict(diameter=0.0), "[particles] diameter", "> 0"),
    (dict(diameter=-2.0), "[particles] diameter", "> 0"),
    (dict(volume_fraction=1e-3), "[particles] n", "both"),
    (dict(n=None), "[particles] n", "neither"),
    (dict(n=0), "[particles] n", ">= 1"),
    (dict(n=2.5), "[particles] n", "integer"),
    (dict(n=None, volume_fraction=0.37), "[particles] volume_fraction", "random placement"),
    (dict(n=None, volume_fraction=1.5), "[particles] volume_fraction", "< 1.0"),
    # 0.30 of the box: more than the initial placement reaches (params.PLACEMENT_LIMIT)
    (dict(n=None, volume_fraction=0.30), "[particles] volume_fraction", "random placement cannot exceed about 0.29"),
    (dict(scheme="euler", dt=20.0), "[run] dt", "< 2 tau_v"),
    (dict(D={"xx": 1.0, "yy": 1.0, "xy": 2.0}), "[fluid] D", "eigenvalue -1"),
    (dict(D={"xx": -1.0}), "[fluid] D", "eigenvalue -1"),
    (dict(D={"qq": 1.0}), "[fluid] D", "unknown component 'qq'"),
    (dict(D={"xx": "big"}), "[fluid] D", "component xx"),
    (dict(D=None), "[fluid] D", "give the uniform"),
    (dict(profile="couette"), "[fluid] D", "not both"),
    (dict(y_boundary="sticky"), "[box] y_boundary", "one of"),
    (dict(lx=0.0), "[box] lx", "> 0"),
    (dict(lz=1.5), "[box] lz", "two diameters"),
    (dict(ly=0.9), "[box] ly", "wider than one diameter"),
    (dict(y_boundary="periodic", shear_rate=0.1), "[fluid] shear_rate", "lees-edwards"),
    (dict(restitution=1.5), "[particles] restitution", "<= 1.0"),
    (dict(wall_restitution=-0.1), "[particles] wall_restitution", ">= 0.0"),
    (dict(collisions="yes"), "[particles] collisions", "true or false"),
    (dict(turbulence=1), "[fluid] turbulence", "true or false"),
    (dict(scheme="rk4"), "[run] scheme", "one of"),
    (dict(seed=-1), "[run] seed", ">= 0"),
    (dict(threads=0), "[run] threads", ">= 1"),
    (dict(sample=0.0), "[run] sample", "> 0"),
    (dict(sample=0.4, dt=1.0), "[run] sample", "at least one time step"),
    (dict(warmup=-1.0), "[run] warmup", ">= 0"),
    (dict(sample_every=0), "[run] sample_every", ">= 1"),
    (dict(bins=0), "[output] bins", ">= 1"),
    (dict(core_bins=1), "[output] core_bins", ">= 2"),
    (dict(hist_width=0.0), "[output] hist_width", "> 0"),
    (dict(D_scale={"yy": -1.0}), "[fluid] D_scale", "must be >= 0"),
    (dict(D_scale={"xy": 3.0}), "[fluid] D_scale", "not positive semi-definite"),   # D_xy^2 > D_xx D_yy
])
def test_bad_field_is_named_with_reason(change, where, reason):
    with pytest.raises(ConfigError) as e:
        SimulationConfig(**{**BASE, **change})
    assert str(e.value).startswith(where), str(e.value)
    assert reason in str(e.value), str(e.value)


def test_unknown_field_is_named():
    cfg = SimulationConfig(**BASE)
    with pytest.raises(ConfigError, match=r"^tau: unknown field"):
        cfg.replace(tau=1.0)
    with pytest.raises(ConfigError, match=r"^taux: unknown field"):
        SimulationConfig(**BASE, taux=1.0)
    assert cfg.replace(tau_v=5.0).tau_v == 5.0


def test_config_error_is_a_value_error_and_exported():
    assert issubclass(particles.ConfigError, ValueError)


def test_zero_eigenvalue_of_D_is_allowed():
    # D = [[1, 1], [1, 1]] in x-y has eigenvalues 0 and 2: semi-definite, allowed
    cfg = SimulationConfig(**{**BASE, "D": {"xx": 1.0, "yy": 1.0, "xy": 1.0}})
    assert np.linalg.eigvalsh(cfg.flow.diffusion(5.0))[0] == pytest.approx(0.0, abs=1e-15)


def test_D_as_a_matrix_and_profile_as_a_path(tmp_path):
    M = np.array([[2e-3, -5e-4, 0.0], [-5e-4, 1e-3, 0.0], [0.0, 0.0, 1e-3]])
    assert SimulationConfig(**{**BASE, "D": M}) == SimulationConfig(**BASE)
    with pytest.raises(ConfigError, match=r"^\[fluid\] D: a \(3, 3\) D must be symmetric"):
        SimulationConfig(**{**BASE, "D": M + np.triu(np.ones((3, 3)), 1)})
    path = _csv(tmp_path / "p.csv", np.linspace(0.0, 20.0, 5))
    cfg = SimulationConfig(**{**BASE, "D": None, "profile": tmp_path / "p.csv"})
    assert cfg.profile == path


def test_profile_not_covering_channel(tmp_path):
    path = _csv(tmp_path / "short.csv", np.linspace(0.0, 15.0, 6))
    with pytest.raises(ConfigError, match=r"^\[fluid\] profile: .*must cover the channel \[0, ly\] = \[0, 20\]"):
        SimulationConfig(**{**BASE, "D": None, "profile": path})


def test_profile_not_psd_names_y_and_row(tmp_path):
    y = np.linspace(0.0, 20.0, 6)
    rows = [(0.0, 2.0, 1.0, 1.0, -0.5)] * 6
    rows[3] = (0.0, 1.0, 1.0, 1.0, 1.5)  # D_xy^2 > D_xx D_yy at y = 12, row 4
    path = _csv(tmp_path / "bad.csv", y, rows)
    with pytest.raises(ConfigError, match=r"^\[fluid\] profile: .*y = 12 \(row 4\).*eigenvalue -0.5"):
        SimulationConfig(**{**BASE, "D": None, "profile": path})


def test_missing_profile_file():
    with pytest.raises(ConfigError, match=r"^\[fluid\] profile"):
        SimulationConfig(**{**BASE, "D": None, "profile": "/nonexistent/p.csv"})


def test_n_from_volume_fraction_matches_table1_run13():
    # Table 1, run 13: N = 8000 at phi = 7.0e-4, 2 delta / d = 39.3; phi has two printed figures,
    # so N is reproduced to the rounding of phi (0.7 %)
    cfg = SimulationConfig(volume_fraction=7.0e-4, diameter=105.4 / 39.3, tau_v=1018.5, D={})
    assert cfg.n_particles == pytest.approx(8000, rel=7e-3)
    assert cfg.phi == pytest.approx(7.0e-4, rel=1e-3)


def test_defaults_warmup_and_sample_in_tau_v():
    cfg = SimulationConfig(**BASE)  # section 4: warm up 3-5 tau_v, sample 3 tau_v
    assert (cfg.warmup, cfg.sample) == (40.0, 30.0)
    assert (cfg.warmup_steps, cfg.sample_steps) == (40, 30)


def test_frozen_and_read_only_components():
    cfg = SimulationConfig(**BASE)
    with pytest.raises(AttributeError):
        cfg.tau_v = 2.0
    with pytest.raises(TypeError):
        cfg.D["xx"] = 5.0


@pytest.mark.parametrize("change", [
    {},
    dict(n=None, volume_fraction=1e-4, y_boundary="periodic", scheme="euler", D_scale={"xx": 0.0}),
    dict(y_boundary="lees-edwards", shear_rate=0.3, collisions=False, restitution=0.9, seed=7, warmup=0.0),
    dict(turbulence=False, sample_every=3, bins=10, hist_bins=20, hist_width=4.5, threads=2),
])
def test_toml_round_trip(change):
    cfg = SimulationConfig(**{**BASE, **change})
    back = SimulationConfig.from_toml(cfg.to_toml())
    assert back == cfg
    assert back.to_dict() == cfg.to_dict()


def test_from_toml_file_resolves_relative_profile(tmp_path):
    _csv(tmp_path / "p.csv", np.linspace(0.0, 20.0, 5))
    (tmp_path / "c.toml").write_text(
        '[box]\nlx = 40.0\nly = 20.0\nlz = 30.0\n[particles]\nn = 10\ndiameter = 1.0\n'
        '[fluid]\ntau_v = 3.0\nprofile = "p.csv"\n')
    cfg = SimulationConfig.from_toml(tmp_path / "c.toml")
    assert cfg.profile == "p.csv" and pathlib.Path(cfg.profile_path) == tmp_path / "p.csv"
    assert 'profile = "p.csv"' in cfg.to_toml()            # the text does not depend on the working folder
    assert SimulationConfig.from_toml_text(cfg.to_toml(), flow=cfg.flow) == cfg
    assert cfg.replace(n=11).profile_path == cfg.profile_path
    assert float(cfg.flow.mean_velocity(20.0)) == pytest.approx(2.0)  # U = 0.1 y of _csv


@pytest.mark.parametrize("text, where", [
    ("[box]\nlx = 40.0\nwidth = 3\n", "[box] width: unknown key"),
    ("[fluid]\nn = 3\n", "[fluid] n: unknown key (it belongs in [particles])"),
    ("[solver]\nx = 1\n", "[solver]: unknown section"),
    ("[box\n", "invalid TOML"),
])
def test_from_toml_unknown_key_or_section(text, where):
    with pytest.raises(ConfigError) as e:
        SimulationConfig.from_toml(text)
    assert str(e.value).startswith(where), str(e.value)


def test_packaged_default_is_the_api_example():
    cfg = SimulationConfig.from_toml(particles.default_config_path())
    assert (cfg.lx, cfg.ly, cfg.lz, cfg.y_boundary) == (1655.6, 105.4, 662.3, "walls")
    assert (cfg.n_particles, cfg.diameter, cfg.tau_v, cfg.profile) == (8000, 2.682, 1018.5, "couette")
    assert (cfg.dt, cfg.warmup, cfg.sample, cfg.seed, cfg.bins) == (1.0, 4000.0, 3000.0, 1, 40)
