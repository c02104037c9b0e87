"""Checkpoints of a running simulation: what :func:`ffs.particles.run.simulate` needs to go on.

A checkpoint file (NumPy ``.npz``, format :data:`CHECKPOINT_FORMAT`, read without pickles)
holds the :class:`~ffs.particles.engine.state.State` reached (positions, velocities, step counter,
Lees-Edwards offset, bit for bit), the phase (``"warmup"`` or ``"sampling"``) and the number
of chunks of ``sample_every`` steps done in it, the arrays of every accumulator (the pilot;
in sampling also the profiles, core moments, histograms, time series, collision counts and
time-block edges), the seconds spent so far, and the identity of the run: :func:`config_hash`
of the configuration, the ffs version and the origin (random placement, or the hash of the
initial state given). A checkpoint whose identity differs from the run's is refused
(:class:`CheckpointError`).

Checkpoints are taken only after a chunk, where the state and the sums say all there is to
know (the random numbers are keyed on seed, particle and step), so a run continued from one
gives the arrays of a run never stopped, bit for bit, wherever the checkpoints fall.

A file is written under a temporary name in the same folder (``.NAME.XXXXXXXX.tmp``,
:func:`~ffs.particles._files.io.atomic_write`), flushed to disk (fsync), then renamed over the
last one, and the folder is synced: a kill at any moment leaves the last checkpoint whole.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
import zipfile
from dataclasses import dataclass

import numpy as np

from ffs.particles._files.io import atomic_write, package_version
from ffs.particles.engine.state import State
from .seeds import config_hash

__all__ = ["CHECKPOINT_FORMAT", "CheckpointError", "Checkpoint", "CheckpointWriter", "origin",
           "identity_problem", "load", "remove"]

CHECKPOINT_FORMAT = "ffs.checkpoint/1"
#: The phases of a run, in order.
PHASES = ("warmup", "sampling")


class CheckpointError(ValueError):
    """A checkpoint file cannot continue this run (another configuration, version or start, or
    not a whole checkpoint); the message names the file and the reason."""


def origin(initial_state=None):
    """How a run starts: ``"placed"`` (random placement) or the SHA-256 of the State it was given."""
    if initial_state is None:
        return "placed"
    h = hashlib.sha256(np.ascontiguousarray(initial_state.pos, "<f8").tobytes())
    h.update(np.ascontiguousarray(initial_state.vel, "<f8").tobytes())
    h.update(f"{initial_state.step} {initial_state.le_offset!r}".encode("ascii"))
    return h.hexdigest()


def _identity(cfg, start):
    return {"format": CHECKPOINT_FORMAT, "config_sha256": config_hash(cfg, package_version("ffs")),
            "ffs_version": package_version("ffs"), "origin": start}


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint read back from ``path``: the state, ``phase`` and ``chunks`` done in it,
    the accumulator arrays, and ``info`` (step_seconds, wall_seconds, initial_step, resumes)."""
    path: str
    state: State
    phase: str
    chunks: int
    arrays: dict
    info: dict


def _read_meta(path):
    """The JSON metadata of a checkpoint file (CheckpointError when it is not one, or when a
    member of it fails its CRC-32: damaged as a cut file is)."""
    try:
        with zipfile.ZipFile(path) as zf:
            bad = zf.testzip()     # reads every member: a flipped byte anywhere is found here
        if bad is not None:
            raise zipfile.BadZipFile(f"{bad} fails its CRC-32 check")
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta_json"][()]))
    except FileNotFoundError:
        raise
    except Exception as err:  # noqa: BLE001 - any unreadable file is "not a checkpoint"
        raise CheckpointError(f"checkpoint {path!r} cannot be read ({type(err).__name__}: {err})") from None
    if not isinstance(meta, dict) or meta.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path!r} is not an ffs checkpoint (format {CHECKPOINT_FORMAT!r})")
    return meta


def _mismatch(path, meta, cfg, start):
    """Why a checkpoint with metadata ``meta`` cannot continue a run of ``cfg`` from ``start``,
    or None."""
    want = _identity(cfg, start)
    for key, what in (("ffs_version", "another ffs version"), ("config_sha256", "another configuration"),
                      ("origin", "another initial state")):
        if meta.get(key) != want[key]:
            return (f"checkpoint {path!r} is of {what} ({key} {meta.get(key)!r}, this run {want[key]!r}); "
                    "remove it to start afresh")
    return None


def identity_problem(path, cfg, start="placed"):
    """Why the checkpoint at ``path`` cannot continue a run of ``cfg`` from ``start``
    (:func:`origin`), or None when it can."""
    try:
        return _mismatch(path, _read_meta(path), cfg, start)
    except CheckpointError as err:
        return str(err)


def load(path, cfg, start="placed"):
    """The :class:`Checkpoint` at ``path`` for a run of ``cfg`` from ``start``; CheckpointError
    when it is of another configuration, version or start, or is not whole."""
    path = os.fspath(path)
    meta = _read_meta(path)
    problem = _mismatch(path, meta, cfg, start)
    if problem is not None:
        raise CheckpointError(problem)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files if k != "meta_json"}
        state = State(arrays.pop("state.pos"), arrays.pop("state.vel"), int(arrays.pop("state.step")),
                      float(arrays.pop("state.le_offset")))
        phase, chunks = meta["phase"], int(meta["chunks"])
        if phase not in PHASES or chunks < 0:
            raise ValueError(f"phase {phase!r}, chunks {chunks}")
        info = {k: meta[k] for k in ("step_seconds", "wall_seconds", "initial_step", "resumes")}
    except Exception as err:  # noqa: BLE001 - a member cut or damaged (zipfile.BadZipFile) as well
        raise CheckpointError(f"checkpoint {path!r} is not whole: {type(err).__name__}: {err}") from None
    if state.n != cfg.n_particles:
        raise CheckpointError(f"checkpoint {path!r} has {state.n} particles, the configuration {cfg.n_particles}")
    return Checkpoint(path, state, phase, chunks, arrays, info)


def remove(path):
    """Remove a checkpoint file (nothing when there is none)."""
    try:
        os.remove(path)
    except FileNotFoundError:
        pass


def _fsync_folder(folder):
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:   # a folder that cannot be opened (some platforms): the rename stands
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write(path, arrays):
    def write(tmp):
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
    atomic_write(path, write)
    _fsync_folder(os.path.dirname(os.path.abspath(path)))


class CheckpointWriter:
    """Writes the checkpoints of one run to ``path``, every ``cfg.checkpoint_interval``.

    :meth:`due` says, after a chunk, whether one is to be written: when the step counter has
    gone ``steps`` past the last checkpoint (or the start), or ``seconds`` of wall time have
    passed since then. :meth:`write` writes it.
    """

    def __init__(self, path, cfg, start, state, resumes=0, clock=time.monotonic):
        self.path = os.fspath(path)
        self.steps, self.seconds = cfg.checkpoint_interval
        self.identity = _identity(cfg, start)
        self.resumes, self.clock = int(resumes), clock
        self._step, self._time = state.step, clock()

    def due(self, state):
        if self.steps is not None:
            return state.step - self._step >= self.steps
        return self.seconds is not None and self.clock() - self._time >= self.seconds

    def write(self, state, phase, chunks, arrays, step_seconds, wall_seconds, initial_step):
        """Write the checkpoint of ``state`` after ``chunks`` chunks of ``phase``, with the
        accumulator ``arrays`` ({name: array}) and the seconds spent so far."""
        meta = {**self.identity, "phase": phase, "chunks": int(chunks), "step_seconds": float(step_seconds),
                "wall_seconds": float(wall_seconds), "initial_step": int(initial_step), "resumes": self.resumes,
                "step": state.step}
        data = {"meta_json": np.array(json.dumps(meta)), "state.pos": np.asarray(state.pos),
                "state.vel": np.asarray(state.vel), "state.step": np.array(state.step, dtype=np.int64),
                "state.le_offset": np.array(state.le_offset, dtype=np.float64)}
        data.update(arrays)
        _write(self.path, data)
        self._step, self._time = state.step, self.clock()
