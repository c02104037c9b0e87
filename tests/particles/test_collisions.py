"""Collision prediction and resolution, the event queue, and whole flights vs brute force."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import naive
from ffs.particles._kernels.events import _collide, _heap_pop, _heap_push, _pair_time
from ffs.particles.engine import EngineError, EngineParams, Flow, State, advance, initial_state, \
    min_gap_over_d

# components 0 or of magnitude >= 1e-6 (the twin's textbook root underflows for |w|^2 ~ 1e-390)
vec = st.lists(st.floats(-5, 5).filter(lambda x: x == 0 or abs(x) > 1e-6), min_size=3,
               max_size=3).map(np.array)


@settings(max_examples=300, deadline=None)
@given(vec, vec, st.floats(0.1, 2.0))
def test_pair_time_matches_twin_and_touches(r, w, d):
    t = _pair_time(*r, *w, d * d)
    t_ref = naive._contact_time(r, w, d)
    if math.isinf(t_ref):
        assert math.isinf(t)
        return
    assert t == pytest.approx(t_ref, rel=1e-9, abs=1e-12)
    if r @ r > d * d:        # started apart: at the contact time the spheres just touch
        assert np.linalg.norm(r + w * t) == pytest.approx(d, rel=1e-9)


@settings(max_examples=300, deadline=None)
@given(vec, vec, vec, st.floats(0.0, 1.0))
def test_collision_rule_conserves_and_reverses(va, vb, n, e):
    if np.linalg.norm(n) < 1e-3:
        return
    r = n / np.linalg.norm(n) * 1.3
    w = va - vb
    fx, fy, fz = _collide(va[0], vb[0], *r, *w, e)
    f = np.array([fx, fy, fz])
    va2, vb2 = va - f, vb + f
    nn = r / np.linalg.norm(r)
    np.testing.assert_allclose(va2 + vb2, va + vb, atol=1e-12)          # momentum
    wn, wn2 = w @ nn, (va2 - vb2) @ nn
    if wn < 0:
        assert wn2 == pytest.approx(-e * wn, abs=1e-12)                  # normal part reversed * e
        t1, t2 = w - wn * nn, (va2 - vb2) - wn2 * nn
        np.testing.assert_allclose(t2, t1, atol=1e-12)                   # tangential part kept
        ke = va @ va + vb @ vb
        ke2 = va2 @ va2 + vb2 @ vb2
        # energy lost: (1 - e^2) wn^2 / 2 per unit mass (zero when elastic)
        assert ke2 == pytest.approx(ke - 0.5 * (1 - e * e) * wn * wn, abs=1e-10 * max(ke, 1))
    else:
        assert np.all(f == 0)                                            # separating: untouched


def test_heap_pops_in_time_order():
    """Pops come out sorted by (time, key), ties included (times drawn from a coarse grid)."""
    rng = np.random.default_rng(4)
    t = rng.integers(0, 40, size=500) / 40.0
    ev = np.zeros((500, 8), dtype=np.int64)
    ev[:, 7] = rng.permutation(500)
    ht = np.zeros(500)
    hi = np.zeros(500, dtype=np.int64)
    for k, x in enumerate(t):
        _heap_push(ht, hi, ev, k, x, k)
    out = []
    for size in range(500, 0, -1):
        out.append(hi[0])
        _heap_pop(ht, hi, ev, size)
    np.testing.assert_array_equal(out, np.lexsort((ev[:, 7], t)))


def _free_params(ybc, g=0.0, e=1.0, dt=0.3, L=6.0):
    return EngineParams(lx=L, ly=0.8 * L, lz=1.1 * L, diameter=1.0, tau_v=1e300, dt=dt,
                        y_boundary=ybc, shear_rate=g, restitution=e)


@pytest.mark.parametrize("ybc, g, e", [("walls", 0.0, 1.0), ("walls", 0.0, 0.8), ("periodic", 0.0, 1.0),
                                       ("lees-edwards", 0.7, 1.0), ("lees-edwards", -0.4, 0.9)])
def test_flight_matches_brute_force_twin(ybc, g, e):
    """One step of free flight of 40 dense spheres (no drag, no force: tau_v -> inf, D = 0)
    equals the brute-force event loop over all pairs and images, to round-off."""
    rng = np.random.default_rng(5)
    p = _free_params(ybc, g, e)
    tab = Flow.uniform(p.ly, 0.0, np.zeros((3, 3))).tables()
    for trial in range(3):
        s = initial_state(EngineParams(**{**_asdict(p), "seed": trial}), tab, 40)
        s = State(s.pos, rng.normal(size=(40, 3)), 0, 1.3 if ybc == "lees-edwards" else 0.0)
        s1, counts = advance(s, p, tab, 1)
        P, V, npp, nw = naive.flight(np.array(s.pos), np.array(s.vel), p.dt, (p.lx, p.ly, p.lz), 1.0,
                                     ybc, g, s.le_offset, e)
        assert counts.tolist() == [npp, nw] and npp > 0
        dp = np.abs(s1.pos - P)
        dp = np.minimum(dp, np.abs(dp - [p.lx, 0, p.lz]))
        assert dp.max() < 1e-10 and np.abs(s1.vel - V).max() < 1e-10
        assert min_gap_over_d(s1, p) == pytest.approx(
            naive.min_distance(np.array(s1.pos), (p.lx, p.ly, p.lz), ybc, s1.le_offset), rel=1e-12)


def _asdict(p):
    return {k: getattr(p, k) for k in p.__slots__}


def _hard_sphere_gas(n_steps, chunk):
    """Periodic box, phi = 0.2, no forcing: returns drifts of momentum and energy, counts, gap."""
    N, phi = 400, 0.2
    L = (N * math.pi / 6 / phi) ** (1 / 3)
    p = EngineParams(lx=L, ly=L, lz=L, diameter=1.0, tau_v=1e300, dt=0.05, y_boundary="periodic")
    tab = Flow.uniform(L, 0.0, np.zeros((3, 3))).tables()
    s = initial_state(p, tab, N)
    v = np.random.default_rng(1).normal(size=(N, 3))
    s = State(s.pos, v - v.mean(0))
    P0, E0 = s.vel.sum(0), (s.vel ** 2).sum()
    total = np.zeros(2, dtype=np.int64)
    gap = np.inf
    for _ in range(n_steps // chunk):
        s, c = advance(s, p, tab, chunk)
        total += c
        gap = min(gap, min_gap_over_d(s, p))
    return np.abs(s.vel.sum(0) - P0).max(), abs((s.vel ** 2).sum() / E0 - 1), total, gap


def test_hard_sphere_gas_conserves_momentum_energy_no_overlap():
    dP, dE, counts, gap = _hard_sphere_gas(400, 50)
    assert counts[0] > 15000 and counts[1] == 0
    # round-off: ~sqrt(collisions) * 1e-16 relative (measured 2.4e-14 and 1.0e-14)
    assert dP < 1e-12 and dE < 1e-12
    assert gap >= 1 - 1e-9


def test_hard_sphere_gas_1e5_collisions():
    """Over 1e5 collisions (about 3 s): no overlap, momentum and energy kept."""
    dP, dE, counts, gap = _hard_sphere_gas(2400, 100)
    assert counts[0] > 100_000
    assert dP < 1e-12 and dE < 1e-12    # sqrt(1.1e5) * 1e-16 = 3e-14 (measured 4.2e-14 and 6.0e-14)
    assert gap >= 1 - 1e-9


def _bounce_times(y0, vy, a, b, e, count=200):
    """The first bounce times of a free path between walls y = a, b with wall restitution e:
    t_k = t_1 + (b - a) / |v_y| sum_{j<k} e^-j (the speed after k bounces is e^k |v_y|)."""
    t1 = ((a - y0) if vy < 0 else (b - y0)) / vy
    return t1 + (b - a) / abs(vy) * np.concatenate([[0.0], np.cumsum(e ** -np.arange(1.0, count))])


def _wall_path(y0, vy, t, a, b, e):
    """Closed-form (y, v_y, bounces) at the times t of that path; bounces alternate between
    the wall first met and the other."""
    t = np.asarray(t, dtype=float)
    if vy == 0:
        return np.full_like(t, y0), np.zeros_like(t), np.zeros(t.shape, dtype=int)
    tk = _bounce_times(y0, vy, a, b, e)
    k = np.searchsorted(tk, t, side="right")                   # bounces up to t
    tlast = np.where(k > 0, tk[np.maximum(k - 1, 0)], 0.0)
    at_a = (vy < 0) == (k % 2 == 1)                            # last wall touched is y = a
    start = np.where(k == 0, y0, np.where(at_a, a, b))
    v = vy * (-e) ** k
    return start + v * (t - tlast), v, k


def test_single_sphere_reflects_specularly():
    p = EngineParams(lx=30.0, ly=8.0, lz=30.0, diameter=1.0, tau_v=1e300, dt=0.5, restitution=1.0,
                     wall_restitution=0.6)
    tab = Flow.uniform(p.ly, 0.0, np.zeros((3, 3))).tables()
    # one sphere heading for the lower wall: hits it at t = 0.25 and comes back at 0.6 * 2
    s = State(np.array([[1.0, 1.0, 2.0]]), np.array([[0.3, -2.0, 0.1]]))
    s1, c = advance(s, p, tab, 1)
    assert c.tolist() == [0, 1]
    np.testing.assert_allclose(s1.vel, [[0.3, 1.2, 0.1]], rtol=1e-15)       # v_y -> -0.6 v_y only
    np.testing.assert_allclose(s1.pos, [[1.15, 0.5 + 1.2 * 0.25, 2.05]], rtol=1e-14)


@pytest.mark.parametrize("e_w", [1.0, 0.6])
def test_wall_bounces_follow_closed_form_paths(e_w):
    """Free spheres (no drag, no force: tau_v -> inf, D = 0) that never meet (z lanes 3.5 d
    apart, one common v_z) bounce between the walls y = d/2, ly - d/2: after every step
    y equals the closed-form path of _wall_path (the triangle wave y0 + v_y t folded into
    [d/2, ly - d/2] for e_w = 1), v_y = (-e_w)^k v_y0 after k bounces, v_x and v_z are
    unchanged, and the engine counts the bounces of each step. The end-of-step clamp into
    [d/2, ly - d/2] hides nothing: a missed or mis-timed bounce moves y off the path.
    Walls put no bound on |v_y| dt, so the fastest sphere crosses the channel 3 times a step."""
    p = EngineParams(lx=30.0, ly=8.0, lz=30.0, diameter=1.0, tau_v=1e300, dt=0.5, wall_restitution=e_w)
    tab = Flow.uniform(p.ly, 0.0, np.zeros((3, 3))).tables()
    a, b = 0.5, 7.5
    vy = np.array([0.0, -0.37, -1.1, 2.93, -6.4, 15.7, -40.1, 1e-3])
    n = len(vy)
    y0 = np.array([4.0, 1.3, 6.9, 0.51, 3.3, 7.2, 2.2, 7.4993])
    vx = np.array([0.3, -0.5, 1.1, 0.0, -2.0, 0.7, 0.05, -0.9])
    pos0 = np.column_stack([np.linspace(1.0, 20.0, n), y0, 1.0 + 3.5 * np.arange(n)])
    vel0 = np.column_stack([vx, vy, np.full(n, 0.13)])
    nsteps = 12
    t = p.dt * np.arange(1, nsteps + 1)
    ref = [_wall_path(y0[i], vy[i], t, a, b, e_w) for i in range(n)]
    Y = np.array([r[0] for r in ref]).T              # (steps, particles)
    VY = np.array([r[1] for r in ref]).T
    K = np.array([r[2] for r in ref]).T
    assert np.diff(K, axis=0, prepend=0).max() >= 2 and K[-1, -1] == 1   # 2+ bounces in a step
    # no bounce within 1e-6 of a step's end, so the count of each step is well defined
    tb = np.concatenate([_bounce_times(y0[i], vy[i], a, b, e_w) for i in range(n) if vy[i] != 0])
    tb = tb[tb <= t[-1]]
    assert np.abs(tb / p.dt - np.round(tb / p.dt)).min() * p.dt > 1e-6
    if e_w == 1.0:                                   # triangle wave
        u = np.mod(y0 - a + np.outer(t, vy), 2 * (b - a))
        np.testing.assert_allclose(Y, a + np.minimum(u, 2 * (b - a) - u), rtol=1e-12)
    s = State(pos0, vel0)
    walls = []
    for k in range(nsteps):
        s, c = advance(s, p, tab, 1)
        assert c[0] == 0
        walls.append(int(c[1]))
        np.testing.assert_allclose(s.pos[:, 1], Y[k], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(s.vel[:, 1], VY[k], rtol=1e-13, atol=0)
        np.testing.assert_array_equal(s.vel[:, [0, 2]], vel0[:, [0, 2]])
        dx = np.abs(s.pos[:, [0, 2]] - (pos0[:, [0, 2]] + t[k] * vel0[:, [0, 2]]) % [p.lx, p.lz])
        assert np.minimum(dx, np.abs(dx - [p.lx, p.lz])).max() < 1e-12
    np.testing.assert_array_equal(walls, np.diff(np.concatenate([[0], K.sum(1)])))
    # one call of nsteps (one collision window over several steps) gives the same
    s12, c12 = advance(State(pos0, vel0), p, tab, nsteps)
    assert c12.tolist() == [0, K[-1].sum()]
    np.testing.assert_array_equal(s12.pos, s.pos)
    np.testing.assert_array_equal(s12.vel, s.vel)


def test_forced_spheres_in_a_channel_never_overlap():
    """Many spheres with forcing and collisions: no overlap, walls met. (That y stays in
    [d/2, ly - d/2] is enforced by the end-of-step clamp; the bounces themselves are
    checked by the closed-form paths above and by the brute-force twin.)"""
    p = EngineParams(lx=30.0, ly=8.0, lz=30.0, diameter=1.0, tau_v=5.0, dt=0.5)
    tab = Flow.uniform(p.ly, 0.0, np.diag([0.5, 0.5, 0.5])).tables()
    s = initial_state(p, tab, 300)
    walls = 0
    for _ in range(20):
        s, c = advance(s, p, tab, 5)
        walls += c[1]
        assert s.pos[:, 1].min() >= 0.5 and s.pos[:, 1].max() <= 7.5
        assert min_gap_over_d(s, p) >= 1 - 1e-9
    assert walls > 100


def test_event_cap_raises():
    p = _free_params("periodic")
    tab = Flow.uniform(p.ly, 0.0, np.zeros((3, 3))).tables()
    s = initial_state(p, tab, 40)
    s = State(s.pos, np.random.default_rng(0).normal(size=(40, 3)))
    with pytest.raises(EngineError, match="collapse"):
        advance(s, p, tab, 1, max_events_per_step=2)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_one_sphere_faster_than_half_a_period_per_step_raises(axis):
    """A single sphere that could reach its own periodic image within a step is refused, even
    among slow ones (the collision cells are sized for most particles, not the fastest)."""
    p = _free_params("periodic", L=20.0)
    tab = Flow.uniform(p.ly, 0.0, np.zeros((3, 3))).tables()
    s = initial_state(p, tab, 400)         # many slow spheres: the rms speed stays small
    v = 0.01 * np.random.default_rng(1).normal(size=(400, 3))
    v[7, axis] = 0.6 * (p.lx, p.ly, p.lz)[axis] / p.dt      # 0.6 of the period per step
    with pytest.raises(EngineError, match="own periodic image"):
        advance(State(s.pos, v), p, tab, 1)
    v[7, axis] = 0.1 * (p.lx, p.ly, p.lz)[axis] / p.dt      # 0.1 (+ d for the spheres): allowed
    advance(State(s.pos, v), p, tab, 1)


@pytest.mark.parametrize("ybc", ["walls", "lees-edwards"])
def test_flight_with_fast_particles_matches_brute_force(ybc):
    """A few spheres 15 times faster than the rest: after they hit others, boxes outgrow the
    cells (overflow nodes, linear overflow list) and the flight must still be exact."""
    rng = np.random.default_rng(8)
    p = _free_params(ybc, 0.3 if ybc == "lees-edwards" else 0.0, dt=0.25, L=16.0)
    tab = Flow.uniform(p.ly, 0.0, np.zeros((3, 3))).tables()
    for trial in range(3):
        s = initial_state(EngineParams(**{**_asdict(p), "seed": 10 + trial}), tab, 250)
        v = 0.3 * rng.normal(size=(250, 3))
        v[:6] *= 15.0
        s = State(s.pos, v, 0, 2.0 if ybc == "lees-edwards" else 0.0)
        s1, counts = advance(s, p, tab, 1)
        P, V, npp, nw = naive.flight(np.array(s.pos), np.array(s.vel), p.dt, (p.lx, p.ly, p.lz), 1.0,
                                     ybc, p.shear_rate, s.le_offset)
        assert counts.tolist() == [npp, nw] and npp > 0
        dp = np.abs(s1.pos - P)
        dp = np.minimum(dp, np.abs(dp - [p.lx, 0, p.lz]))
        assert dp.max() < 1e-9 and np.abs(s1.vel - V).max() < 1e-9


def test_steps_with_kicks_match_twin():
    """Three whole steps (kick at the start position, flight, maps) in a channel with a
    y-dependent flow equal the twins composed in the same order."""
    from scipy.interpolate import CubicSpline
    ly = 8.0
    y = np.linspace(0, ly, 7)
    vals = np.column_stack([0.2 * (y - ly / 2), 0.5 + 0.1 * np.sin(y), 0.3 + 0 * y, 0.4 + 0 * y,
                            -0.1 + 0 * y, 0.05 + 0 * y, 0.02 * y])
    cs = CubicSpline(y, vals, axis=0)
    tab = (y, np.ascontiguousarray(np.transpose(cs.c[::-1], (1, 2, 0))))
    p = EngineParams(lx=10.0, ly=ly, lz=10.0, diameter=1.0, tau_v=3.0, dt=0.4, seed=4)
    s = initial_state(p, tab, 50)
    from ffs.particles._kernels.kicks import scheme_constants
    c_decay, c_noise = scheme_constants("exact", p.dt, p.tau_v)
    P, V = np.array(s.pos), np.array(s.vel)
    npp = nw = 0
    for step in range(3):
        V = naive.kick(P, V, tab[0], tab[1], c_decay, c_noise, p.seed, step)
        P, V, a, b = naive.flight(P, V, p.dt, (p.lx, p.ly, p.lz), 1.0)
        npp += a
        nw += b
    s3, counts = advance(s, p, tab, 3)
    assert counts.tolist() == [npp, nw]
    dp = np.abs(s3.pos - P)
    dp = np.minimum(dp, np.abs(dp - [p.lx, 0, p.lz]))
    assert dp.max() < 1e-9 and np.abs(s3.vel - V).max() < 1e-9


@pytest.mark.parametrize("ybc, phi", [("periodic", 0.25), ("walls", 0.2)])
def test_many_collisions_per_step_match_brute_force(ybc, phi):
    """Dense spheres and a step of about one collision time: chains of collisions inside a
    step, so spheres leave their recorded cells and must be found through the overflow
    nodes (with the overflow entry switched off, 5 of 24 such steps went wrong)."""
    n = 80
    L = (n * math.pi / 6 / phi) ** (1 / 3)
    tab = Flow.uniform(L, 0.0, np.zeros((3, 3))).tables()
    for seed in range(6):
        p = EngineParams(lx=L, ly=L, lz=L, diameter=1.0, tau_v=1e300, dt=0.3, y_boundary=ybc,
                         seed=seed)
        s = initial_state(p, tab, n)
        s = State(s.pos, np.random.default_rng(seed).normal(size=(n, 3)))
        s1, counts = advance(s, p, tab, 1)
        P, V, npp, nw = naive.flight(np.array(s.pos), np.array(s.vel), p.dt, (L, L, L), 1.0, ybc)
        assert counts.tolist() == [npp, nw] and npp > n / 2
        dp = np.abs(s1.pos - P)
        dp = np.minimum(dp, np.abs(dp - [L, 0 if ybc == "walls" else L, L]))
        assert dp.max() < 1e-8 and np.abs(s1.vel - V).max() < 1e-8
