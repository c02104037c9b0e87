"""Dilute boxes: a few particles in a wide box, whose cell cap (4 cells per particle) would
leave fewer than two cells across a periodic axis, against the closed form of a drag-only
flight (D = 0: every particle starts at U(y) and keeps it, x(t) = x0 + U(y0) t)."""
import numpy as np
import pytest

from ffs.particles import SimulationConfig
from ffs.particles.engine import advance, initial_state


def _config(y_boundary, **fluid):
    return SimulationConfig(lx=200.0, ly=105.4, lz=200.0, y_boundary=y_boundary, n=50, diameter=2.0,
                            tau_v=1018.5, dt=1.0, seed=3, **fluid)


@pytest.mark.parametrize("y_boundary, fluid, tol", [
    ("walls", dict(profile="couette", turbulence=False), 1e-9),
    ("lees-edwards", dict(shear_rate=0.27, D={"xx": 0.0, "yy": 0.0, "zz": 0.0}), 1e-9),
    # |v'| ~ 1e-3 sqrt(tau_v D) <= 5e-3: over 40 steps x moves off the drift by < 0.2
    ("walls", dict(profile="couette", D_scale={"xx": 1e-6, "yy": 1e-6, "zz": 1e-6}), 0.2),
])
def test_dilute_box_runs_and_matches_the_drag_only_flight(y_boundary, fluid, tol):
    cfg = _config(y_boundary, **fluid)
    p, flow = cfg.engine_params, cfg.flow
    s0 = initial_state(p, flow, cfg.n_particles)
    assert np.abs(s0.vel).max() * p.dt < p.lx / 2       # far from meeting its own image
    steps = 40
    s1, counts = advance(s0, p, flow, steps)
    assert counts.tolist() == [0, 0]
    x = np.mod(s0.pos[:, 0] + s0.vel[:, 0] * steps * p.dt, p.lx)
    dx = np.abs(s1.pos[:, 0] - x)
    dx = np.minimum(dx, p.lx - dx)
    assert dx.max() < tol
    assert np.abs(s1.pos[:, 1] - s0.pos[:, 1]).max() < tol

