"""The command line around a run: warnings as one line naming the case and member, ``ffs
snapshot`` of a result file and of a trajectory frame (checked against the states in the files),
the report's snapshot figures and its one statement of shared run times."""
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from ffs import analysis, figures as figs, report, sweep  # noqa: E402
from ffs.cli import main  # noqa: E402
from ffs.particles import SimulationResult  # noqa: E402
from ffs.particles.engine.state import State  # noqa: E402

#: Collisionless spheres under Lees-Edwards shear, sampled from the start: T_xx grows by shear
#: production during sampling, so the equilibration test flags the run.
COLD = """
[box]
lx = 20.0
ly = 20.0
lz = 20.0
y_boundary = "lees-edwards"
[particles]
n = 200
diameter = 1.0
collisions = false
[fluid]
tau_v = 1.0
shear_rate = 2.0
D = { xx = 1.0, yy = 0.5, zz = 0.5 }
[run]
dt = 0.02
warmup = 0.0
sample = 2.0
[output]
trajectory_every = 25
"""


@pytest.fixture(scope="module")
def cold(tmp_path_factory):
    d = tmp_path_factory.mktemp("cold")
    (d / "cold.toml").write_text(COLD)
    return d


def test_a_warning_is_one_line_naming_case_and_member(cold, capsys):
    out = cold / "out"
    assert main(["run", str(cold / "cold.toml"), "--out", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    eq = SimulationResult.from_netcdf(str(out / "cold_member0.nc")).summary()["equilibration"]
    assert not eq["equilibrated"]
    line = (f"ffs run: warning: cold member 0: not in the steady state (|z| = {eq['max_abs_z']:.1f} in "
            f"{eq['worst']}); lengthen the warm-up")
    assert err.splitlines() == [line], err          # nothing else: no source line, no file name
    assert main(["run", str(cold / "cold.toml"), "--out", str(cold / "debug"), "--no-progress", "--debug"]) == 0
    err = capsys.readouterr().err
    assert re.search(r"\.py:\d+: EquilibrationWarning: cold member 0: not in the steady state", err)  # Python's form
    assert len(err.splitlines()) == 2                                         # and its source line


def test_snapshot_of_a_result_and_of_a_frame(cold, tmp_path, capsys):
    out = cold / "out"
    if not (out / "cold_member0.gsd").exists():
        assert main(["run", str(cold / "cold.toml"), "--out", str(out), "--no-progress"]) == 0
    nc, traj = out / "cold_member0.nc", out / "cold_member0.gsd"
    final = State.load(str(nc), group="final_state")
    assert main(["snapshot", str(nc), "--out", str(tmp_path / "nc.png")]) == 0
    assert main(["snapshot", str(traj), "--frame", "0", "--out", str(tmp_path / "f0.png")]) == 0
    for name in ("nc.png", "f0.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    last, first = analysis.snapshot(traj), analysis.snapshot(traj, 0)
    assert np.array_equal(last.pos, final.pos) and np.array_equal(analysis.snapshot(nc).vel, final.vel)
    assert first.step == 0 and last.step == final.step == 100 and last.y_boundary == "lees-edwards"
    capsys.readouterr()
    for args, words in ((["snapshot", str(traj), "--frame", "9"], "has frames 0 to 4"),
                        (["snapshot", str(nc), "--frame", "0"], "is a result file"),
                        (["snapshot", str(tmp_path / "none.gsd")], "not a file")):
        assert main(args + ["--out", str(tmp_path / "bad.png")]) == 3
        assert words in capsys.readouterr().err
    assert main(["snapshot", str(nc), "--out", str(tmp_path / "bad.jpg")]) == 3
    assert sorted(os.listdir(tmp_path)) == ["f0.png", "nc.png"]


def test_snapshot_draws_the_slab_at_the_diameter_and_every_velocity(cold):
    snap = analysis.snapshot(cold / "out" / "cold_member0.nc")
    mask, z0, width = snap.slab(4.0)
    assert z0 == 10.0 and width == 4.0 and np.array_equal(mask, np.abs(snap.pos[:, 2] - 10.0) <= 2.0)
    with plt.style.context(figs.STYLE):
        figs.fig_snapshot(plt, snap, str(cold / "s.png"), slab=4.0)
        fig = plt.gcf()
        ax = fig.axes[0]
        circles = [c for c in ax.collections if isinstance(c, EllipseCollection)][0]
        np.testing.assert_array_equal(circles.get_offsets(), snap.pos[mask][:, :2])
        np.testing.assert_array_equal(circles.get_array(), snap.vel[mask, 0])
        top = np.abs(snap.vel[mask, 0]).max()
        assert (circles.norm.vmin, circles.norm.vmax) == (-top, top)     # no colour clipped
        assert ax.get_xlim() == (0.0, 20.0) and ax.get_ylim() == (0.0, 20.0) and ax.get_aspect() == 1.0
        plt.close("all")


def test_report_states_shared_run_times_once_and_draws_snapshots(tmp_path):
    paths = sweep.run_sweep(["table1:1", "table1:7"], tmp_path / "runs", progress=False, n=20, warmup_tau=3.0,
                            sample_tau=2.0)
    path = report.write_report(paths, tmp_path / "rep" / "report.md", title="t")
    text = open(path).read()
    head = text.splitlines()[:8]
    line = ("**Run times:** warm-up 3 tau_v and sampling 2 tau_v in every case (Table-1 defaults after "
            "section 4: 4 and 3 tau_v): comparable with the paper, with other statistics (the physics of each run "
            "is unchanged).")
    assert line in head and text.count("tau_v and sampling") == 1 and "run times differ" not in text
    assert "- table1:1: n = 20: not comparable with Table 1" in text        # a physical change stays per case
    for stem in ("table1_1", "table1_7"):
        assert f"](figures/snapshot_{stem}.png)" in text
        assert (tmp_path / "rep" / "figures" / f"snapshot_{stem}.png").is_file()


def test_warnings_of_dask_members_come_back_one_line_each(cold, capsys):
    """Two members on a Dask worker: each flagged member's warning reaches this terminal as
    one line naming its case and member."""
    out = cold / "dask"
    assert main(["run", str(cold / "cold.toml"), "--out", str(out), "--no-progress", "--ensembles", "2",
                 "--workers", "1"]) == 0
    lines = [ln for ln in capsys.readouterr().err.splitlines() if "warning" in ln]
    expected = set()
    for k in (0, 1):
        eq = SimulationResult.from_netcdf(str(out / f"cold_member{k}.nc")).summary()["equilibration"]
        if not eq["equilibrated"]:
            expected.add(f"ffs run: warning: cold member {k}: not in the steady state (|z| = {eq['max_abs_z']:.1f} "
                         f"in {eq['worst']}); lengthen the warm-up")
    assert expected and sorted(lines) == sorted(expected), lines
    assert (out / "cold_member1.gsd").is_file()
