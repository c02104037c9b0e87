"""`ffs theory` end to end: the files it writes hold the numbers of the theory functions."""
import csv
import json

import numpy as np
import pytest

from ffs import theory
from ffs import __version__
from ffs.cli import main


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("theory")
    assert main(["theory", "--out", str(out)]) == 0
    return out


def test_tables_written_beside_printed_values(report):
    t1, t2, t3 = (theory.load_table(k) for k in ("table1", "table2", "table3"))
    phi = t1["phi"][:5]
    s2 = theory.streamwise_sources(t2["d"], phi, t2["tau_v"], t2["St_gamma"], t2["tau_Dxx"], t2["tau_Dyy"])
    s3 = theory.crossstream_sources(t3["d"], phi, t3["tau_v"], t3["St_gamma"], t3["tau_Dyy"], t3["T_xx"])
    for name, table, src, cols in (
            ("table2.csv", t2, s2, ("tau_Dyy_St_gamma_sq", "gamma_d_sq", "phi_gamma_d_sq_St_gamma_cubed")),
            ("table3.csv", t3, s3, ("gamma_d_sq", "phi_gamma_d_sq_St_gamma", "phi_sqrtTxx_tau_over_d_Txx"))):
        rows = _rows(report / name)
        assert len(rows) == 5
        for c in cols:
            printed = np.array([float(r[f"{c}_printed"]) for r in rows])
            recomputed = np.array([float(r[f"{c}_recomputed"]) for r in rows])
            rel = np.array([float(r[f"{c}_rel_diff"]) for r in rows])
            np.testing.assert_array_equal(printed, table[c])
            np.testing.assert_allclose(recomputed, src[c], rtol=1e-15)
            np.testing.assert_allclose(rel, src[c] / table[c] - 1, rtol=1e-12, atol=1e-15)
        # only run 3's (gamma d)^2 and the column built on it miss the printed rounding (docs/theory.md)
        flags = {(int(r["run"]), c) for r in rows for c in cols if r[f"{c}_within_rounding"] != "True"}
        assert flags == {(3, "gamma_d_sq"), (3, cols[1] if name == "table3.csv" else cols[2])}, flags


def test_section5_and_radial_pdf_files(report):
    rows = _rows(report / "section5.csv")
    t3 = theory.load_table("table3")
    eps = np.array([float(r["eps"]) for r in rows])
    n = theory.number_density(theory.load_table("table1")["phi"][:5], t3["d"])
    np.testing.assert_allclose(eps, theory.collision_parameter(t3["tau_v"], n, t3["d"], t3["T_xx"]), rtol=1e-13)
    np.testing.assert_allclose([float(r["radial_mean_square"]) for r in rows],
                               theory.radial_mean_square(t3["T_xx"], eps), rtol=1e-13)
    pdf = _rows(report / "radial_pdf.csv")
    x = np.array([float(r["x"]) for r in pdf])
    meta = json.loads((report / "metadata.json").read_text())
    for e in meta["inputs"]["figure_eps"]:
        f = np.array([float(r[f"f_eps_{e:.6g}"]) for r in pdf])
        np.testing.assert_allclose(f, theory.radial_pdf(x, 1.0, e), rtol=1e-14)
        g = np.array([float(r[f"gauss_eps_{e:.6g}"]) for r in pdf])
        np.testing.assert_allclose(g, theory.radial_gaussian_pdf(x, theory.radial_mean_square(1.0, e)), rtol=1e-14)
    assert meta["ffs_version"] == __version__
    assert set(meta["files"]) >= {"table2.csv", "table3.csv", "section5.csv", "radial_pdf.csv", "radial_pdf.png",
                                  "report.md", "metadata.json"}
    assert (report / "radial_pdf.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "outside rounding" in (report / "report.md").read_text()
