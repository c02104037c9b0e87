"""Choice of the collision window's length by timing (docs/performance.md).

One collision lattice and pair list serve a window of k steps (_window.py). The results
do not depend on k (tests/particles/test_engine.py); the cost does, and its best k moves
with the regime: k = 1 where the kicks change the velocities by a good part of their
spread each step (dt/tau_v = 0.06: a tenth of the particles leave their window boxes within
a step, each then looked up in the lattice), k = 3-5 for the dilute, slowly forced runs of
Table 1 (dt/tau_v = 1e-3), and it moves over a run as the suspension relaxes from its
initial state.

:class:`WindowTuner` is a hill climber on the measured cost per particle-step: it runs
the best k found so far and now and then probes a neighbour (k - 1 or k + 1, in turn),
moving there when the probe is cheaper by more than the timing noise over two chunks
running (one lucky timing of a few milliseconds is not enough); after each failed
probe the next one waits four times as long (at most ``MAX_GAP`` measurements), so a settled
run spends few steps probing. Only the cost, never a result, depends on its choices.
"""

K_MIN = 1
K_MAX = 8
MIN_GAP = 2       # measurements at the best k before the first probe after a move
MAX_GAP = 32      # ... and at most after failed probes
MARGIN = 0.03     # a probe must be this much cheaper (about the timing noise of a chunk)


class WindowTuner:
    """Picks the window length for each chunk of steps from the timings of earlier ones.

    Parameters
    ----------
    k : int
        Window length to start from.

    Examples
    --------
    >>> t = WindowTuner()
    >>> for _ in range(200):
    ...     k = t.next_k()
    ...     t.record(k, 1.0 + 0.1 * (k - 5) ** 2)   # cost per particle-step, cheapest at 5
    >>> t.best
    5
    """

    def __init__(self, k=2):
        if isinstance(k, bool) or not isinstance(k, int) or not K_MIN <= k <= K_MAX:
            raise ValueError(f"k must be an integer in [{K_MIN}, {K_MAX}], got {k!r}")
        self.best = k
        self.cost = None          # latest cost of the best k (mean of the last two)
        self.gap = MIN_GAP
        self.wait = MIN_GAP
        self.up = True            # direction of the next probe
        self.warm = False         # the first timing (compilation, first touch) is not used
        self.first = None         # (k, cost) of a probe that looked cheaper once

    def next_k(self):
        """The window length for the next chunk: the best one, or a probe."""
        if self.wait > 0 or self.cost is None:
            return self.best
        k = self.best + (1 if self.up else -1)
        if not K_MIN <= k <= K_MAX:
            self.up = not self.up
            k = self.best + (1 if self.up else -1)
        return k

    def record(self, k, cost):
        """Account for a chunk run with window length k at ``cost`` (s per particle-step)."""
        if not self.warm:
            self.warm = True
            return
        first, self.first = self.first, None    # a probe timed once goes on only with its k
        if k == self.best:
            self.cost = cost if self.cost is None else 0.5 * (self.cost + cost)
            self.wait -= 1
            return
        cheaper = self.cost is None or cost < (1.0 - MARGIN) * self.cost
        if first is not None and first[0] == k:
            cost = 0.5 * (first[1] + cost)
            cheaper = self.cost is None or cost < (1.0 - MARGIN) * self.cost
        elif cheaper:                           # time it once more (next_k repeats it)
            self.first = (k, cost)
            return
        if cheaper:                             # move, and keep that way
            self.best = k
            self.cost = cost
            self.gap = MIN_GAP
        else:
            self.gap = min(4 * self.gap, MAX_GAP)
            self.up = not self.up
        self.wait = self.gap
