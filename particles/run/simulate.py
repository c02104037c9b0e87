"""Run a configured simulation: warm-up, then sampling.

:func:`simulate` takes the engine parameters and the flow of a
:class:`~ffs.particles.run.config.SimulationConfig`, places the particles, advances them in chunks of
``sample_every`` steps (:mod:`ffs.particles.engine`) and samples between chunks
(:mod:`ffs.particles.run.sampling`, whose accumulators give the output groups):

1. warm-up of ``warmup_steps`` steps; during its second half the core-bin means are
   accumulated (the pilot) to fit the linear reference profile and the standard deviations
   that set the histogram ranges (the initial state is used when there is no warm-up);
2. sampling of ``sample_steps`` steps, a snapshot after every chunk, collisions counted.

``initial_state=`` starts from a given State (e.g. ``res.final_state``) instead of placing the
particles (its step counter goes on); with ``warmup = 0`` sampling starts at once, and the
trajectory is bit for bit that of one longer run.

``checkpoint=PATH`` writes a checkpoint there every ``checkpoint_every`` (steps or wall time),
after a chunk, and goes on from the one it finds (:mod:`ffs.particles.run.checkpoint`): the
result is that of a run never stopped, bit for bit.

``trajectory=PATH`` writes a GSD frame every ``trajectory_every`` steps of sampling
(:mod:`ffs.particles.run.trajectory`), the chunks cut at the frames.

Definitions of every output are in docs/configuration.md. Wall units throughout.
"""
from __future__ import annotations

import datetime
import math
import os
import platform
import time
import warnings

import numpy as np

from . import checkpoint as checkpoint_io
from . import interrupt
from . import trajectory as trajectory_io
from . import warm
from ffs.particles.engine import stepping as engine
from ffs.particles._files.io import package_version
from .progress import progress_bar
from .config import SimulationConfig
from ffs.particles.errors import config_error
from .results import SimulationResult
from ffs.particles._files import cf as _cf
from .sampling import MOMENT_KEYS, BinnedMoments, CoreHistograms, TimeSeries, _restore
from ffs.particles.engine.state import State

__all__ = ["simulate", "EquilibrationWarning", "equilibration_test", "EQUILIBRATION_K"]

#: Time blocks of the sampling period for the batch-means standard errors of the core scalars.
BLOCKS = 10
#: Time blocks of the stored time series (the ``time`` dimension) and of the equilibration test.
TIME_BLOCKS = 20
#: The equilibration test flags a run whose two halves of sampling differ by more than this
#: many standard errors in one of its observables (docs/configuration.md: false-alarm rate).
EQUILIBRATION_K = 4.0
#: The time series the equilibration test compares.
EQUILIBRATION_SERIES = ("core_moment_xx", "core_moment_yy", "core_moment_zz", "core_moment_xy")


class EquilibrationWarning(UserWarning):
    """The two halves of the sampling period disagree: the run was not in its steady state.
    ``text`` is the message without the run's seed (the runner names the case and member)."""

    @classmethod
    def of(cls, seed, z, worst):
        """The warning of a run whose halves differ by ``z`` standard errors in ``worst``."""
        text = f"not in the steady state (|z| = {z:.1f} in {worst}); lengthen the warm-up"
        w = cls(f"seed {seed}: {text} (the two halves of sampling differ by more than {EQUILIBRATION_K:g} "
                "standard errors)")
        w.text = text
        return w


def _chunks(nsteps, every, first=0):
    """(index, steps, steps done after it) of the chunks of ``every`` steps, from chunk ``first``."""
    for i in range(first, -(-nsteps // every)):
        done = min((i + 1) * every, nsteps)
        yield i, done - i * every, done


def _shift(flow, centres):
    s = np.zeros((centres.size, 3))
    s[:, 0] = flow.mean_velocity(centres)
    return s


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


class _Steps:
    """The Stepper of one run: times its calls (``seconds``) and moves the progress bar."""

    def __init__(self, stepper, bar, n, seconds=0.0):
        self.stepper, self.bar, self.n, self.seconds = stepper, bar, n, seconds

    def advance(self, state, k):
        t = time.perf_counter()
        try:
            state, counts = self.stepper.advance(state, k, stop=interrupt.check)
        finally:
            self.seconds += time.perf_counter() - t
        if self.bar is not None:
            self.bar.update(k * self.n)
        return state, counts


def _new_pilot(cfg):
    core_lo, core_hi = cfg.core
    pilot = BinnedMoments(core_lo, core_hi, cfg.core_bins)
    pilot.shift = _shift(cfg.flow, pilot.centres)
    return pilot


class _Sampler:
    """The accumulators of the sampling period; the histograms' reference line and ranges
    come from the pilot."""

    def __init__(self, cfg, pilot):
        ref_a, ref_b, y_ref, sigma = _reference(pilot, cfg)
        core_lo, core_hi = cfg.core
        self.dt, self.n_snap = cfg.dt, -(-cfg.sample_steps // cfg.sample_every)
        self.blocks, self.nt = min(BLOCKS, self.n_snap), min(TIME_BLOCKS, self.n_snap)
        self.prof = BinnedMoments(0.0, cfg.ly, cfg.bins)
        self.prof.shift = _shift(cfg.flow, self.prof.centres)
        self.core = BinnedMoments(core_lo, core_hi, cfg.core_bins, blocks=self.blocks)
        self.core.shift = _shift(cfg.flow, self.core.centres)
        self.hist = CoreHistograms(core_lo, core_hi, ref_a, ref_b, y_ref, sigma, cfg.hist_width, cfg.hist_bins)
        ts_core = BinnedMoments(core_lo, core_hi, cfg.core_bins, blocks=self.nt)
        ts_core.shift = self.core.shift
        self.series = TimeSeries(ts_core, cfg.ly, self.prof.width)
        self.counts = np.zeros(2, dtype=np.int64)   # collisions (pp, pw) of the sampling period
        self.edges = np.zeros(self.nt + 1)          # limits of the time blocks

    def add(self, i, done, state, collisions):
        """The snapshot after sampling chunk i (``done`` steps), with the chunk's collisions."""
        c = np.asarray(collisions, dtype=np.int64)
        self.counts += c
        self.prof.add(state.pos, state.vel)
        self.core.add(state.pos, state.vel, block=i * self.blocks // self.n_snap)
        self.hist.add(state.pos, state.vel)
        b = i * self.nt // self.n_snap
        self.series.add(state.pos, state.vel, b, c)
        self.edges[b + 1] = done * self.dt

    def arrays(self):
        """Every sum as {name: array} (for a checkpoint)."""
        return {**self.prof.arrays("prof."), **self.core.arrays("core."), **self.hist.arrays("hist."),
                **self.series.arrays("series."), "counts": self.counts, "edges": self.edges}

    def restore(self, arrays):
        """Set every sum to those of :meth:`arrays`."""
        for name, part in (("prof", self.prof), ("core", self.core), ("hist", self.hist), ("series", self.series)):
            part.restore(arrays, name + ".")
        _restore(self.counts, arrays, "counts")
        _restore(self.edges, arrays, "edges")


class _Run:
    """The phases of one run (warm-up with its pilot, then sampling), each advanced in chunks
    of ``sample_every`` steps, with a checkpoint after a chunk when the writer says one is due."""

    def __init__(self, cfg, steps, writer, initial_step, t0, wall_before=0.0, trajectory=None):
        self.cfg, self.steps, self.writer, self.initial_step = cfg, steps, writer, initial_step
        self.pilot, self.sampler, self.traj = _new_pilot(cfg), None, trajectory
        self.t0, self.wall_before = t0, wall_before   # wall time: this call's since t0, and before

    def wall(self):
        return self.wall_before + time.perf_counter() - self.t0

    def restore(self, saved):
        """The sums of a checkpoint (:class:`~ffs.particles.run.checkpoint.Checkpoint`)."""
        try:
            self.pilot.restore(saved.arrays, "pilot.")
            if saved.phase == "sampling":
                self.sampler = _Sampler(self.cfg, self.pilot)
                self.sampler.restore(saved.arrays)
        except (KeyError, ValueError) as err:
            raise checkpoint_io.CheckpointError(f"checkpoint {saved.path!r} is not whole: {err}") from None

    def warmup(self, state, first=0):
        """The warm-up from chunk ``first``, with the pilot over its second half."""
        cfg, pilot = self.cfg, self.pilot
        pilot_from = cfg.warmup_steps // 2
        for i, k, done in _chunks(cfg.warmup_steps, cfg.sample_every, first):
            state, _ = self._advance(state, k, "warmup", i)
            if done > pilot_from:
                pilot.add(state.pos, state.vel)
            self._save(state, "warmup", i + 1)
        if pilot.counts.sum() < 2 or np.count_nonzero(pilot.counts) < 2:
            pilot.add(state.pos, state.vel)
        self.sampler = _Sampler(cfg, pilot)
        return state

    def sample(self, state, first=0):
        """The sampling period from chunk ``first``: a snapshot after every chunk (and the
        trajectory's frames, the chunks cut at them)."""
        if self.traj is not None and first == 0:
            self.traj.write(state, 0)
        for i, k, done in _chunks(self.cfg.sample_steps, self.cfg.sample_every, first):
            state, c = self._advance(state, k, "sampling", i, first_step=done - k)
            self.sampler.add(i, done, state, c)
            if done < self.cfg.sample_steps:
                self._save(state, "sampling", i + 1)
            elif interrupt.pending() is not None:
                self._stop(state, "sampling", i + 1, interrupt.pending())
        return state

    def _advance(self, state, k, phase, chunks, first_step=None):
        """The next chunk of ``phase``, ``k`` steps after ``chunks`` chunks; in sampling
        (``first_step``: the chunk's first sampling step) cut at the trajectory's frames. A
        signal received within it stops the run at ``state``, the end of the last chunk."""
        try:
            if self.traj is None or first_step is None:
                return self.steps.advance(state, k)
            return self._frames(state, first_step, first_step + k)
        except interrupt.Interrupted as err:
            self._stop(state, phase, chunks, err.signum)

    def _frames(self, state, lo, hi):
        """Sampling steps lo to hi, cut at the trajectory's frames (the bits of one advance)."""
        counts, frames = np.zeros(2, dtype=np.int64), self.traj.due(lo, hi)
        for stop in sorted(set(frames) | {hi}):
            state, c = self.steps.advance(state, stop - lo)
            counts, lo = counts + c, stop
            if stop in frames:
                self.traj.write(state, stop)
        return state, counts

    def _save(self, state, phase, chunks):
        if interrupt.pending() is not None:
            self._stop(state, phase, chunks, interrupt.pending())
        if self.writer is not None and self.writer.due(state):
            self._write(state, phase, chunks)

    def _write(self, state, phase, chunks):
        if self.traj is not None:
            self.traj.sync()   # the frames are on disk before the checkpoint that follows them
        arrays = self.pilot.arrays("pilot.")
        if phase == "sampling":
            arrays.update(self.sampler.arrays())
        self.writer.write(state, phase, chunks, arrays, self.steps.seconds, self.wall(), self.initial_step)

    def _stop(self, state, phase, chunks, signum):
        """Raise Interrupted for ``signum``, after a checkpoint of ``state`` (the end of chunk
        ``chunks`` of ``phase``) when the run writes checkpoints."""
        path = None
        if self.writer is not None:
            self._write(state, phase, chunks)
            path = self.writer.path
        interrupt.clear()
        raise interrupt.Interrupted(signum, path)


def simulate(cfg: SimulationConfig, progress=None, initial_state=None, checkpoint=None, *,
             trajectory=None) -> SimulationResult:
    """Run warm-up then sampling for one configuration.

    Parameters
    ----------
    cfg : SimulationConfig
    progress : bool, optional
        Show a tqdm progress bar (particle steps per second and the time left); by default
        only when stderr is a terminal, and only after the run has lasted PROGRESS_DELAY (2) seconds.
    initial_state : particles.State, optional
        Start from this state (its step counter and Lees-Edwards offset go on) instead of
        random placement, e.g. ``res.final_state`` of an earlier run or ``State.load(path)``.
        The warm-up of ``cfg.warmup`` is still run (the trajectory goes on bit for bit
        either way, with the same seed and flow): give ``cfg.replace(warmup=0.0)`` to sample
        at once (the pilot of the histogram ranges is then the given state). It must have
        ``cfg.n_particles`` particles, inside the box, without overlap when collisions are on.
    checkpoint : str or path, optional
        Checkpoint file (:mod:`ffs.particles.run.checkpoint`). When it exists the run goes on from
        it (a :class:`~ffs.particles.run.checkpoint.CheckpointError`, a ValueError, when it is of
        another configuration, ffs version or initial state, or not whole); with
        ``cfg.checkpoint_every`` set, checkpoints are written to it as the run goes. The
        result is that of a run never stopped, bit for bit (timing fields aside). The file is
        left in place: remove it once the result is saved (the runner does).
    trajectory : str or path, optional
        GSD file of the sampling period, a frame every ``cfg.trajectory_every`` steps
        (:mod:`ffs.particles.run.trajectory`): written to ``PATH.part`` and renamed to ``PATH``
        after the last frame (the final state); a run continued from a checkpoint keeps the
        frames up to it. A ValueError when ``trajectory_every`` is not set.

    Returns
    -------
    SimulationResult
        Profiles, core histograms and summary() as defined in docs/configuration.md;
        ``final_state`` the State at the end.

    Examples
    --------
    >>> cfg = SimulationConfig(lx=20.0, ly=20.0, lz=20.0, y_boundary="periodic", n=50, diameter=1.0,
    ...                        collisions=False, tau_v=1.0, D={"xx": 1.0, "yy": 1.0, "zz": 1.0},
    ...                        dt=0.1, warmup=1.0, sample=2.0)
    >>> sorted(simulate(cfg).summary()["core_moments"])
    ['xx', 'xy', 'xz', 'yy', 'yz', 'zz']
    """
    if not isinstance(cfg, SimulationConfig):
        raise TypeError(f"cfg must be a SimulationConfig, got {type(cfg).__name__}")
    # SIGINT and SIGTERM are recorded, not raised, and read between chunks (module interrupt)
    with interrupt.handling_signals(), interrupt.checked_while_compiling():
        return _simulate(cfg, progress, initial_state, checkpoint, trajectory)


def _simulate(cfg, progress, initial_state, checkpoint, trajectory):
    t0 = time.perf_counter()
    interrupt.check()
    warm.warm_if_cold(cfg.threads, check=interrupt.check)     # a cold cache: compiled in parallel
    params = cfg.engine_params
    n = cfg.n_particles
    _check_trajectory(cfg, trajectory)
    state, saved, start = _starting_state(cfg, params, initial_state, checkpoint)
    first_step = saved.info["initial_step"] if saved else state.step
    n_warm, n_samp = cfg.warmup_steps, cfg.sample_steps
    stepper = engine.Stepper(params, cfg.flow)
    state, _ = stepper.advance(state, 0)   # compiles (or loads) the step loop, outside the timed steps
    bar = progress_bar(n * (n_warm + n_samp), progress, "ffs steps", unit=" particle-steps",
                       initial=n * (state.step - first_step))
    steps = _Steps(stepper, bar, n, saved.info["step_seconds"] if saved else 0.0)
    resumes = saved.info["resumes"] + 1 if saved else 0
    writer = (checkpoint_io.CheckpointWriter(checkpoint, cfg, start, state, resumes)
              if checkpoint is not None and cfg.checkpoint_every is not None else None)
    phase, chunks = ("warmup", 0) if saved is None else (saved.phase, saved.chunks)
    traj = _trajectory_writer(cfg, trajectory, first_step + n_warm, phase, chunks)
    run = _Run(cfg, steps, writer, first_step, t0, saved.info["wall_seconds"] if saved else 0.0, traj)
    if saved is not None:
        run.restore(saved)
    try:
        if phase == "warmup":
            state, chunks = run.warmup(state, chunks), 0
        state = run.sample(state, chunks)
        if traj is not None:
            traj.finish()
    finally:
        if traj is not None:
            traj.close()
    if bar is not None:
        bar.close()
    min_gap = engine.min_gap_over_d(state, params)
    wall, out = run.wall(), run.sampler

    summary = _summary(cfg, out.core, out.hist, out.counts, n_samp, min_gap, wall, steps.seconds,
                       n * (n_warm + n_samp), out.n_snap)
    series = out.series.to_group(out.edges)
    summary["equilibration"] = equilibration_test(series, tau_v=cfg.tau_v)
    summary["equilibrated"] = summary["equilibration"]["equilibrated"]
    if not summary["equilibrated"]:
        eq = summary["equilibration"]
        warnings.warn(EquilibrationWarning.of(cfg.seed, eq['max_abs_z'] or math.inf, eq['worst']), stacklevel=2)
    metadata = _metadata(cfg, wall)
    metadata["initial_step"] = first_step   # > 0: continued from a given state
    metadata["resumed"] = initial_state is not None
    metadata["checkpoint_resumes"] = resumes   # times the run went on from a checkpoint
    profiles = out.prof.to_group(cfg.flow, n, cfg.ly).merge(series)
    for name, value in _run_coords(cfg).items():
        profiles.add(name, (), value, coord=True)
    return SimulationResult(cfg, _cf.decorate(profiles), out.hist.to_group(), summary, metadata, final_state=state)


def _check_trajectory(cfg, path):
    """A trajectory asks for ``trajectory_every``; its size is announced when large."""
    if path is None:
        return
    if cfg.trajectory_every is None:
        raise ValueError("trajectory: set [output] trajectory_every (steps between frames) to write one")
    trajectory_io.check_path(path)
    trajectory_io.check_size(cfg, path)


def _trajectory_writer(cfg, path, sampling_start, phase, chunks):
    """The trajectory's writer (None without one), with the frames an interrupted run wrote
    before its checkpoint kept."""
    if path is None:
        return None
    return trajectory_io.TrajectoryWriter(path, cfg, sampling_start,
                                          trajectory_io.TrajectoryWriter.kept_frames(cfg, phase, chunks))


def _starting_state(cfg, params, initial_state, checkpoint):
    """(state, checkpoint read or None, origin): the state of a checkpoint when ``checkpoint``
    is a file, else ``initial_state`` (checked) or random placement."""
    if initial_state is not None:
        state = _check_initial_state(initial_state, cfg, params)
    start = checkpoint_io.origin(initial_state)
    if checkpoint is not None and os.path.exists(checkpoint):
        saved = checkpoint_io.load(checkpoint, cfg, start)
        return saved.state, saved, start
    if initial_state is None:
        try:
            state = engine.initial_state(params, cfg.flow, cfg.n_particles)
        except ValueError as err:
            raise config_error("n" if cfg.n is not None else "volume_fraction", err) from None
    return state, None, start


def _run_coords(cfg):
    """Scalar coordinates of a run (kept by xr.concat of several files)."""
    return {"seed": np.int64(cfg.seed), "tau_v": float(cfg.tau_v), "n_particles": np.int64(cfg.n_particles),
            "diameter": float(cfg.diameter), "volume_fraction": float(cfg.phi)}


def _detrended(x):
    """Residuals of x about its least-squares line in the block index."""
    t = np.arange(x.size) - 0.5 * (x.size - 1)
    return x - x.mean() - t * (np.dot(t, x) / np.dot(t, t))


def _model_factor(h, a):
    """Variance factor 1 + 2 sum_{l<h} (1 - l/h) a^l of the mean of h block means whose lag-l
    correlation is a^l (a = exp(-block / tau_c))."""
    lag = np.arange(1, h)
    return 1.0 + 2.0 * float(np.sum((1.0 - lag / h) * a ** lag))


def _half_z(x, lags=2, corr=0.0):
    """z of the second half's mean against the first's: (m2 - m1) / sqrt(se1^2 + se2^2). The
    standard errors come from the block values' residuals about a line fitted in each half
    (so that a drift does not count as noise), times the larger of the Bartlett factor
    1 + 2 sum_l (1 - l / (lags + 1)) r_l of their autocorrelations r_l, l <= ``lags`` (each
    clipped to >= 0), and the factor of the model correlation corr^l (:func:`_model_factor`).
    None for fewer than eight finite blocks."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    h = x.size // 2
    if h < 4:
        return None
    a, b = x[:h], x[-h:]
    ra, rb = _detrended(a), _detrended(b)
    ss = float(np.sum(ra * ra) + np.sum(rb * rb))
    diff = float(b.mean() - a.mean())
    if ss <= 1e-28 * max(float(np.sum(x * x)), 1e-300):
        return 0.0 if diff == 0.0 else math.copysign(math.inf, diff)
    factor = 1.0
    for lag in range(1, lags + 1):
        r = float(np.sum(ra[lag:] * ra[:-lag]) + np.sum(rb[lag:] * rb[:-lag])) / ss
        factor += 2.0 * (1.0 - lag / (lags + 1)) * max(r, 0.0)
    var_half = ss / (2 * h - 4) / h * max(factor, _model_factor(h, corr))
    return diff / math.sqrt(2.0 * var_half)


def equilibration_test(series, k=EQUILIBRATION_K, tau_v=None):
    """The two halves of the sampling period compared, per observable of EQUILIBRATION_SERIES
    (the core T_xx, T_yy, T_zz, T_xy; ``series`` a Dataset or group over ``time`` that holds them,
    as ``res.profiles``): {"z": {name: z}, "max_abs_z", "worst", "k", "blocks",
    "equilibrated"} (max |z| <= k; True when the series are too short to test). With ``tau_v``
    the block means are taken to be correlated at least as exp(-2 t / tau_v), the decay of the
    second moments of eq. (2.5) without collisions."""
    vals = {name: series[name].values for name in EQUILIBRATION_SERIES}
    a = 0.0
    if tau_v:
        block = float(np.mean(np.diff(series["time"].values))) if series.sizes["time"] > 1 else 0.0
        a = math.exp(-2.0 * block / tau_v)
    z = {name: _half_z(v, corr=a) for name, v in vals.items()}
    finite = {name: abs(v) for name, v in z.items() if v is not None and not math.isnan(v)}
    worst = max(finite, key=finite.get) if finite else None
    zmax = finite[worst] if worst else 0.0
    return {"z": {name: _finite_or_none(v) if v is not None else None for name, v in z.items()},
            "max_abs_z": _finite_or_none(zmax), "worst": worst,
            "k": float(k), "blocks": int(series.sizes["time"]), "equilibrated": bool(zmax <= k)}


def _check_initial_state(state, cfg, params):
    """The state simulate() was given, checked against the configuration (ValueError naming
    initial_state and the reason)."""
    if not isinstance(state, State):
        raise ValueError(f"initial_state must be a particles.State, got {type(state).__name__}")
    if state.n != cfg.n_particles:
        raise ValueError(f"initial_state has {state.n} particles, the configuration {cfg.n_particles}")
    state.check_fits(params, "initial_state")
    if cfg.collisions:
        gap = engine.min_gap_over_d(state, params)
        if gap < 1.0 - 1e-9:
            raise ValueError(f"initial_state: spheres overlap (smallest centre distance / d = {gap:.6g})")
    return state


def _reference(pilot, cfg):
    """Linear reference profile and standard deviations for the histograms, from the pilot."""
    try:
        a, b, y_ref = pilot.reference()
    except ValueError:  # the core has particles in one bin only: a constant reference
        a, b, y_ref = pilot.pooled_mean(), np.zeros(3), 0.5 * sum(cfg.core)
    a = np.where(np.isfinite(a), a, 0.0)
    b = np.where(np.isfinite(b), b, 0.0)
    var = pilot.pooled_moments()[:3]
    sigma = np.sqrt(np.where(np.isfinite(var) & (var > 0), var, 0.0))
    # a degenerate pilot (no fluctuations, e.g. turbulence = false after relaxation): unit ranges
    sigma = np.where(sigma > 0, sigma, 1.0)
    return a, b, y_ref, sigma


def _sem(x):
    x = np.asarray(x, dtype=float)
    if x.shape[0] < 2 or not np.all(np.isfinite(x)):
        return np.full(x.shape[1:], np.nan)
    return x.std(axis=0, ddof=1) / math.sqrt(x.shape[0])


def _summary(cfg, core, hist, counts, n_samp, min_gap, wall, step_seconds, particle_steps, n_snap):
    n = cfg.n_particles
    T = n_samp * cfg.dt
    mom = core.pooled_moments()
    mom_sem = _sem(core.pooled_moments(per_block=True))
    mean = core.pooled_mean()
    mean_sem = _sem(core.pooled_mean(per_block=True)[:, :1])[0]
    try:
        gamma = float(core.slope(0))
        gamma_sem = float(_sem(core.slope(0, per_block=True)[:, None])[0])
    except ValueError:
        gamma, gamma_sem = float("nan"), float("nan")
    n_pp, n_pw = int(counts[0]), int(counts[1])
    return {
        "core_moments": {k: _finite_or_none(mom[i]) for i, k in enumerate(MOMENT_KEYS)},
        "mean_velocity_core": _finite_or_none(mean[0]),
        "shear_rate_core": _finite_or_none(gamma),
        "collisions": {"particle_particle": n_pp, "particle_wall": n_pw},
        "collision_times": {"particle_particle": n * T / (2 * n_pp) if n_pp else None,
                            "particle_wall": n * T / n_pw if n_pw else None},
        "particle_steps": int(particle_steps),
        "wall_seconds": float(wall),
        "min_gap_over_d": _finite_or_none(min_gap),
        # beyond the API keys
        "core_moments_sem": {k: _finite_or_none(mom_sem[i]) for i, k in enumerate(MOMENT_KEYS)},
        "mean_velocity_core_sem": _finite_or_none(mean_sem),
        "shear_rate_core_sem": _finite_or_none(gamma_sem),
        "core_mean_velocity": {c: _finite_or_none(mean[i]) for i, c in enumerate("xyz")},
        "core_samples": int(core.counts.sum()),
        "snapshots": int(n_snap),
        "sem_blocks": int(core.blocks),
        "particles": n,
        "volume_fraction": cfg.phi,
        "sampled_time": T,
        "step_seconds": float(step_seconds),
        "particle_steps_per_second": particle_steps / step_seconds if step_seconds > 0 else None,
    }


def _metadata(cfg, wall):
    return {
        "ffs_version": package_version("ffs"),
        "seed": cfg.seed,
        "wall_seconds": wall,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "numpy": package_version("numpy"),
        "numba": package_version("numba"),
        "platform": platform.platform(),
    }
