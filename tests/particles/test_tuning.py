"""The window-length tuner (ffs.particles._kernels.tuning) on synthetic costs: it must settle on the
cheapest length, follow a moving optimum and spend little time probing once settled."""
import numpy as np
import pytest

from ffs.particles._kernels.tuning import K_MAX, K_MIN, MAX_GAP, WindowTuner


def _run(tuner, cost, n, noise=0.0, rng=None):
    used = []
    for _ in range(n):
        k = tuner.next_k()
        assert K_MIN <= k <= K_MAX
        c = cost(k) * (1.0 + (noise * rng.standard_normal() if noise else 0.0))
        tuner.record(k, c)
        used.append(k)
    return np.array(used)


@pytest.mark.parametrize("k_best", [1, 4, 8])
def test_settles_on_the_cheapest_window(k_best):
    """Convex costs with the minimum inside and at both ends of [K_MIN, K_MAX], with 2 %
    timing noise (below the 3 % margin): after a climb it runs the best length nearly always."""
    rng = np.random.default_rng(k_best)
    t = WindowTuner()
    used = _run(t, lambda k: 1.0 + 0.2 * (k - k_best) ** 2, 400, noise=0.02, rng=rng)
    assert t.best == k_best
    late = used[200:]
    # settled, a probe waits MAX_GAP measurements at the best length: 200 measurements hold
    # at most ceil(200 / (MAX_GAP + 1)) probes (0.965 at the best; 600 seeds gave >= 0.97)
    assert np.mean(late == k_best) >= 1.0 - np.ceil(late.size / (MAX_GAP + 1)) / late.size


def test_follows_a_moving_optimum():
    """The cost changes as the run relaxes (the best length moves from 2 to 5)."""
    t = WindowTuner()
    _run(t, lambda k: 1.0 + 0.2 * (k - 2) ** 2, 100)
    assert t.best == 2
    _run(t, lambda k: 1.0 + 0.2 * (k - 5) ** 2, 400)
    assert t.best == 5


def test_one_cheap_timing_does_not_move_it():
    """A probe that looks cheaper once (a lucky timing) is measured again, and the tuner
    moves only if the two together are cheaper."""
    t = WindowTuner(3)
    costs = {2: 1.05, 3: 1.0, 4: 1.2}
    used, lucky = [], True
    for _ in range(300):
        k = t.next_k()
        c = costs[k]
        if k == 2 and lucky:
            c, lucky = 0.9, False
        t.record(k, c)
        used.append(k)
    assert not lucky and t.best == 3
    assert "2,2" in ",".join(map(str, used))       # the lucky probe was repeated
    # two cheap timings running move it
    t = WindowTuner(3)
    _run(t, lambda k: 1.0 + 0.1 * abs(k - 2), 40)
    assert t.best == 2


def test_any_sequence_of_lengths_is_accepted():
    """The Stepper's tests drive it with lengths drawn at random (not those it asked for): a
    probe timed once is then dropped, and the tuner stays usable."""
    rng = np.random.default_rng(3)
    t = WindowTuner()
    for _ in range(500):
        t.record(int(rng.integers(K_MIN, K_MAX + 1)), float(rng.uniform(1.0, 2.0)))
        assert K_MIN <= t.next_k() <= K_MAX


def test_first_timing_is_ignored():
    """The first chunk includes compilation: its cost must not count."""
    t = WindowTuner(3)
    t.record(3, 1e6)
    assert t.cost is None
    t.record(3, 1.0)
    assert t.cost == 1.0


@pytest.mark.parametrize("k", [0, K_MAX + 1, 2.0, True])
def test_bad_start_raises(k):
    with pytest.raises(ValueError, match="k must be an integer"):
        WindowTuner(k)
