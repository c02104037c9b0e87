"""A worker writes a result only while the run that gave it the task holds the output folder
(ffs.batch.outputs: the folder's lock and the lease token beside it). Real processes: the
holder and the checker are separate Python processes; the holder is killed with SIGKILL."""
import os
import signal
import subprocess
import sys

import pytest

from ffs.batch import outputs

HOLD = """
import sys, time
from ffs.batch import outputs
with outputs.output_lock([sys.argv[1]]):
    print(outputs.lease(sys.argv[1]), flush=True)
    time.sleep(600)
"""


def _holder(path):
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(path)], stdout=subprocess.PIPE, text=True)
    return proc, proc.stdout.readline().strip()


def _check_elsewhere(path, token):
    code = ("import sys\nfrom ffs.batch import outputs\n"
            "try:\n    outputs.check_lease(sys.argv[1], sys.argv[2])\nexcept outputs.LeaseLost as e:\n"
            "    print('lost:', e)\nelse:\n    print('held')\n")
    return subprocess.run([sys.executable, "-c", code, str(path), token], capture_output=True, text=True,
                          check=True, timeout=60).stdout.strip()


def test_the_lease_holds_while_its_run_holds_the_folder_and_not_after(tmp_path):
    path = tmp_path / "r_member0.nc"
    proc, token = _holder(path)
    try:
        assert len(token) == 32
        assert _check_elsewhere(path, token) == "held"
        assert _check_elsewhere(path, "0" * 32).startswith("lost:")       # another run's token
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # killed: its lease file is still there, but the lock is free
    assert (tmp_path / outputs.LEASE_NAME).read_text() == token
    out = _check_elsewhere(path, token)
    assert out.startswith("lost:") and str(path) in out
    # a new run takes the folder: the old token is refused, the new one holds
    proc, new = _holder(path)
    try:
        assert new != token
        assert _check_elsewhere(path, token).startswith("lost:")
        assert _check_elsewhere(path, new) == "held"
    finally:
        proc.terminate()
        proc.wait()


def test_a_lost_lease_leaves_no_file(tmp_path):
    """A result whose lease is lost is not renamed into place: no file, no temporary."""
    from ffs import particles

    cfg = particles.SimulationConfig(n=10, diameter=1.0, tau_v=1.0, D={"xx": 1.0, "yy": 1.0, "zz": 1.0},
                                     lx=8.0, ly=8.0, lz=8.0, dt=0.1, warmup=0.2, sample=0.5)
    res = particles.simulate(cfg, progress=False)
    path = tmp_path / "r.nc"
    with outputs.output_lock([path]):
        token = outputs.lease(path)
        outputs.check_lease(path, token)                   # this process holds it
    with pytest.raises(outputs.LeaseLost, match="no longer holds"):
        res.to_netcdf(path, before_rename=lambda p: outputs.check_lease(p, token))
    assert sorted(os.listdir(tmp_path)) == [".ffs.lock"]
