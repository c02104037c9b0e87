"""The README's Python quick start runs as printed, and its three numbers agree."""
import pathlib
import re

import matplotlib
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def quickstart():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"<!-- quickstart -->\s*```python\n(.*?)```\s*<!-- /quickstart -->", text, re.S)
    assert block, "README.md has no quick-start block between <!-- quickstart --> markers"
    return block.group(1)


def test_readme_quickstart(tmp_path, monkeypatch, capsys):
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__main__"}
    try:
        exec(compile(quickstart(), "README.md", "exec"), ns)
    finally:
        plt.close("all")
    assert "core T_yy:" in capsys.readouterr().out
    assert (tmp_path / "moment_xx.png").stat().st_size > 10_000
    s = ns["res"].summary()
    T = ns["T"]
    assert T[1, 1] == pytest.approx(ns["cfg"].tau_v * 0.2)                 # T_yy = tau_v D_yy
    assert abs(s["core_moments"]["yy"] - T[1, 1]) < 4 * s["core_moments_sem"]["yy"]
    core = ns["kin"].moment_yy.sel(y=slice(0.4 * ns["cfg"].ly, 0.6 * ns["cfg"].ly))
    assert float(core.mean()) == pytest.approx(T[1, 1], rel=1e-3)
