"""A write that runs out of room fails naming the file and the cause, leaving nothing half-written.

Real limits in subprocesses: RLIMIT_FSIZE (with SIGXFSZ ignored, so a write past it fails with
EFBIG instead of killing the process) and, where this process may mount one, a tiny tmpfs
(ENOSPC). netCDF reports both as "NetCDF: HDF error"; ffs.particles._files.io.atomic_write names
the cause. About 20 s, most of it the subprocesses' imports.
"""
import json
import os
import subprocess
import sys
import uuid

import pytest

from ffs.cli import main

RUN = ["run", "table1:13", "--set", "n=30", "--set", "warmup=20", "--set", "sample=30", "--no-progress"]
STEM = "table1_13_member0"

# Runs ffs's command line, or (``writers``) every writer of ffs into a folder, under a file size
# limit (0: none). argv: limit, then the command line or "writers RESULT_FILE FOLDER".
SCRIPT = r"""
import json, os, resource, signal, sys
limit = int(sys.argv[1])
if limit:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
if sys.argv[2] != "writers":
    from ffs.cli import main
    sys.exit(main(sys.argv[2:]))
import numpy as np
from ffs.particles import EnsembleResult, SimulationResult
from ffs.particles.files import WriteError, write_json
from ffs.particles.run import checkpoint
res = SimulationResult.from_netcdf(sys.argv[3])
out = sys.argv[4]
big = {"x": np.arange(20000.0)}
writers = {
    "result.nc": lambda p: res.to_netcdf(p),
    "state.nc": lambda p: res.final_state.save(p),
    "summary.json": lambda p: write_json(p, {"values": list(range(2000))}),
    "member.checkpoint.npz": lambda p: checkpoint._write(p, big),
    "ensemble.nc": lambda p: EnsembleResult([res, res]).to_netcdf(p),
}
failures = {}
for name, write in writers.items():
    path = os.path.join(out, name)
    try:
        write(path)
    except WriteError as err:
        failures[name] = [str(err), err.errno, err.filename]
from ffs.particles.files import atomic_write
def lost(path):
    raise RuntimeError("lease lost")
try:     # an error of the check before the rename is no write error, whatever the room left
    atomic_write(os.path.join(out, "empty"), lambda p: None, before_rename=lost)
except RuntimeError as err:
    failures["before_rename"] = [type(err).__name__, str(err)]
print(json.dumps(failures))
"""


def _limited(limit, *argv):
    return subprocess.run([sys.executable, "-c", SCRIPT, str(limit), *map(str, argv)],
                          capture_output=True, text=True, timeout=300)


def _left(folder):
    """The files in folder but the runner's lock file."""
    return sorted(n for n in os.listdir(folder) if n != ".ffs.lock")


def _contents(folder):
    return {n: open(os.path.join(folder, n), "rb").read() for n in _left(folder)}


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A folder with the files of a finished tiny run (its kernels compiled, in this process)."""
    out = tmp_path_factory.mktemp("finished")
    assert main(RUN + ["--out", str(out)]) == 0
    return out


def _check_writers(proc, folder, cause, code):
    assert proc.returncode == 0, proc.stderr
    failures = json.loads(proc.stdout.strip().splitlines()[-1])
    assert failures.pop("before_rename") == ["RuntimeError", "lease lost"]
    assert set(failures) == {"result.nc", "state.nc", "summary.json", "member.checkpoint.npz", "ensemble.nc"}
    for name, (text, errno_, filename) in failures.items():
        path = os.path.join(folder, name)
        assert filename == path and text.startswith(f"cannot write {path}: {cause}"), (name, text)
        assert errno_ == code
    assert _left(folder) == []


def test_a_file_size_limit_names_the_file_and_keeps_the_old_one(finished, tmp_path):
    import errno

    # a fresh folder: exit code 1, the result path and the cause, nothing left
    fresh = tmp_path / "fresh"
    proc = _limited(50_000, *RUN, "--out", fresh)
    path = fresh / f"{STEM}.nc"
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        f"ffs run: failed: cannot write {path}: file size limit exceeded (RLIMIT_FSIZE 50000 bytes)")
    assert _left(fresh) == []
    # --force over finished files: the same failure, the old files kept byte for byte
    before = _contents(finished)
    proc = _limited(50_000, *RUN, "--out", finished, "--force")
    assert proc.returncode == 1 and f"cannot write {finished / STEM}.nc: file size limit exceeded" in proc.stderr
    assert _contents(finished) == before
    # every writer: result, state, summary JSON, checkpoint, ensemble file
    out = tmp_path / "writers"
    out.mkdir()
    _check_writers(_limited(1000, "writers", finished / f"{STEM}.nc", out), out,
                   "file size limit exceeded (RLIMIT_FSIZE 1000 bytes)", errno.EFBIG)


@pytest.fixture
def tmpfs(tmp_path):
    """mount(size) -> a folder on a new tmpfs of that many bytes; skipped where mount is refused."""
    mounted = []

    def mount(size):
        where = tmp_path / f"disk-{uuid.uuid4().hex[:6]}"
        where.mkdir()
        proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                              capture_output=True, text=True)
        if proc.returncode:
            pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")
        mounted.append(where)
        return where
    yield mount
    for where in mounted:
        subprocess.run(["umount", str(where)], check=True)


def test_a_full_disk_names_the_file_and_keeps_the_old_one(finished, tmpfs):
    import errno

    # 64 KiB: the lease and the lock fit, the result (about 120 KiB) does not
    out = tmpfs("64k") / "out"
    proc = _limited(0, *RUN, "--out", out)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        f"ffs run: failed: cannot write {out / STEM}.nc: no space left on device")
    assert _left(out) == []
    # 200 KiB: a first run fits, a second under --force does not; the first's files stay
    out = tmpfs("200k")
    assert _limited(0, *RUN, "--out", out).returncode == 0
    before = _contents(out)
    proc = _limited(0, *RUN, "--out", out, "--force")
    assert proc.returncode == 1 and f"cannot write {out / STEM}.nc: no space left on device" in proc.stderr
    assert _contents(out) == before
    # a disk without a free byte: the run stops before any work, naming the folder
    full = tmpfs("64k")
    with open(full / "filler", "wb") as fh:
        with pytest.raises(OSError, match="No space left"):
            fh.write(b"\0" * (1 << 20))
            fh.flush()
    proc = _limited(0, *RUN, "--out", full)
    assert proc.returncode == 1
    assert proc.stderr.strip().splitlines()[-1] == (
        f"ffs run: failed: output folder {str(full)!r} cannot be written: no space left on device")
    # every writer
    out = full / "writers"
    out.mkdir()
    _check_writers(_limited(0, "writers", finished / f"{STEM}.nc", out), out, "no space left on device",
                   errno.ENOSPC)
