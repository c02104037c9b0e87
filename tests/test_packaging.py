"""The distribution: the package-dir mapping, the wheel and what it installs, decoy folders.

The root folders theory/, flow/, kinetic/, particles/ and ffs/ are mapped into the one import name
ffs by pyproject's package-dir; the wheel must hold every package and its data, install as
``ffs-suspensions`` and run its command line; a folder named like a layer in the working directory
must change nothing.
"""
import importlib
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import tomllib
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
SETUPTOOLS = PYPROJECT["tool"]["setuptools"]
PACKAGE_DATA = ["ffs/data/ffs.mplstyle", "ffs/particles/data/default.toml", "ffs/theory/data/table1_runs.csv",
                "ffs/theory/data/table2_streamwise_sources.csv", "ffs/theory/data/table3_crossstream_sources.csv",
                "ffs/theory/data/table4_centre_temperature.csv"]
LAYERS = ("theory", "flow", "kinetic", "particles")


def _source_packages():
    """Every package (a folder with __init__.py) under the mapped folders, by its ffs.* name."""
    out = set()
    for name, folder in SETUPTOOLS["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base)
            sub = ".".join((name, *rel.parts)) if rel.parts else name
            # a mapped folder below another mapping belongs to that one (ffs.theory is theory/, not ffs/theory/)
            if not any(sub.startswith(other + ".") or sub == other
                       for other in SETUPTOOLS["package-dir"] if len(other) > len(name)):
                out.add(sub)
    return out


def test_every_package_is_listed_and_mapped():
    assert PYPROJECT["project"]["name"] == "ffs-suspensions"
    assert set(SETUPTOOLS["packages"]) == _source_packages()
    assert {f"ffs.{layer}": layer for layer in LAYERS} | {"ffs": "ffs"} == SETUPTOOLS["package-dir"]


def test_the_installed_names_are_the_root_folders():
    """In this (editable) install, ffs.theory is theory/ and so on."""
    import ffs

    if pathlib.Path(ffs.__file__).resolve().parent != ROOT / "ffs":
        pytest.skip("ffs is installed from elsewhere, not this checkout in editable mode")
    for layer in LAYERS:
        mod = importlib.import_module(f"ffs.{layer}")
        assert pathlib.Path(mod.__file__).resolve().parent == ROOT / layer


def _decoys(where):
    """Folders named like the layers that raise on import, and a script that uses the layers."""
    for layer in LAYERS:
        (where / layer).mkdir()
        (where / layer / "__init__.py").write_text(f"raise ImportError('decoy {layer} imported')\n")
    script = where / "use_layers.py"
    script.write_text(textwrap.dedent("""\
        import sys
        import ffs
        from ffs import flow, kinetic, particles, theory
        from ffs.particles import engine
        assert "theory" not in sys.modules and "particles" not in sys.modules
        for m in (flow, kinetic, particles, theory, engine):
            assert "decoy" not in (m.__doc__ or ""), m
        print(ffs.__file__, float(theory.temperature(2.0, [[0.5]])[0, 0]))
        """))
    return script


def _run(args, cwd, **kw):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONSAFEPATH")}
    r = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300, **kw)
    assert r.returncode == 0, (args, r.stdout[-2000:], r.stderr[-4000:])
    return r.stdout


def test_decoy_folders_in_the_working_directory_change_nothing(tmp_path):
    script = _decoys(tmp_path)
    # `python script.py` puts the script's folder first on sys.path, `python -c` the working directory
    assert _run([sys.executable, script.name], tmp_path).split()[-1] == "1.0"
    _run([sys.executable, "-c", "from ffs import theory, particles, kinetic, flow"], tmp_path)
    out = _run([sys.executable, "-m", "ffs.cli", "--version"], tmp_path)
    assert out.startswith("ffs ")


def _copy_source(dest):
    """The files a clean checkout has (no virtual environments, builds or results)."""
    skip = shutil.ignore_patterns(".git", ".venv*", "build", "dist", "*.egg-info", "__pycache__", "results",
                                  "_build", "auto_examples", "generated", ".pytest_cache", ".hypothesis",
                                  "*.nbi", "*.nbc", "figures")
    shutil.copytree(ROOT, dest, ignore=skip)


def test_wheel_installs_and_runs(tmp_path):
    pytest.importorskip("build")
    src, dist, venv, work = tmp_path / "src", tmp_path / "dist", tmp_path / "venv", tmp_path / "work"
    _copy_source(src)
    # the sdist, then the wheel from the sdist; no isolation: no downloads (setuptools from the test extra)
    _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(dist), str(src)], tmp_path)
    sdist, = dist.glob("ffs_suspensions-*.tar.gz")
    wheel, = dist.glob("ffs_suspensions-*-py3-none-any.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert set(PACKAGE_DATA) <= set(names)
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert {p.replace(".", "/") + "/__init__.py" for p in SETUPTOOLS["packages"]} <= set(names)
    assert not any(n.startswith(("theory/", "particles/", "tests/")) for n in names)

    # a fresh environment; the dependencies from this one (a .pth line), the wheel alone installed
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], tmp_path)
    py = venv / "bin" / "python"
    purelib = _run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path).strip()
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (pathlib.Path(purelib) / "_test_dependencies.pth").write_text("\n".join(sorted(deps)) + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", "-q", str(wheel)],
         tmp_path)

    work.mkdir()
    script = _decoys(work)
    ffs_cli = venv / "bin" / "ffs"
    version = _run([str(ffs_cli), "--version"], work).strip()
    assert version == f"ffs {importlib.import_module('ffs').__version__}"
    report = _run([str(ffs_cli), "theory"], work)
    assert "Table 2" in report and "Table 3" in report
    where = _run([str(py), script.name], work).split()[0]
    assert pathlib.Path(where).resolve().is_relative_to(venv.resolve())
    _run([str(py), "-c", textwrap.dedent("""\
        from importlib.metadata import distribution
        from importlib.resources import files
        import ffs
        from ffs import particles, theory
        assert distribution("ffs-suspensions").version == ffs.__version__
        assert (files("ffs") / "data" / "ffs.mplstyle").is_file()
        assert theory.load_table("table1_runs") is not None
        cfg = particles.SimulationConfig.from_toml(particles.default_config_path())
        assert cfg.n_particles > 0
        """)], work)
