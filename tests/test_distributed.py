"""Sweeps on Dask distributed: the same files serially, on a LocalCluster and on a separately
started scheduler with workers; a worker or the client killed with SIGKILL; member seeds.

Independent references: the serial run in this process (counter-based random numbers give the
same numbers in any process), the member seeds recomputed here from SHA-256 and numpy's
SeedSequence as the scheme documents them, and the process table (/proc) for the processes
left after a kill. Real components throughout: a LocalCluster, ``dask scheduler`` and
``dask worker`` subprocesses, ``ffs sweep`` as a subprocess. Each run is 40 particles of a
Table-1 case for a few thousand steps (about 0.5 s, plus the numba cache load of a new worker).
"""
import hashlib
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ffs import cases as fcases
from ffs import particles
from ffs import sweep as fsweep
from ffs.cli import main
from ffs.batch import tasks as runner
from ffs.particles.run import seeds as run_seeds

DASK = os.path.join(os.path.dirname(sys.executable), "dask")
CASES = ["table1:10", "table1:13"]
OVERRIDES = {"n": 40, "warmup": 10.0, "sample": 4000.0}
SET = [arg for k, v in OVERRIDES.items() for arg in ("--set", f"{k}={v}")]
#: summary entries that measure time, not the run
TIMING = ("wall_seconds", "step_seconds", "particle_steps_per_second")


def _env():
    return dict(os.environ, NUMBA_NUM_THREADS="1",
                DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION="1.0")


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    """The sweep run in this process: {file name: path}."""
    out = tmp_path_factory.mktemp("serial")
    paths = fsweep.run_sweep(CASES, out, workers=0, ensembles=2, progress=False, **OVERRIDES)
    return {os.path.basename(p): p for p in paths}


def _assert_same_files(folder, serial):
    """Every member file of ``serial`` is in ``folder`` with bit-identical payload arrays and
    the same configuration and summary apart from timing entries."""
    for name, ref_path in serial.items():
        a = particles.SimulationResult.from_netcdf(ref_path)
        b = particles.SimulationResult.from_netcdf(os.path.join(folder, name))
        assert a.config == b.config
        for ds_a, ds_b in ((a.profiles, b.profiles), (a.histograms, b.histograms),
                           (a.final_state.to_dataset(), b.final_state.to_dataset())):
            assert sorted(ds_a.data_vars) == sorted(ds_b.data_vars)
            for var in ds_a.data_vars:
                np.testing.assert_array_equal(ds_a[var].values, ds_b[var].values, err_msg=f"{name}: {var}")
        sa, sb = a.summary(), b.summary()
        assert {k: v for k, v in sa.items() if k not in TIMING} == {k: v for k, v in sb.items() if k not in TIMING}
        for key in ("case", "member", "seed", "base_seed", "case_key", "seed_scheme"):
            assert a.metadata[key] == b.metadata[key], key


# ---------------------------------------------------------------------------- seeds
def _documented_seed(base, case, member):
    key = int.from_bytes(hashlib.sha256(case.encode()).digest()[:8], "big")
    return int(np.random.SeedSequence([base, key, member]).generate_state(1, np.uint64)[0]) >> 1


def test_member_seeds_are_distinct_across_cases_and_members():
    names = [f"table1:{r}{v}" for r in range(1, 17) for v in ("", ":laminar", ":dxx0")] + ["default", "hot"]
    seeds = {(n, b, k): run_seeds.member_seed(b, n, k) for n in names for b in (1, 13, 14) for k in range(20)}
    assert len(set(seeds.values())) == len(seeds)                 # no two (case, base, member) share a stream
    assert all(0 <= s < 2 ** 63 for s in seeds.values())
    # the arithmetic scheme seed + k made member 1 of table1:13 the stream of member 0 of table1:14
    assert seeds["table1:13", 13, 1] != seeds["table1:14", 14, 0]
    for n, b, k in list(seeds)[::97]:
        assert seeds[n, b, k] == _documented_seed(b, n, k)
    # member 0 is the same whatever the number of members; one member's file is <stem>_member0.nc
    cfg = fcases.case_config("table1:13", **OVERRIDES)
    assert run_seeds.ensemble_configs(cfg, 1, "table1:13") == run_seeds.ensemble_configs(cfg, 3, "table1:13")[:1]
    tasks = fsweep.plan_sweep(["table1:13"], "out", ensembles=1, **OVERRIDES)
    assert [os.path.basename(t.path) for t in tasks] == ["table1_13_member0.nc"]
    assert tasks[0].config.seed == _documented_seed(13, "table1:13", 0)
    # the key does not depend on Python's string hashing
    code = "from ffs.particles.run import seeds; print(seeds.member_seed(13, 'table1:13', 1))"
    other = subprocess.run([sys.executable, "-c", code], env=dict(_env(), PYTHONHASHSEED="12345"),
                           capture_output=True, text=True, check=True).stdout
    assert int(other) == seeds["table1:13", 13, 1]


# ---------------------------------------------------------------------------- LocalCluster
def test_local_cluster_sweep_equals_serial_and_reports_a_failing_task(tmp_path, serial):
    out = tmp_path / "local"
    # a case that passes the configuration checks and fails in the engine (speeds ~ 1e6 box/dt)
    hot = tmp_path / "hot.toml"
    hot.write_text(fcases.case_config("table1:13", **OVERRIDES, D_scale={"xx": 1e12}).to_toml())
    with pytest.raises(runner.RunError) as err:
        fsweep.run_sweep(CASES + [str(hot)], out, workers=2, ensembles=2, progress=False, **OVERRIDES)
    bad = sorted(str(out / f"hot_member{k}.nc") for k in (0, 1))
    assert sorted(err.value.failures) == bad and all("EngineError" in err.value.failures[b] for b in bad)
    _assert_same_files(out, serial)                # the others completed, identical to the serial run
    assert main(["sweep", *CASES, "--out", str(out), "--ensembles", "2", "--workers", "2", "--no-progress",
                 *SET]) == 0                       # all finished: every file is kept
    _assert_same_files(out, serial)


# ---------------------------------------------------------------------------- processes and kills
def _start(args, **kw):
    return subprocess.Popen(args, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, **kw)


def _stop(procs):
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def _wait(condition, timeout, what):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = condition()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _sweep_cmd(out, *where):
    return [sys.executable, "-m", "ffs.cli", "sweep", *CASES, "--out", str(out), "--ensembles", "2",
            "--no-progress", *SET, *where]


def _kill_a_worker_mid_task(client, out):
    """SIGKILL the process of a worker while it holds a task whose file is not yet written."""
    pids = client.run(os.getpid)

    def busy():
        for addr, keys in client.processing().items():
            for key in keys:
                name = str(key).split("-")[1]
                if not (out / name).exists():
                    return addr, name
        return None
    addr, name = _wait(busy, 60, "a task on a worker")
    os.kill(pids[addr], signal.SIGKILL)
    return name


def test_external_scheduler_survives_a_killed_worker(tmp_path, serial):
    from distributed import Client

    sched_file, out = tmp_path / "scheduler.json", tmp_path / "remote"
    procs = [_start([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                     "--scheduler-file", str(sched_file)])]
    try:
        _wait(sched_file.exists, 60, "the scheduler file")
        procs += [_start([DASK, "worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                          "--no-dashboard", "--death-timeout", "60"]) for _ in range(2)]
        address = json.loads(sched_file.read_text())["address"]
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            sweep = _start(_sweep_cmd(out, "--scheduler", address))
            killed = _kill_a_worker_mid_task(client, out)
            _, err = sweep.communicate(timeout=180)
        assert sweep.returncode == 0, err.decode()
        assert killed in serial
        _assert_same_files(out, serial)           # the killed task reran: every file as in the serial run
    finally:
        _stop(procs)


def _descendants(pid):
    """Process ids whose parent chain leads to ``pid`` (read from /proc)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    parents[int(entry)] = int(fh.read().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
    found, frontier = set(), {pid}
    while frontier:
        frontier = {c for c, p in parents.items() if p in frontier} - found
        found |= frontier
    return found


def _alive(pids):
    out = set()
    for p in pids:
        try:
            with open(f"/proc/{p}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] != "Z":
                    out.add(p)
        except OSError:
            continue
    return out


def test_killed_client_leaves_no_workers_and_the_rerun_keeps_finished_files(tmp_path, serial):
    out = tmp_path / "client"
    sweep = _start(_sweep_cmd(out, "--workers", "2"))
    try:
        first = _wait(lambda: [p for p in out.glob("*_member*.nc")] if out.exists() else None, 120,
                      "a finished member")
        workers = _descendants(sweep.pid)
        assert len(workers) >= 2                   # the LocalCluster's worker processes
        os.kill(sweep.pid, signal.SIGKILL)
        sweep.wait()
        _wait(lambda: not _alive(workers), 5, "the workers to exit")
    finally:
        _stop([sweep])
    finished = {p.name: p.stat().st_mtime_ns for p in out.glob("*_member*.nc")}
    assert {p.name for p in first} <= set(finished) and len(finished) < len(serial)
    assert main(["sweep", *CASES, "--out", str(out), "--ensembles", "2", "--workers", "1", "--no-progress",
                 *SET]) == 0
    assert {n: (out / n).stat().st_mtime_ns for n in finished} == finished    # kept, not rewritten
    _assert_same_files(out, serial)
