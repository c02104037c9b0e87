"""Case names and overrides behind ``ffs run/sweep --set``, and the report's flags (no runs)."""
import pytest

from ffs import cases, report
from ffs.cli import build_parser


def test_default_is_run_13_of_table1():
    assert cases.case_config("default") == cases.case_config("table1:13")
    assert cases.case_stem("default") == "table1_13" and cases.expand_cases(["default"]) == ["table1:13"]


def test_one_override_rule_for_cases_and_files(tmp_path):
    """warmup_tau / sample_tau are in units of tau_v for a Table-1 case and a TOML file alike;
    SimulationConfig fields pass through; a bad value names its key."""
    c13 = cases.case_config("table1:13", warmup_tau=2, n=500)
    assert c13.warmup == 2 * 1018.5 and c13.n_particles == 500
    path = tmp_path / "c.toml"
    path.write_text(cases.case_config("table1:13").to_toml())
    f = cases.case_config(str(path), warmup_tau=2, sample_tau=0.5)
    assert (f.warmup, f.sample) == (2 * 1018.5, 0.5 * 1018.5)
    assert cases.apply_overrides(f, sample=10.0).sample == 10.0
    with pytest.raises(ValueError, match="warmup_tau must be a number"):
        cases.apply_overrides(f, warmup_tau="two")
    for command in ("run default", "sweep table1:1", "reproduce --quick"):   # --set wherever runs happen
        args = build_parser().parse_args(command.split() + ["--set", "n=10"])
        assert args.set == ["n=10"]


def test_modified_fields_name_the_change():
    cfg = cases.case_config("table1:13", n=500)
    assert cases.modified_fields("table1:13", cfg) == [("n_particles", 500, 8000, True)]
    timing = cases.modified_fields("table1:13", cases.case_config("table1:13", warmup_tau=1.0))
    assert timing == [("warmup", 1018.5, 4 * 1018.5, False)]
    assert cases.modified_fields("table1:13", cases.case_config("table1:13")) == []
    lines = report._flag_lines({"table1:13": cases.modified_fields("table1:13", cfg)}, {})
    assert lines == "- table1:13: n = 500: not comparable with Table 1\n"


def test_explanations_only_where_sign_and_size_fit():
    """The excess of <v_r^2> is explained only when every run exceeds the homogeneous box's +12 %
    agreement: not under -13 %, not under +5 %."""
    assert report._excess_note([-0.13]) == ""
    assert report._excess_note([0.05, 0.30]) == ""
    assert "excess in the channel" in report._excess_note([0.20, 0.35])


def test_unequilibrated_runs_are_marked():
    bad = {"table1:13": [(13, 22.8, "core_moment_xx")]}
    line = report._flag_lines({}, bad)
    assert line.startswith("- table1:13: not equilibrated (seed 13 (|z| = 23, core_moment_xx))")
    assert report._equilibrated_cell("table1:13", bad).startswith("**no**") and report._equilibrated_cell("x", bad) == "yes"
