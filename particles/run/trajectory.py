"""GSD trajectories (HOOMD schema 2) of the sampling period, for OVITO, HOOMD-blue or freud.

``simulate(cfg, trajectory=PATH)`` with ``[output] trajectory_every = K`` writes a frame at the
start of sampling and after every K of its steps, and one at its end when ``sample_steps`` is
not a multiple of K (:func:`frame_offsets`); the last frame is the final state. Frames are
written from Python between calls of the step loop (the chunks are cut at the frames).

A frame (HOOMD's box convention: the origin at the centre of the box):

* ``configuration/box`` = [lx, ly, lz, 0, 0, 0]; ``configuration/step`` the step counter;
* ``particles/position`` = engine position - (lx/2, ly/2, lz/2) (float32, as the schema has
  it), ``particles/velocity`` (float32), ``particles/diameter`` d, ``particles/typeid`` 0 of
  the one type ``particles/types`` = ["sphere"];
* ``log/particles/ffs/position`` and ``log/particles/ffs/velocity``: the engine's float64
  position (origin at the corner of the box, x in [0, lx)) and velocity, bit for bit;
* ``log/ffs/time`` = step dt, ``log/ffs/sampling_time`` (from the start of sampling),
  ``log/ffs/le_offset`` (the Lees-Edwards shift of the image above).

The first frame also holds what GSD's periodic box cannot say: ``log/ffs/y_boundary``
("walls", "periodic" or "lees-edwards"), ``log/ffs/walls`` (the wall planes in the frame's y,
-ly/2 and ly/2; a centre stays within d/2 of them), ``log/ffs/shear_rate``,
``log/ffs/origin`` (the shift above), ``log/ffs/config_toml`` (the configuration's TOML
text), ``log/ffs/config_sha256`` and ``log/ffs/format``; gsd.hoomd reads them back for
every frame.

While the run is under way the frames go to ``PATH.part`` (:func:`partial_path`); the file
gets its final name, flushed and synced, once the last frame is written, so a file with the
final name is complete. A run continued from a checkpoint keeps the frames written up to the
checkpoint (copied into a new ``.part``, frames past it dropped) and goes on. Each frame is
handed to the OS when written (``PATH.part`` can be read while the run goes on), and the file
is synced to disk before every checkpoint, so the frames are never behind it.
"""
from __future__ import annotations

import os
import warnings

import numpy as np

from ffs.particles._files.io import atomic_write
from .checkpoint import CheckpointError
from .seeds import config_hash

__all__ = ["TRAJECTORY_FORMAT", "TYPE_NAME", "SIZE_WARNING", "TrajectorySizeWarning", "partial_path",
           "frame_offsets", "estimated_bytes", "check_size", "check_path", "TrajectoryWriter", "read_frame", "log_text"]

TRAJECTORY_FORMAT = "ffs.trajectory/1"
#: The name of the particles' one type.
TYPE_NAME = "sphere"
#: Bytes per particle and frame: float32 position and velocity, float32 diameter, uint32
#: typeid, float64 position and velocity in the log.
BYTES_PER_PARTICLE = 12 + 12 + 4 + 4 + 24 + 24
#: A trajectory estimated larger than this (bytes) is announced before the run.
SIZE_WARNING = 1e9


class TrajectorySizeWarning(UserWarning):
    """The trajectory a run is about to write is large (its estimated size is in the message)."""


def partial_path(path):
    """``PATH.part``: the name of a trajectory while its run is under way."""
    return os.fspath(path) + ".part"


def frame_offsets(cfg):
    """The steps from the start of sampling at which frames are written: 0, K, 2K, ... and
    ``sample_steps`` (int64 array; empty without ``trajectory_every``)."""
    k, n = cfg.trajectory_every, cfg.sample_steps
    if k is None:
        return np.zeros(0, dtype=np.int64)
    out = np.arange(0, n + 1, k, dtype=np.int64)
    return out if out[-1] == n else np.append(out, np.int64(n))


def estimated_bytes(cfg):
    """Estimated size (bytes) of the trajectory of ``cfg``: frames x N x BYTES_PER_PARTICLE,
    plus about 1 kB of index and log per frame."""
    return frame_offsets(cfg).size * (cfg.n_particles * BYTES_PER_PARTICLE + 1024)


def check_size(cfg, path):
    """Warn (:class:`TrajectorySizeWarning`) when the trajectory would exceed SIZE_WARNING."""
    size = estimated_bytes(cfg)
    if size > SIZE_WARNING:
        warnings.warn(f"the trajectory {os.fspath(path)!r} will take about {size / 1e9:.3g} GB "
                      f"({frame_offsets(cfg).size} frames of {cfg.n_particles} particles); raise "
                      "[output] trajectory_every for fewer frames", TrajectorySizeWarning, stacklevel=3)
    return size


def check_path(path):
    """``path`` (a str) when it can name a trajectory file: not a folder, in a folder that exists."""
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path) or not os.path.isdir(folder):
        raise ValueError(f"trajectory: {path!r} must be a file in an existing folder")
    return path


def _chars(text):
    """Text as HOOMD logs it: the UTF-8 bytes and a NUL, as int8."""
    return np.frombuffer(text.encode("utf-8") + b"\0", dtype=np.int8).copy()


def log_text(log, key):
    """The text of a log entry written by :func:`_chars` (None when absent)."""
    a = log.get(key)
    if a is None:
        return None
    return np.asarray(a, dtype=np.int8).tobytes().split(b"\0", 1)[0].decode("utf-8")


def _first_log(cfg):
    """What the first frame says about the run: walls, origin, configuration."""
    half = np.array([cfg.lx, cfg.ly, cfg.lz]) / 2.0
    log = {"ffs/format": _chars(TRAJECTORY_FORMAT), "ffs/y_boundary": _chars(cfg.y_boundary),
           "ffs/shear_rate": np.array([cfg.shear_rate]), "ffs/origin": half,
           "ffs/config_toml": _chars(cfg.to_toml()), "ffs/config_sha256": _chars(config_hash(cfg))}
    if cfg.y_boundary == "walls":
        log["ffs/walls"] = np.array([-half[1], half[1]])
    return log


def _frame(cfg, state, offset, first):
    import gsd.hoomd

    f = gsd.hoomd.Frame()
    f.configuration.box = [cfg.lx, cfg.ly, cfg.lz, 0.0, 0.0, 0.0]
    f.configuration.step = int(state.step)
    f.particles.N = state.n
    f.particles.types = [TYPE_NAME]
    f.particles.typeid = np.zeros(state.n, dtype=np.uint32)
    f.particles.diameter = np.full(state.n, cfg.diameter, dtype=np.float32)
    f.particles.position = (state.pos - np.array([cfg.lx, cfg.ly, cfg.lz]) / 2.0).astype(np.float32)
    f.particles.velocity = np.asarray(state.vel).astype(np.float32)
    f.log = {"particles/ffs/position": np.array(state.pos, dtype=np.float64),
             "particles/ffs/velocity": np.array(state.vel, dtype=np.float64),
             "ffs/time": np.array([state.step * cfg.dt]), "ffs/sampling_time": np.array([offset * cfg.dt]),
             "ffs/le_offset": np.array([state.le_offset]), **(_first_log(cfg) if first else {})}
    return f


def _sync(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
    folder = os.open(os.path.dirname(os.path.abspath(path)), os.O_RDONLY)
    try:
        os.fsync(folder)
    except OSError:
        pass
    finally:
        os.close(folder)


def _source(path, cfg, steps, kept):
    """The trajectory an interrupted run left (``PATH.part``, or ``PATH`` when it was
    finished), checked to hold its first ``kept`` frames at ``steps``; CheckpointError otherwise."""
    import gsd.hoomd

    src = next((p for p in (partial_path(path), path) if os.path.isfile(p)), None)
    if src is None:
        raise CheckpointError(f"trajectory {partial_path(path)!r} is missing, so the frames written before the "
                              "checkpoint are lost; remove the checkpoint to start afresh")
    try:
        with gsd.hoomd.open(src, "r") as old:
            problem = _mismatch(old, cfg, steps, kept)
    except (OSError, RuntimeError, KeyError, ValueError) as err:
        problem = f"cannot be read ({type(err).__name__}: {err})"
    if problem is not None:
        raise CheckpointError(f"trajectory {src!r} {problem}; remove the checkpoint to start afresh")
    return src


def _mismatch(old, cfg, steps, kept):
    if len(old) < kept:
        return f"holds {len(old)} frames, the checkpoint follows frame {kept}"
    if log_text(old[0].log, "ffs/config_sha256") != config_hash(cfg):
        return "is of another configuration"
    for i in range(kept):
        if int(old[i].configuration.step) != steps[i]:
            return f"has frame {i} at step {int(old[i].configuration.step)}, not {steps[i]}"
    return None


class TrajectoryWriter:
    """The frames of one run, written to ``partial_path(path)`` and renamed to ``path`` by
    :meth:`finish`.

    ``sampling_start`` is the step counter at the start of sampling. ``kept`` is the number of
    frames a run continued from a checkpoint has already written (:meth:`kept_frames`): they are
    copied from the trajectory left by the interrupted run (``PATH.part``, or ``PATH`` when it was
    finished), frames past them dropped. Without ``kept`` a fresh file is begun.
    """

    def __init__(self, path, cfg, sampling_start, kept=0):
        self.path, self.cfg = check_path(path), cfg
        self.part = partial_path(self.path)
        self.offsets = frame_offsets(cfg)
        self.steps = sampling_start + self.offsets
        self.written, self._file = int(kept), None
        if kept:
            self._keep(kept)
        elif os.path.exists(self.part):
            os.remove(self.part)

    @staticmethod
    def kept_frames(cfg, phase, chunks):
        """Frames written before a checkpoint after ``chunks`` chunks of ``phase``: none in the
        warm-up, those up to ``chunks * sample_every`` steps of sampling."""
        if phase != "sampling":
            return 0
        return int(np.count_nonzero(frame_offsets(cfg) <= chunks * cfg.sample_every))

    @classmethod
    def problem(cls, path, cfg, saved):
        """None when the trajectory at ``path`` (or ``PATH.part``) can go on from the
        :class:`~ffs.particles.run.checkpoint.Checkpoint` ``saved``; else a CheckpointError."""
        kept = cls.kept_frames(cfg, saved.phase, saved.chunks)
        if kept:
            _source(os.fspath(path), cfg, saved.info["initial_step"] + cfg.warmup_steps + frame_offsets(cfg), kept)

    def _keep(self, kept):
        """Copy the first ``kept`` frames of the interrupted run's trajectory into a new PATH.part."""
        import gsd.hoomd

        src = _source(self.path, self.cfg, self.steps, kept)
        first_only = set(_first_log(self.cfg))

        def copy(tmp):
            with gsd.hoomd.open(src, "r") as old, gsd.hoomd.open(tmp, "w") as new:
                for i in range(kept):
                    f = old[i]
                    if i:   # gsd.hoomd gives every frame the first frame's log entries
                        f.log = {k: v for k, v in f.log.items() if k not in first_only}
                    new.append(f)
        atomic_write(self.part, copy)
        if src == self.path:
            os.remove(self.path)

    def due(self, lo, hi):
        """The sampling offsets in (lo, hi] at which frames are written."""
        return [int(o) for o in self.offsets[(self.offsets > lo) & (self.offsets <= hi)]]

    def write(self, state, offset):
        """Append the frame of ``state``, ``offset`` steps after the start of sampling."""
        import gsd.hoomd

        if int(state.step) != self.steps[self.written]:
            raise RuntimeError(f"trajectory: frame {self.written} is due at step {self.steps[self.written]}, "
                               f"not {state.step}")
        if self._file is None:
            self._file = gsd.hoomd.open(self.part, "r+" if self.written else "w")
        self._file.append(_frame(self.cfg, state, offset, self.written == 0))
        self._file.flush()   # to the OS at once: PATH.part can be read while the run goes on
        self.written += 1

    def sync(self):
        """Flush the frames written so far to disk (before a checkpoint)."""
        if self._file is not None:
            self._file.flush()
            _sync(self.part)

    def finish(self):
        """Sync the last frame and give the file its final name."""
        if self.written != self.steps.size:
            raise RuntimeError(f"trajectory: {self.written} of {self.steps.size} frames written")
        self.sync()
        self.close()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(self.part, 0o666 & ~umask)   # the mode of the other files (gsd makes it owner-only)
        os.replace(self.part, self.path)
        _sync(self.path)
        return self.path

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None


def read_frame(path, frame=-1):
    """(frame, log) of frame ``frame`` (negative: from the end) of a trajectory file: the
    gsd.hoomd Frame and its log (with the first frame's entries)."""
    import gsd.hoomd

    with gsd.hoomd.open(os.fspath(path), "r") as traj:
        n = len(traj)
        if not n:
            raise ValueError(f"{os.fspath(path)!r}: a trajectory without frames")
        i = frame + n if frame < 0 else frame
        if not 0 <= i < n:
            raise ValueError(f"--frame {frame}: {os.fspath(path)!r} has frames 0 to {n - 1}")
        f = traj[i]
    return f, f.log
