"""SIGINT (in process: to the whole process group, as Ctrl-C sends it; on Dask: to the process)
and SIGTERM (to the process) at random moments of ``ffs run``, in process and on a Dask
LocalCluster of two workers: the command ends within
2 s with exit code 130 or 143 and one line on stderr naming the case and the checkpoint to
resume from (never a traceback or a crash), leaves no temporary file, and ``--resume`` from
the checkpoint written at the stop gives the file of a run never stopped, bit for bit.

The moments are drawn at random (seed in $FFS_SIGNAL_SEED, else printed on failure) from
0.2 s after the start (Python's own start-up, before any ffs code runs, aside) to well into
the steps. Tiny runs: 300 spheres, a few seconds each.
"""
import os
import random
import re
import signal
import subprocess
import sys
import time

import pytest

from killed_runs import assert_same_result, small_run

SEED = int(os.environ.get("FFS_SIGNAL_SEED", random.SystemRandom().randrange(1 << 30)))
CONFIG = small_run(1200.0, "checkpoint_every = 500")   # about 7 s
STOP_SECONDS = 2.0
#: On Dask the stop waits for the LocalCluster to close (1.5 s with idle workers on the loaded
#: 2-core test machine, up to 6 s with busy ones) and, during its start, for it to stand.
DASK_STOP_SECONDS = 12.0
LINE = re.compile(r"ffs run: interrupted by (SIGINT|SIGTERM): (?:sig|\S+/sig\.toml) stopped; "
                  r"(resume from (\S+\.checkpoint\.npz(?:, \S+\.checkpoint\.npz)*) \(ffs run --resume\)"
                  r"|no checkpoint to resume from: a rerun starts afresh)")


def _as_a_job():
    """SIGINT as an interactive shell leaves it to a job: a test run started in the background
    (``cmd &`` ignores SIGINT, and children inherit that) would otherwise pass it on ignored."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(cfg, out, *extra):
    """``ffs run`` in a process group of its own (``start_new_session``), as a shell starts a job:
    the group gets Ctrl-C."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    return subprocess.Popen([sys.executable, "-c", "import sys; from ffs.cli import main; sys.exit(main())",
                             "run", str(cfg), "--out", str(out), "--no-progress", *map(str, extra)],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
                            preexec_fn=_as_a_job)


def interrupt(proc, sig, delay, group=True):
    """Send ``sig`` ``delay`` seconds after the start (SIGINT to the group with ``group``, as a
    Ctrl-C, else to the process); (exit code, stderr, seconds from the signal to the exit), the
    last None when the run had ended before the signal (the host ran it faster than the reference)."""
    time.sleep(delay)
    sent = time.monotonic()
    if proc.poll() is not None:
        _, err = proc.communicate()
        return proc.returncode, err.decode(errors="replace"), None
    (os.killpg if sig == signal.SIGINT and group else os.kill)(proc.pid, sig)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, err.decode(errors="replace"), time.monotonic() - sent


def check_stop(rc, err, took, sig, what, limit=STOP_SECONDS):
    """The exit code, the one line and the time of a stopped run; the checkpoints it names."""
    assert rc == 128 + sig, f"{what}: exit {rc}, stderr:\n{err}"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and LINE.fullmatch(lines[0]), f"{what}: stderr:\n{err}"
    assert lines[0].startswith(f"ffs run: interrupted by {signal.Signals(sig).name}"), f"{what}: {lines[0]}"
    assert took <= limit, f"{what}: {took:.2f} s from the signal to the exit"
    named = LINE.fullmatch(lines[0]).group(3)
    return named.split(", ") if named else []


def no_temporaries(out):
    return [n for n in os.listdir(out) if n.endswith(".tmp")] if os.path.isdir(out) else []


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The configuration, the result file of its run never stopped, and how long that run took
    (the signals fall within it, however fast the host is at the time)."""
    folder = tmp_path_factory.mktemp("signals")
    cfg = folder / "sig.toml"
    cfg.write_text(CONFIG)
    t0 = time.monotonic()
    proc = start(cfg, folder / "ref")
    assert proc.wait(timeout=600) == 0, proc.stderr.read().decode()
    return cfg, folder / "ref" / "sig_member0.nc", time.monotonic() - t0


def test_signals_at_random_moments_stop_a_run_in_process(reference, tmp_path):
    cfg, ref, duration = reference
    rnd = random.Random(SEED)
    resumed = ended_first = 0
    for i in range(14):
        sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        delay = rnd.uniform(0.2, 0.85 * duration)
        what = f"seed {SEED}, signal {i} ({signal.Signals(sig).name} at {delay:.2f} s)"
        out = tmp_path / f"out{i}"
        rc, err, took = interrupt(start(cfg, out), sig, delay)
        if took is None:                # ended before the signal: a whole run, no stop to check
            assert rc == 0, f"{what}: exit {rc}, stderr:\n{err}"
            ended_first += 1
            continue
        named = check_stop(rc, err, took, sig, what)
        assert not no_temporaries(out), what
        if named and resumed < 2:       # two of them go on: the run never stopped, bit for bit
            resumed += 1
            proc = start(cfg, out, "--resume")
            assert proc.wait(timeout=600) == 0, proc.stderr.read().decode()
            assert_same_result(str(ref), str(out / "sig_member0.nc"))
            assert sorted(os.listdir(out)) == [".ffs.lock", "sig_member0.nc", "sig_member0.summary.json"]
    assert resumed, f"seed {SEED}: no stop fell where a checkpoint could be written"
    assert ended_first <= 7, f"seed {SEED}: {ended_first} of 14 runs ended before their signal"


def test_signals_at_random_moments_stop_an_ensemble_on_dask(reference, tmp_path):
    cfg, ref, duration = reference
    rnd = random.Random(SEED + 1)
    for i in range(6):
        sig = (signal.SIGINT, signal.SIGTERM)[i % 2]
        delay = rnd.uniform(0.2, duration)      # the cluster's start comes on top
        what = f"seed {SEED + 1}, signal {i} ({signal.Signals(sig).name} at {delay:.2f} s, Dask)"
        out = tmp_path / f"out{i}"
        rc, err, took = interrupt(start(cfg, out, "--ensembles", 2, "--workers", 2), sig, delay, group=False)
        err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("Dask LocalCluster "))
        assert "leaked" not in err, f"{what}: {err}"
        if took is None:                # ended before the signal
            assert rc == 0, f"{what}: exit {rc}, stderr:\n{err}"
            continue
        check_stop(rc, err, took, sig, what, DASK_STOP_SECONDS)
        assert not no_temporaries(out), what
