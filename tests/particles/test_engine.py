"""The engine against theory/: stationary OU statistics, uniform shear, restarts, threads."""
import dataclasses
import math

import numba
import numpy as np
import pytest
from scipy import linalg, stats

from ffs import theory
from ffs.particles._kernels.records import Events, Flags, Kick, Lattice, Overflow, Pairs, Rows, Stepping, Window, \
    make_box
from ffs.particles.engine import EngineError, EngineParams, Flow, State, Stepper, advance, initial_state, \
    min_gap_over_d
from ffs.flow.profiles import as_flow

# the paper's tensor tau_v^2 D (section 3.1, fig. 3): xx, yy, zz, xy
TAU2D = np.array([[210.34, -17.40, 0.0], [-17.40, 4.46, 0.0], [0.0, 0.0, 31.51]])
BOX = dict(lx=400.0, ly=400.0, lz=400.0, diameter=1.0)


def _cov_se(T, n):
    """Standard error of each sample covariance element of n independent N(0, T) vectors."""
    d = np.diag(T)
    return np.sqrt((np.outer(d, d) + T ** 2) / n)


def _fluct(state, tables):
    U = as_flow(tables).mean_velocity(state.pos[:, 1])
    v = np.array(state.vel)
    v[:, 0] -= U
    return v


# ---------------------------------------------------------------------------- validation

@pytest.mark.parametrize("field, value", [
    ("lx", 0.0), ("ly", -1.0), ("lz", math.inf), ("diameter", 0.0), ("tau_v", -2.0), ("dt", 0.0),
    ("y_boundary", "slab"), ("restitution", 1.5), ("wall_restitution", -0.1), ("scheme", "rk4"),
    ("seed", -1), ("threads", 0), ("collisions", "yes"),
])
def test_params_reject_bad_fields(field, value):
    kw = dict(lx=10.0, ly=10.0, lz=10.0, diameter=1.0, tau_v=1.0, dt=0.1)
    kw[field] = value
    with pytest.raises(ValueError, match=field):
        EngineParams(**kw)


def test_params_cross_checks():
    with pytest.raises(ValueError, match="shear_rate"):
        EngineParams(lx=10, ly=10, lz=10, diameter=1, tau_v=1, dt=0.1, shear_rate=0.1)
    with pytest.raises(ValueError, match="diameter"):
        EngineParams(lx=10, ly=1, lz=10, diameter=1, tau_v=1, dt=0.1)
    with pytest.raises(ValueError, match="dt"):
        EngineParams(lx=10, ly=10, lz=10, diameter=1, tau_v=1, dt=2.5, scheme="euler")


def test_state_is_read_only_and_checked():
    s = State(np.zeros((2, 3)), np.ones((2, 3)), 3)
    with pytest.raises(ValueError):
        s.pos[0, 0] = 1.0
    with pytest.raises(ValueError, match="vel"):
        State(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(ValueError, match="step"):
        State(np.zeros((2, 3)), np.ones((2, 3)), -1)


def test_state_handed_over_by_the_engine_is_checked_not_copied():
    """The engine's own arrays become the returned State without a copy, read-only, and a
    non-finite value (found by the sum, or by the full test when the sum overflows) raises."""
    pos, vel = np.zeros((4, 3)), np.ones((4, 3))
    s = State._handed_over(pos, vel, np.int64(7), 0.5)
    assert s.pos is pos and s.vel is vel and not vel.flags.writeable
    assert s.step == 7 and type(s.step) is int and s.le_offset == 0.5 and s.n == 4
    for bad in (np.nan, np.inf):
        v = np.ones((4, 3))
        v[2, 1] = bad
        with pytest.raises(EngineError, match="vel"):
            State._handed_over(np.zeros((4, 3)), v, 0, 0.0)
    huge = np.full((4, 3), 1e308)                 # the sum overflows, every value is finite
    assert State._handed_over(np.zeros((4, 3)), huge, 0, 0.0).vel is huge


def test_tables_must_cover_channel():
    p = EngineParams(lx=10, ly=10, lz=10, diameter=1, tau_v=1, dt=0.1)
    knots, coef = Flow.uniform(5.0, 0.0, np.eye(3)).tables()
    with pytest.raises(ValueError, match="cover"):
        initial_state(p, (knots, coef), 5)


# ---------------------------------------------------------------------------- initial state

def test_initial_state_non_overlapping_and_local_gaussian():
    tau, g = 4.0, 0.02
    D = TAU2D / 100.0
    p = EngineParams(lx=300.0, ly=100.0, lz=300.0, diameter=2.0, tau_v=tau, dt=1.0, seed=3)
    tab = Flow.uniform(p.ly, g, D).tables()
    s = initial_state(p, tab, 20000)
    assert s.pos[:, 1].min() >= 1.0 and s.pos[:, 1].max() <= 99.0
    assert min_gap_over_d(s, p) >= 1.0
    v = _fluct(s, tab)
    T = tau * D
    # mean within 5 SE, covariance within 5 SE of tau_v D (independent draws)
    assert np.all(np.abs(v.mean(0)) < 5 * np.sqrt(np.diag(T) / len(v)))
    assert np.all(np.abs(np.cov(v.T) - T) < 5 * _cov_se(T, len(v)))


def test_initial_state_refuses_impossible_density():
    p = EngineParams(lx=10, ly=10, lz=10, diameter=1, tau_v=1, dt=0.1, y_boundary="periodic")
    tab = Flow.uniform(10, 0.0, np.eye(3)).tables()
    with pytest.raises(ValueError, match="volume_fraction"):
        initial_state(p, tab, 800)           # phi = 0.42
    with pytest.raises(ValueError, match="^n: 640 particles .* cannot exceed about 0.29"):
        initial_state(p, tab, 640)           # phi = 0.335: more than the placement reaches (about 0.30)
    with pytest.raises(ValueError, match="^n: must be >= 1"):
        initial_state(p, tab, 0)


# ---------------------------------------------------------------------------- statistics

@pytest.mark.parametrize("tau", [5.0, 60.0])
def test_homogeneous_paper_tensor_no_collisions(tau):
    """Section 3.1: from rest, <v_i v_j>(t) = theory.ou_covariance (-> tau_v D), Gaussian marginals.

    1e5 non-interacting particles are independent samples: tolerance 5 standard errors
    (2.2 % on a variance).
    """
    D = TAU2D / tau ** 2
    p = EngineParams(**BOX, tau_v=tau, dt=tau / 8, y_boundary="periodic", collisions=False, seed=11)
    tab = Flow.uniform(p.ly, 0.0, D).tables()
    s0 = initial_state(p, tab, 100_000)
    s = State(s0.pos, np.zeros_like(s0.vel))
    nsteps = 64                                   # t = 8 tau_v
    s, _ = advance(s, p, tab, nsteps)
    T = theory.ou_covariance(nsteps * p.dt, tau, D)
    np.testing.assert_allclose(T, tau * D, rtol=1e-6)
    v = np.array(s.vel)
    assert np.all(np.abs(np.cov(v.T) - T) < 5 * _cov_se(T, len(v)))
    for k in range(3):
        assert stats.kstest(v[:, k] / math.sqrt(T[k, k]), "norm").pvalue > 1e-3


@pytest.mark.parametrize("ratio", [0.4, 0.2, 0.1])
def test_both_schemes_converge_as_dt_shrinks(ratio):
    """Homogeneous, no collisions. Exact OU step: tau_v D at every dt. Euler (eq. 2.10):
    the stationary covariance of v <- (1 - a) v + sqrt(2 dt) L zeta, a = dt/tau_v, is
    2 dt D / (1 - (1 - a)^2) = tau_v D / (1 - a/2): first order in dt, so the schemes agree
    as dt -> 0. Each simulated covariance is within 5 SE of its closed form."""
    tau = 10.0
    D = TAU2D / tau ** 2
    n = 20000
    out = {}
    for scheme in ("exact", "euler"):
        p = EngineParams(**BOX, tau_v=tau, dt=ratio * tau, y_boundary="periodic", collisions=False,
                         scheme=scheme, seed=5)
        tab = Flow.uniform(p.ly, 0.0, D).tables()
        s, _ = advance(initial_state(p, tab, n), p, tab, int(round(12 / ratio)))
        out[scheme] = np.cov(np.array(s.vel).T)
    T_exact = tau * D
    T_euler = tau * D / (1 - ratio / 2)
    assert np.all(np.abs(out["exact"] - T_exact) < 5 * _cov_se(T_exact, n))
    assert np.all(np.abs(out["euler"] - T_euler) < 5 * _cov_se(T_euler, n))
    # the Euler bias is resolved (> 5 SE) and shrinks linearly: (T_euler - tau D) / (tau D) = a / (2 - a)
    rel = out["euler"][0, 0] / out["exact"][0, 0] - 1
    assert abs(rel - ratio / (2 - ratio)) < 5 * math.sqrt(2 * 2 / n)


def _discrete_shear_covariance(tau, D, g, dt, scheme):
    """Stationary covariance of the kick-then-drift scheme under uniform shear g.

    v' <- M (c v' + c_n L zeta), M = I - g dt e_x e_y^T (the drift moves the particle to
    where U differs by g v'_y dt): Sigma = (cM) Sigma (cM)^T + c_n^2 M D M^T."""
    if scheme == "exact":
        c, cn2 = math.exp(-dt / tau), tau * -math.expm1(-2 * dt / tau)
    else:
        c, cn2 = 1 - dt / tau, 2 * dt
    M = np.eye(3)
    M[0, 1] = -g * dt
    return linalg.solve_discrete_lyapunov(c * M, cn2 * M @ D @ M.T)


@pytest.mark.parametrize("scheme", ["exact", "euler"])
def test_uniform_shear_lees_edwards_matches_theory(scheme):
    """Uniform shear St = shear_rate tau_v = 1.5, Lees-Edwards, no collisions.

    The simulated covariance is within 5 SE of the scheme's discrete closed form, which
    tends to theory.shear_temperature at first order in dt (checked on a dt sequence)."""
    tau, g = 20.0, 0.075
    D = TAU2D / tau ** 2
    T_cont = theory.shear_temperature(tau, D, g)
    errs = [np.abs(_discrete_shear_covariance(tau, D, g, h, scheme) - T_cont).max()
            for h in (1.0, 0.5, 0.25)]
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(order - 1) < 0.15)
    dt = 1.0
    p = EngineParams(**BOX, tau_v=tau, dt=dt, y_boundary="lees-edwards", shear_rate=g,
                     collisions=False, scheme=scheme, seed=9)
    tab = Flow.uniform(p.ly, g, D).tables()
    n = 20000
    s, _ = advance(initial_state(p, tab, n), p, tab, 300)    # 15 tau_v
    assert 0 <= s.le_offset < p.lx
    np.testing.assert_allclose(s.le_offset, (300 * g * p.ly * dt) % p.lx, rtol=1e-9)
    v = _fluct(s, tab)
    T = _discrete_shear_covariance(tau, D, g, dt, scheme)
    assert np.all(np.abs(np.cov(v.T) - T) < 5 * _cov_se(T, n))
    assert abs(T[0, 0] / T_cont[0, 0] - 1) < 0.05   # dt = tau_v / 20 is close to continuous time


def test_collisions_preserve_maxwellian_with_isotropic_forcing():
    """Isotropic D with elastic collisions: the Maxwellian N(0, tau_v D) is stationary
    (collisions conserve it, the exact kick keeps it), so at any dt <v_i v_j> = tau_v D.
    Snapshots 2 tau_v apart over 1500 particles; tolerance 5 SE with the snapshots treated as
    independent (the velocity autocorrelation decays within ~tau_v)."""
    tau, d0 = 2.0, 0.5
    n, phi = 1500, 0.1
    L = (n * math.pi / 6 / phi) ** (1 / 3)
    p = EngineParams(lx=L, ly=L, lz=L, diameter=1.0, tau_v=tau, dt=0.2, y_boundary="periodic", seed=2)
    tab = Flow.uniform(L, 0.0, d0 * np.eye(3)).tables()
    s = initial_state(p, tab, n)
    covs = []
    total = np.zeros(2, dtype=np.int64)
    for _ in range(6):
        s, c = advance(s, p, tab, 10)
        total += c
        covs.append(np.cov(np.array(s.vel).T))
    assert total[0] > 10 * n                         # many collisions per particle
    T = tau * d0 * np.eye(3)
    assert np.all(np.abs(np.mean(covs, 0) - T) < 5 * _cov_se(T, 6 * n))
    assert min_gap_over_d(s, p) >= 1 - 1e-9


# ---------------------------------------------------------------------------- exactness

def _channel(threads=1, ybc="walls", g=0.0):
    """A small dense system with forcing, drag, mean shear and inelastic collisions."""
    p = EngineParams(lx=120.0, ly=30.0, lz=60.0, diameter=1.5, tau_v=8.0, dt=0.5, y_boundary=ybc,
                     shear_rate=g, seed=123, threads=threads, restitution=0.95)
    D = np.array([[0.4, -0.1, 0.0], [-0.1, 0.2, 0.05], [0.0, 0.05, 0.3]])
    return p, Flow.uniform(p.ly, 0.02 if ybc == "walls" else g, D).tables()


@pytest.mark.parametrize("ybc, g", [("walls", 0.0), ("lees-edwards", 0.05)])
def test_restart_is_bit_exact(ybc, g):
    p, tab = _channel(ybc=ybc, g=g)
    s0 = initial_state(p, tab, 1500)
    a, ca = advance(s0, p, tab, 40)
    b1, cb1 = advance(s0, p, tab, 20)
    b2, cb2 = advance(State(b1.pos.copy(), b1.vel.copy(), b1.step, b1.le_offset), p, tab, 20)
    assert ca[0] > 0
    np.testing.assert_array_equal(a.pos, b2.pos)
    np.testing.assert_array_equal(a.vel, b2.vel)
    assert a.step == b2.step == 40 and a.le_offset == b2.le_offset
    np.testing.assert_array_equal(ca, cb1 + cb2)
    # pure: the same call again gives the same bits, the input is untouched
    again, _ = advance(s0, p, tab, 40)
    np.testing.assert_array_equal(again.vel, a.vel)


@pytest.mark.parametrize("threads", [2, 3])
def test_results_do_not_depend_on_thread_count(threads):
    """The same bits on 1, 2 and 3 threads: the kick passes split the rows into as many
    blocks (3 blocks of 500 rows, not a multiple of the kick's 64, on at most numba's threads)."""
    p1, tab = _channel(threads=1)
    p2, _ = _channel(threads=threads)
    s0 = initial_state(p1, tab, 1500)
    a, ca = advance(s0, p1, tab, 10)
    b, cb = advance(s0, p2, tab, 10)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.vel, b.vel)
    np.testing.assert_array_equal(ca, cb)


@pytest.mark.parametrize("threaded", [False, True])
def test_work_arrays_take_at_most_300_bytes_per_particle(threaded):
    """The work arrays of 20000 particles (rows sorted in space), counted by what numpy
    allocates (tracemalloc), against the count of Stepper.work_nbytes and the bound of
    docs/performance.md ("Memory"); with threads, klo and khi share the memory of ebox."""
    import tracemalloc
    from ffs.particles._kernels.stepper import SORT_EVERY, SORT_MIN, new_workspace, workspace_nbytes
    n = SORT_MIN
    new_workspace(1000, True, 2000.0, 105.4, 800.0, SORT_EVERY, threaded)   # loads the kernels it calls
    tracemalloc.start()
    try:
        ws = new_workspace(n, True, 2000.0, 105.4, 800.0, SORT_EVERY, threaded)
        allocated = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert workspace_nbytes(ws) <= allocated <= workspace_nbytes(ws) + 20_000    # + the Python objects
    assert allocated / n <= 300
    if threaded:
        assert np.shares_memory(ws.klo, ws.ebox) and np.shares_memory(ws.khi, ws.ebox)
        assert not np.shares_memory(ws.klo, ws.khi)


def _run_raw(p, tab, s0, nsteps, sort_every, window_steps, event_rows=None):
    """The step loop called directly, with a chosen row sorting and collision window, and
    optionally an event store (ev, evt, ht, hi) of ``event_rows`` rows to begin with.
    Returns pos, vel, counts, the Lees-Edwards offset and the grown work arrays."""
    from ffs.particles._kernels.stepper import GROWN, _run_steps_serial, new_workspace
    pos, vel = np.array(s0.pos), np.array(s0.vel)
    counts = np.zeros(2, dtype=np.int64)
    ws = new_workspace(s0.n, True, p.lx, p.ly, p.lz, sort_every)
    if event_rows is not None:
        ws = ws._replace(**{name: np.zeros((event_rows,) + getattr(ws, name).shape[1:],
                                           dtype=getattr(ws, name).dtype) for name in ("ev", "evt", "ht", "hi")})
    run = Stepping(p.dt, True, p.restitution, 1.0, 10 ** 6, sort_every, window_steps)
    status, off, grown = _run_steps_serial(pos, vel, _kick(p, tab), _box(p), run, 0, nsteps, 0.0, False, True, True,
                                           counts, ws)
    assert status == 0 and counts[0] > 0
    return pos, vel, counts, off, dict(zip(GROWN, grown))


def _kick(p, tab):
    """The Kick record of parameters p and tables tab."""
    from ffs.particles._kernels.flowkernel import make_lut
    from ffs.particles._kernels.kicks import kick_words, scheme_constants
    knots, coef = tab
    return Kick(knots, coef, *make_lut(knots), *scheme_constants(p.scheme, p.dt, p.tau_v), p.seed,
                kick_words(p.threads))


def _box(p):
    """The Box record of parameters p."""
    return make_box(p.lx, p.ly, p.lz, p.diameter, {"walls": 0, "periodic": 1, "lees-edwards": 2}[p.y_boundary],
                    p.shear_rate)


def _build(w, pos, vel, k, dt, box, pairs=None):
    """_serial.build_window on the work arrays ``w`` (a Workspace) for rows (pos, vel):
    returns (status, steps of the window, Pairs)."""
    from ffs.particles._kernels.serial import build_window
    return build_window(Rows(w.ids, pos, vel, w.tref, w.cnt), Window(w.wbox, w.nw, w.outside),
                        Pairs(w.pairs if pairs is None else pairs, 0, w.adj_start, w.adj),
                        Lattice(w.cstart, w.ent, w.ek, w.grid), w.klo, w.khi, w.ebox, k, dt, box)


def _pairs_brute_force(wbox, outside, lx, lz):
    """Every (a < b, image of b in x and z) whose window boxes overlap, neither outside."""
    found = set()
    inside = np.flatnonzero(~outside)
    for ia, a in enumerate(inside):
        for b in inside[ia + 1:]:
            for mx in (-1, 0, 1):
                for mz in (-1, 0, 1):
                    sx, sz = mx * lx, mz * lz
                    if (wbox[a, 0] <= wbox[b, 1] + sx and wbox[b, 0] + sx <= wbox[a, 1]
                            and wbox[a, 2] <= wbox[b, 3] and wbox[b, 2] <= wbox[a, 3]
                            and wbox[a, 4] <= wbox[b, 5] + sz and wbox[b, 4] + sz <= wbox[a, 5]):
                        found.add((a, b, mx, mz))
    return found


@pytest.mark.parametrize("ybc, n, box, k", [("walls", 900, (40.0, 20.0, 30.0), 3),
                                            pytest.param("periodic", 1500, (40.0, 30.0, 30.0), 1, marks=pytest.mark.slow),
                                            pytest.param("walls", 1500, (300.0, 60.0, 200.0), 6, marks=pytest.mark.slow),
                                            ("periodic", 600, (30.0, 30.0, 25.0), 1),
                                            ("walls", 600, (30.0, 20.0, 25.0), 4)])  # 2 cells in z
def test_pair_list_matches_brute_force_in_any_chunks(ybc, n, box, k):
    """The half-shell scan of _build_window (branch-free per entry, in chunks) lists exactly
    the pairs and images whose window boxes overlap, found here over all pairs and images;
    scanned in 1 to 13 chunks (each with room for the whole list), with the boxes read
    through the entries or from a copy in entry order, it packs the same list, and a pair
    store of one row is regrown to hold it."""
    from ffs.particles._kernels.serial import scan_pairs
    from ffs.particles._kernels.stepper import new_workspace
    lx, ly, lz = box
    p = EngineParams(lx=lx, ly=ly, lz=lz, diameter=1.0, tau_v=2.0, dt=0.3, y_boundary=ybc, seed=5)
    tab = Flow.uniform(ly, 0.0, np.eye(3) * 0.8).tables()
    s = initial_state(p, tab, n)
    pos, vel = np.array(s.pos), np.array(s.vel)
    vel[:5] *= 12.0         # a few faster than the cells: outside the window, in no pair
    w = new_workspace(n, True, lx, ly, lz, 0)
    status, _, listed_pairs = _build(w, pos, vel, k, p.dt, _box(p), pairs=np.zeros((1, 4), dtype=np.int32))
    pairs, npairs = listed_pairs.pairs, listed_pairs.npairs
    w = w._asdict()
    assert status == 0 and npairs > 20 and w["outside"][:5].any()    # so that the comparison bites
    listed = [tuple(int(v) for v in row) for row in pairs[:npairs]]
    assert len(set(listed)) == npairs               # each (pair, image) once
    assert set(listed) == _pairs_brute_force(w["wbox"], w["outside"][:n], lx, lz)
    nx, ny, nz = (int(v) for v in w["grid"][:3])
    for nchunk, by_entry in ((1, False), (2, True), (3, False), (7, True), (13, False)):
        rows = nchunk * (npairs + 1)
        store = np.full((rows, 4), -7, dtype=np.int32)
        counts = np.zeros(nchunk, dtype=np.int64)
        boxes = w["wbox"][w["ent"]] if by_entry else w["wbox"]     # the parallel scan's copy
        scan_pairs(n, w["ids"], w["ent"], w["ek"], boxes, by_entry, w["cstart"], store, counts, nx, ny, nz,
                   lx, lz)
        assert counts.sum() == npairs
        cap = rows // nchunk
        packed = np.concatenate([store[j * cap:j * cap + counts[j]] for j in range(nchunk)])
        np.testing.assert_array_equal(packed, pairs[:npairs])


@pytest.mark.parametrize("ybc", ["walls", "periodic"])
def test_fresh_window_boxes_contain_the_first_step(ybc):
    """The flight skips the containment test in the first step of a window (``fresh``): every
    particle not outside the window must pass it there, in floating point. Velocities of
    every scale (1e-12 to 10 d per step, zeros and signed zeros), particles on the walls,
    windows of 1 to 8 steps and time steps from 1e-3 to 10."""
    from ffs.particles._kernels.collisions import _contained
    from ffs.particles._kernels.stepper import new_workspace
    rng = np.random.default_rng(11)
    ly, d = 200.0, 1.0
    ylo, yhi = 0.5 * d, ly - 0.5 * d
    box = make_box(600.0, ly, 500.0, d, {"walls": 0, "periodic": 1}[ybc], 0.0)
    checked = 0
    for trial in range(24):
        n = 400
        dt = float(10.0 ** rng.uniform(-3, 1))
        pos = np.column_stack([rng.uniform(0, 600.0, n), rng.uniform(ylo, yhi, n), rng.uniform(0, 500.0, n)])
        pos[:20, 1] = ylo
        pos[20:40, 1] = yhi
        vel = rng.standard_normal((n, 3)) * 10.0 ** rng.uniform(-12, 1, (n, 1)) / dt
        vel[40:60] = 0.0
        vel[60:70] = -0.0
        w = new_workspace(n, True, 600.0, ly, 500.0, 0)
        k = int(rng.integers(1, 9))
        status, _, _ = _build(w, pos, vel, k, dt, box)
        assert status == 0
        for i in np.flatnonzero(~w.outside):
            assert _contained(*pos[i], *vel[i], *w.wbox[i], dt, box)
            checked += 1
    assert checked > 5000       # of 9600: most particles are inside their windows, so the check bites


@pytest.mark.parametrize("ybc", ["walls", "periodic"])
def test_flight_goes_on_when_the_event_store_fills(ybc):
    """The flight queues events in arrays it cannot enlarge (its kernels run without
    reference counting); when they are full it returns, and after they are doubled it
    repeats the cut look-up and goes on (_flight, NEED_ROOM). A very dense box
    (phi = 0.12), started from stores of 1, 100 and 300 rows (cut at different points),
    must give the bits of a store with ample room."""
    p = EngineParams(lx=15.0, ly=15.0, lz=15.0, diameter=1.0, tau_v=2.0, dt=0.2, y_boundary=ybc, seed=9)
    tab = Flow.uniform(p.ly, 0.0, np.eye(3) * 0.5).tables()
    s0 = initial_state(p, tab, 800)
    ref = _run_raw(p, tab, s0, 20, 0, 2, event_rows=100_000)
    assert len(ref[4]["ev"]) == 100_000                   # never full
    assert ref[2][0] > 20 * s0.n / 10      # more than 0.1 collisions per particle and step
    for rows in (1, 100, 300):
        got = _run_raw(p, tab, s0, 20, 0, 2, event_rows=rows)
        assert len(got[4]["ev"]) > rows                   # it was full at least once
        for a, b in zip(got[:4], ref[:4]):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("ybc, boost", [("walls", 1.0), ("periodic", 1.0), ("walls", 3.0),
                                        pytest.param("periodic", 3.0, marks=pytest.mark.slow)])
def test_flight_cut_at_any_event_gives_the_same_step(ybc, boost):
    """One step of the flight in a very dense box, with event stores of r rows for about 450
    lengths r up to the number the step stores: each cut (in every phase of
    _flight) must give the bits of the uncut step. With the velocities boosted after the window was
    built every particle has left its window box, and the look-ups at the start of the step
    are cut too. The flags of the parallel binding's _flag_pass (here compiled serially) give
    the same step."""
    from ffs.particles._kernels.flight import _flag_pass_src, _flight_window
    from ffs.particles._kernels.serial import kick_pass
    from ffs.particles._kernels.stepper import new_workspace
    p = EngineParams(lx=15.0, ly=15.0, lz=15.0, diameter=1.0, tau_v=2.0, dt=0.2, y_boundary=ybc, seed=9)
    tab = Flow.uniform(p.ly, 0.0, np.eye(3) * 0.5).tables()
    s = advance(initial_state(p, tab, 800), p, tab, 5)[0]
    box = _box(p)
    w = new_workspace(s.n, True, p.lx, p.ly, p.lz, 0, True)    # with the rows of the threaded flags
    pos, vel = np.array(s.pos), np.array(s.vel)
    kick_pass(w.ids, pos, vel, _kick(p, tab), s.step)
    _, _, pairs = _build(w, pos, vel, 2, p.dt, box)
    w = w._asdict()
    w.update(pos=pos, vel=vel * boost)

    flag_pass = numba.njit(_flag_pass_src)

    def flight(rows, flagged=False):
        a = {k: np.array(v) for k, v in w.items()}
        for k in ("ev", "evt", "ht", "hi"):
            a[k] = np.zeros((rows,) + a[k].shape[1:], dtype=a[k].dtype)
        win = Window(a["wbox"], a["nw"], a["outside"])
        flags = Flags(a["escaped"], a["wflag"], a["esc"], a["wcand"])
        if flagged:
            flag_pass(a["pos"], a["vel"], win, flags, p.dt, box, boost == 1.0)
        out = _flight_window(Rows(a["ids"], a["pos"], a["vel"], a["tref"], a["cnt"]), win,
                             Pairs(pairs.pairs, pairs.npairs, a["adj_start"], pairs.adj), flags,
                             Lattice(a["cstart"], a["ent"], a["ek"], a["grid"]),
                             Overflow(a["head"], a["nodes"], a["orng"], a["touched"], a["touched_count"],
                                      a["ovf_flag"], a["ovf_list"], a["ovf_meta"]),
                             Events(a["ev"], a["evt"], a["ht"], a["hi"], a["ev_meta"]), box, p.dt, 0.0, 1.0, 1.0,
                             10 ** 6, boost == 1.0, flagged)
        assert out[0] == 0
        return out[1:3], a["pos"], a["vel"], a["tref"], a["cnt"], len(out[3].ev)

    ref = flight(100_000)
    assert ref[0][0] > 50 and ref[5] == 100_000
    top = 1
    while flight(2 * top)[5] > 2 * top:     # a power of 2 too short, twice which is not
        top *= 2
    assert 2 * top >= sum(ref[0])           # every processed event was stored
    # stores of every length up to 64, then of about 400 lengths up to top
    for rows in sorted(set(range(1, min(65, top + 1))) | set(range(1, top + 1, max(1, top // 400)))):
        got = flight(rows, flagged=rows % 2 == 0)
        assert got[5] > rows            # it was full, and grew
        np.testing.assert_array_equal(got[0], ref[0])
        for a, b in zip(got[1:5], ref[1:5]):
            np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("ybc, g", [("walls", 0.0), ("lees-edwards", 0.05)])
def test_results_do_not_depend_on_row_order(ybc, g):
    """Rows reordered in space every step (as the engine does for N >= SORT_MIN) give the same
    bits: random numbers keyed on the particle index, collisions written smaller index first,
    equal event times ordered by index."""
    p, tab = _channel(ybc=ybc, g=g)
    s0 = initial_state(p, tab, 1500)
    out = [_run_raw(p, tab, s0, 30, sort_every, 2) for sort_every in (0, 1, 3)]
    for pos, vel, counts, off, _ in out[1:]:
        np.testing.assert_array_equal(pos, out[0][0])
        np.testing.assert_array_equal(vel, out[0][1])
        np.testing.assert_array_equal(counts, out[0][2])
        assert off == out[0][3]


@pytest.mark.parametrize("ybc, g", [("walls", 0.0), ("periodic", 0.0), ("lees-edwards", 0.05)])
def test_results_do_not_depend_on_the_collision_window(ybc, g):
    """One lattice and pair list per window of k steps (particles/_window.py) must find every
    collision that a lattice rebuilt each step finds: the same bits for k = 1, 2, 3 and 7,
    over windows cut by row sorting too."""
    p, tab = _channel(ybc=ybc, g=g)
    s0 = initial_state(p, tab, 1500)
    ref = _run_raw(p, tab, s0, 24, 0, 1)
    for sort_every, k in ((0, 2), (0, 3), (5, 7)):
        pos, vel, counts, off, _ = _run_raw(p, tab, s0, 24, sort_every, k)
        np.testing.assert_array_equal(pos, ref[0])
        np.testing.assert_array_equal(vel, ref[1])
        np.testing.assert_array_equal(counts, ref[2])
        assert off == ref[3]


@pytest.mark.parametrize("ybc, g, sort", [("walls", 0.0, False), ("periodic", 0.0, True),
                                         ("lees-edwards", 0.05, True)])
def test_stepper_calls_give_the_bits_of_one_advance(ybc, g, sort, monkeypatch):
    """A Stepper keeps its work arrays and collision window between calls and chooses the
    window length by timing: calls of uneven lengths (windows cut and resumed, lengths
    changed at random) must give the bits of one call, with and without row sorting. With
    sorting, a call runs in chunks of 3 steps that keep the sorted rows between them, and
    each call starts from the order of the last sort; the reference is one call, one chunk,
    rows unsorted."""
    import ffs.particles._kernels.tuning as tuning
    import ffs.particles.engine.stepping as engine
    p, tab = _channel(ybc=ybc, g=g)
    s0 = initial_state(p, tab, 1500)
    ref, cref = advance(s0, p, tab, 41)
    if sort:
        monkeypatch.setattr(engine, "SORT_MIN", 1000)     # rows reordered every SORT_EVERY steps
        monkeypatch.setattr(Stepper, "CHUNK_PARTICLE_STEPS", 1)
        monkeypatch.setattr(Stepper, "CHUNK_MIN_STEPS", 3)
    stepper = Stepper(p, tab)
    rng = np.random.default_rng(5)
    monkeypatch.setattr(stepper.tuner, "next_k", lambda: int(rng.integers(tuning.K_MIN, tuning.K_MAX + 1)))
    s, total = s0, np.zeros(2, dtype=np.int64)
    for k in (7, 1, 13, 0, 10, 10):
        s, c = stepper.advance(s, k)
        total += c
    assert s.step == 41 and cref[0] > 0
    np.testing.assert_array_equal(s.pos, ref.pos)
    np.testing.assert_array_equal(s.vel, ref.vel)
    np.testing.assert_array_equal(total, cref)
    assert s.le_offset == ref.le_offset
    if sort:    # the order of the last sort is kept for the next call
        ids = stepper._work.ws.ids
        assert stepper._work.ws.sorted_once[0] == 1 and not np.array_equal(ids, np.arange(ids.size))
        np.testing.assert_array_equal(np.sort(ids), np.arange(ids.size))
    # another state of the same size: the kept arrays serve it too (no window to resume)
    other = initial_state(EngineParams(**{**{f: getattr(p, f) for f in p.__dataclass_fields__}, "seed": 9}),
                          tab, 1500)
    a, _ = stepper.advance(other, 12)
    np.testing.assert_array_equal(a.vel, advance(other, p, tab, 12)[0].vel)


def test_sorted_rows_without_collisions_give_the_same_bits(monkeypatch):
    """Rows are sorted without collisions too (N >= SORT_MIN): the sort's scratch rows exist
    then as well, and the wall bounces and kicks of each particle are those of unsorted rows."""
    import ffs.particles.engine.stepping as engine
    p, tab = _channel()
    p = dataclasses.replace(p, collisions=False)
    s0 = initial_state(p, tab, 1500)
    ref, cref = advance(s0, p, tab, 40)
    monkeypatch.setattr(engine, "SORT_MIN", 1000)
    stepper = Stepper(p, tab)
    s, c1 = stepper.advance(s0, 23)
    s, c2 = stepper.advance(s, 17)
    assert stepper._work.ws.sorted_once[0] == 1 and cref[1] > 0
    np.testing.assert_array_equal(s.pos, ref.pos)
    np.testing.assert_array_equal(s.vel, ref.vel)
    np.testing.assert_array_equal(c1 + c2, cref)


def test_stepper_shared_by_threads():
    """Two threads calling one Stepper (its work arrays shared, the calls serialised by a
    lock) must each get the result of advance."""
    from concurrent.futures import ThreadPoolExecutor
    p, tab = _channel()
    stepper = Stepper(p, tab)
    starts = [initial_state(EngineParams(**{**{f: getattr(p, f) for f in p.__dataclass_fields__},
                                            "seed": seed}), tab, 1500) for seed in (1, 2, 3, 4)]
    with ThreadPoolExecutor(2) as pool:
        got = list(pool.map(lambda s: stepper.advance(s, 25)[0], starts))
    for s, g in zip(starts, got):
        np.testing.assert_array_equal(g.vel, advance(s, p, tab, 25)[0].vel)


def test_stepper_recovers_after_an_engine_error():
    """A failed call may leave the work arrays in any state: the next call must not use them."""
    p, tab = _channel()
    s0 = initial_state(p, tab, 1500)
    stepper = Stepper(p, tab)
    s1, _ = stepper.advance(s0, 5)
    fast = np.array(s1.vel)
    fast[3, 0] = 0.6 * p.lx / p.dt            # could reach its own image within a step
    with pytest.raises(EngineError, match="own periodic image"):
        stepper.advance(State(s1.pos, fast, s1.step), 3)
    s2, _ = stepper.advance(s1, 8)
    np.testing.assert_array_equal(s2.vel, advance(s0, p, tab, 13)[0].vel)


@pytest.mark.parametrize("ybc", ["walls", "periodic", "lees-edwards"])
def test_min_gap_lattice_path_matches_brute_force(ybc):
    """N > 2000 takes the lattice path of min_gap_over_d; compare with all pairs and images."""
    from ffs.particles._kernels.cells import _min_dist_brute
    rng = np.random.default_rng(6)
    p = EngineParams(lx=60.0, ly=30.0, lz=40.0, diameter=0.5, tau_v=1.0, dt=0.1, y_boundary=ybc)
    pos = rng.uniform(size=(2500, 3)) * [p.lx, p.ly, p.lz]
    off = 17.3 if ybc == "lees-edwards" else 0.0
    # a planted pair across the (sheared) y boundary, 0.02 sqrt(3) apart through the image
    pos[0] = [5.0, 0.01, 7.0]
    pos[1] = [(5.0 + off + 0.02) % p.lx, p.ly - 0.01, 7.0 + 0.02]
    s = State(pos, np.zeros_like(pos), 0, off)
    want = _min_dist_brute(np.ascontiguousarray(s.pos), p.lx, p.ly, p.lz,
                           {"walls": 0, "periodic": 1, "lees-edwards": 2}[ybc], s.le_offset)
    assert min_gap_over_d(s, p) * p.diameter == pytest.approx(want, rel=1e-14)
    if ybc != "walls":
        assert want == pytest.approx(0.02 * math.sqrt(3), rel=1e-9)
    # the brute force itself against the obvious twin on a small subset
    import naive
    sub = s.pos[:60]     # read-only, as min_gap_over_d passes it (one compile)
    assert _min_dist_brute(sub, p.lx, p.ly, p.lz, {"walls": 0, "periodic": 1, "lees-edwards": 2}[ybc],
                           s.le_offset) == pytest.approx(
        naive.min_distance(sub, (p.lx, p.ly, p.lz), ybc, s.le_offset), rel=1e-14)
