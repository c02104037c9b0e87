"""Damaged or hostile input named before any work: a checkpoint with a bad CRC, a huge profile,
result files of mixed configurations or missing a variable, output paths that cannot be
written (not UTF-8, a read-only folder, a full disk). Real files, real processes."""
import os
import signal
import threading
import time
import zipfile

from ffs.cli import main
from killed_runs import small_run


def stop_at_first_checkpoint(path, sig=signal.SIGTERM):
    """A thread that sends ``sig`` to this process once ``path`` exists (the run then writes a
    last checkpoint and stops, ffs.particles.run.interrupt)."""
    def watch():
        deadline = time.monotonic() + 120
        while not os.path.exists(path) and time.monotonic() < deadline:
            time.sleep(0.005)
        os.kill(os.getpid(), sig)
    t = threading.Thread(target=watch, daemon=True)
    t.start()
    return t


def flip_bytes(npz, member, count=8):
    """Flip ``count`` bytes in the middle of the data of ``member`` of a stored (uncompressed) zip."""
    with zipfile.ZipFile(npz) as zf:
        info = zf.getinfo(member)
    with open(npz, "r+b") as fh:
        fh.seek(info.header_offset + 26)
        name_len, extra_len = int.from_bytes(fh.read(2), "little"), int.from_bytes(fh.read(2), "little")
        at = info.header_offset + 30 + name_len + extra_len + info.compress_size // 2
        fh.seek(at)
        data = fh.read(count)
        fh.seek(at)
        fh.write(bytes(b ^ 0xFF for b in data))


def test_a_checkpoint_with_a_bad_crc_is_named_or_discarded(tmp_path, capsys):
    cfg, out = tmp_path / "crc.toml", tmp_path / "out"
    cfg.write_text(small_run(400.0, "checkpoint_every = 100"))
    ckpt = out / "crc_member0.checkpoint.npz"
    args = ["run", str(cfg), "--out", str(out), "--no-progress"]
    stop_at_first_checkpoint(ckpt).join(0)
    assert main(args) == 128 + signal.SIGTERM
    assert ckpt.is_file()
    flip_bytes(ckpt, "state.pos.npy")
    capsys.readouterr()
    assert main(args + ["--resume"]) == 3        # --resume: refused, the file named
    err = capsys.readouterr().err
    assert str(ckpt) in err and "CRC-32" in err, err
    assert main(args) == 0                        # a rerun discards it, as a cut one
    assert sorted(os.listdir(out)) == [".ffs.lock", "crc_member0.nc", "crc_member0.summary.json"]
