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


def test_a_huge_profile_is_refused_before_it_is_read(tmp_path):
    import pytest

    from ffs.particles import ConfigError, SimulationConfig

    big, wide = tmp_path / "big.csv", tmp_path / "wide.csv"
    with open(big, "wb") as fh:     # 2 GB of NUL bytes, sparse: nothing of it is on disk
        fh.truncate(2 << 30)
    wide.write_text("y, U, D_xx, D_yy, D_zz, D_xy  # " + "x" * 5000 + "\n0, 0, 1, 1, 1, 0\n")
    for path, why in ((big, "bytes, more than"), (wide, "line 1 is longer than")):
        t = time.perf_counter()
        with pytest.raises(ConfigError, match=r"^\[fluid\] profile: .*" + why):
            SimulationConfig(lx=100.0, ly=50.0, lz=100.0, n=10, diameter=1.0, tau_v=10.0, profile=str(path))
        assert time.perf_counter() - t < 1.0


def tiny_result(folder, name="tiny", **changes):
    """A result file of a tiny run (written as ffs run writes it)."""
    from ffs.runs import run_config

    cfg = folder / f"{name}.toml"
    cfg.write_text(small_run(5.0))
    return run_config(str(cfg), str(folder / "runs"), progress=False, echo=lambda line: None,
                      overrides=changes)[0]


def test_a_result_file_missing_a_variable_is_refused_naming_it(tmp_path, capsys):
    import h5py

    from ffs.particles._files import integrity

    path = tiny_result(tmp_path)
    with h5py.File(path, "r+") as f:
        del f["moment_xx"]
    integrity.seal(path)             # re-sealed: the checksum holds, the variable is gone
    assert main(["report", os.path.dirname(path), "--out", str(tmp_path / "report")]) == 3
    err = capsys.readouterr().err
    assert path in err and "'moment_xx'" in err and "missing" in err and "KeyError" not in err, err


def test_members_run_differently_are_refused_or_reported_apart(tmp_path, capsys):
    import shutil

    from ffs.runs import run_config

    cfg = tmp_path / "mix.toml"
    cfg.write_text(small_run(5.0))
    quiet = dict(progress=False, echo=lambda line: None, ensembles=2)
    a = run_config(str(cfg), str(tmp_path / "A"), **quiet)
    b = run_config(str(cfg), str(tmp_path / "B"), overrides={"dt": 0.1}, **quiet)
    mixed = tmp_path / "M"
    mixed.mkdir()
    for src in (a[0], b[1]):        # member 0 of one ensemble, member 1 of the other
        shutil.copy(src, mixed)
    args = ["report", str(mixed), "--out", str(tmp_path / "R")]
    assert main(args) == 3
    err = capsys.readouterr().err
    assert "mix_member0.nc" in err and "mix_member1.nc" in err and "[run] dt (0.05 and 0.1)" in err, err
    assert main(args + ["--allow-mixed"]) == 0
    text = (tmp_path / "R" / "report.md").read_text()
    assert "| mix |" in text and "| mix (2) |" in text
    shutil.copy(a[1], mixed)        # both members of one run alike: averaged, the other apart
    assert main(args + ["--allow-mixed"]) == 0


def test_an_output_path_that_is_not_utf8_is_refused_before_work(tmp_path, capsys):
    from ffs.particles import SimulationResult

    cfg = tmp_path / "utf.toml"
    cfg.write_text(small_run(5.0))
    bad = os.fsdecode(os.fsencode(str(tmp_path)) + b"/bad\xff")
    t = time.perf_counter()
    assert main(["run", str(cfg), "--out", bad, "--no-progress"]) == 1     # output that cannot be written
    assert time.perf_counter() - t < 5.0 and not os.path.exists(bad)
    err = capsys.readouterr().err
    assert "bad\\xff" in err and "not UTF-8" in err, err
    path = tiny_result(tmp_path)
    assert SimulationResult.from_netcdf(os.fsencode(path)).config.n_particles == 300   # a bytes path is a path
