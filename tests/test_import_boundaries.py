"""The layers of docs/architecture.md, read from the import statements with ast.

Every import counts, those inside functions too: an import placed in a function to dodge
a cycle is a cycle all the same.
"""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The folders at the root and the module each is (pyproject's package-dir).
FOLDERS = {"theory": "ffs.theory", "flow": "ffs.flow", "kinetic": "ffs.kinetic", "particles": "ffs.particles",
           "ffs": "ffs"}
PACKAGES = ("ffs.theory", "ffs.flow", "ffs.kinetic", "ffs.particles")
#: what each package may not import (the application, ``ffs`` and its modules, sits on top)
FORBIDDEN = {
    "ffs.theory": {"ffs.flow", "ffs.kinetic", "ffs.particles", "ffs.app", "numba", "skfem", "xarray", "dask",
                   "distributed"},
    "ffs.flow": {"ffs.kinetic", "ffs.particles", "ffs.app", "numba", "skfem", "dask", "distributed"},
    "ffs.kinetic": {"ffs.particles", "ffs.app", "numba", "dask", "distributed"},
    "ffs.particles": {"ffs.kinetic", "ffs.app", "skfem", "dask", "distributed"},
}
#: the layers inside ffs.particles: what each folder may not import
LAYERS = {
    "ffs.particles._kernels": ("ffs",),        # numba kernels: nothing of ffs but each other
    "ffs.particles._files": ("ffs.particles.engine", "ffs.particles.run", "ffs.particles._kernels"),
    "ffs.particles.engine": ("ffs.particles.run",),
}


def _module_name(path):
    rel = path.relative_to(ROOT).with_suffix("")
    parts = (FOLDERS[rel.parts[0]],) + rel.parts[1:]
    parts = parts[:-1] if rel.name == "__init__" else parts
    return ".".join(parts)


MODULES = {_module_name(p): p for folder in FOLDERS for p in sorted((ROOT / folder).rglob("*.py"))}


def _package_of(module):
    """ffs.theory / ffs.kinetic / ffs.particles, or ffs.app for the application modules."""
    for pkg in PACKAGES:
        if module == pkg or module.startswith(pkg + "."):
            return pkg
    return "ffs.app" if module.startswith("ffs") else module.split(".")[0]


def _imports(path, module):
    """(imported module, imported names) of every import statement in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base[:len(base) - node.level + (1 if is_pkg else 0)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            names = tuple(a.name for a in node.names)
            subs = [n for n in names if f"{target}.{n}" in MODULES]
            if subs:
                yield from ((f"{target}.{n}", ()) for n in subs)
                rest = tuple(n for n in names if n not in subs)
                if rest:
                    yield target, rest
            else:
                yield target, names


def _graph():
    return {m: {t for t, _ in _imports(p, m) if t in MODULES and t != m} for m, p in MODULES.items()}


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_every_folder_is_seen():
    """The rules below read every module of every layer (none vacuously)."""
    for prefix in PACKAGES + tuple(LAYERS) + ("ffs.batch",):
        assert sum(m == prefix or m.startswith(prefix + ".") for m in MODULES) >= 2, prefix


def test_no_import_cycles():
    assert _cycles(_graph()) == []


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_particles_layers_import_nothing_above_them(layer):
    """_kernels import nothing of ffs, _files nothing of the engine or run layer, the engine no run."""
    bad = set()
    for m, p in MODULES.items():
        if not m.startswith(layer + "."):
            continue
        for target, _ in _imports(p, m):
            if target.startswith(layer + ".") or target == layer:
                continue
            if any(target == f or target.startswith(f + ".") for f in LAYERS[layer]):
                bad.add((m, target))
    assert not bad, f"imports from above the layer: {sorted(bad)}"


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_package_imports_respect_boundaries(package):
    bad = set()
    for m, p in MODULES.items():
        if _package_of(m) != package:
            continue
        for target, _ in _imports(p, m):
            if any(target == f or target.startswith(f + ".") or _package_of(target) == f
                   for f in FORBIDDEN[package]):
                bad.add((m, target))
    assert not bad, f"forbidden imports: {sorted(bad)}"


def _private(target, names):
    """Whether an import reaches a ``_private`` module or name (dunders are public)."""
    parts = target.split(".") + list(names)
    return any(s.startswith("_") and not (s.startswith("__") and s.endswith("__")) for s in parts)


def _outside_files():
    yield from (ROOT / "docs" / "examples").glob("*.py")
    yield from (ROOT / "benchmarks").glob("*.py")


def test_no_private_imports_across_packages():
    """A module may use the _private modules and names of its own package only; examples
    and benchmarks use the public API alone."""
    bad = set()
    for m, p in MODULES.items():
        for target, names in _imports(p, m):
            if target.startswith("ffs") and _package_of(target) != _package_of(m) and _private(target, names):
                bad.add((m, target, names))
    for p in _outside_files():
        for target, names in _imports(p, p.stem):
            if target.startswith("ffs") and _private(target, names):
                bad.add((p.relative_to(ROOT).as_posix(), target, names))
    assert not bad, f"private imports across packages: {sorted(bad)}"


def test_a_private_import_is_seen():
    assert _private("ffs.particles._kernels.kicks", ("scheme_constants",))
    assert _private("ffs.particles.engine", ("_check",))
    assert not _private("ffs", ("__version__",))


def test_nothing_reads_shared():
    """The product must never read ../shared at run or test time."""
    dirs = tuple(ROOT / f for f in FOLDERS) + (ROOT / "tests", ROOT / "benchmarks", ROOT / "docs" / "examples")
    hits = [p.relative_to(ROOT).as_posix() for d in dirs for p in d.rglob("*.py")
            if "shared/" in p.read_text() and p.name != "test_import_boundaries.py"]
    assert not hits, hits
