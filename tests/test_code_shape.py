"""Sizes that keep the code readable (docs/architecture.md): functions outside the numba
kernels have bodies of at most 60 lines, kernels at most 120 lines and 16 parameters,
modules at most 600 lines. Docstrings do not count. ``python tests/test_code_shape.py``
lists what is over."""
import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
DIRS = ("theory", "flow", "kinetic", "particles", "ffs", "benchmarks", "docs/examples")
FUNCTION_LINES, KERNEL_LINES, KERNEL_PARAMS, MODULE_LINES = 60, 120, 16, 600
JIT_WORDS = ("njit", "jit", "no_refcount", "kernel")


def _files():
    for d in DIRS:
        yield from sorted((ROOT / d).rglob("*.py"))


def _call_name(node):
    while isinstance(node, ast.Call):
        node = node.func
    if isinstance(node, ast.Attribute):
        return node.attr
    return node.id if isinstance(node, ast.Name) else ""


def _kernels(tree):
    """Names of the functions compiled by numba: decorated, or handed to a jit call."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and any(
                any(w in _call_name(d) for w in JIT_WORDS) for d in node.decorator_list):
            names.add(node.name)
        if isinstance(node, ast.Call) and any(w in _call_name(node) for w in JIT_WORDS):
            names.update(a.id for a in node.args if isinstance(a, ast.Name))
    return names


def _body_lines(fn):
    body = fn.body
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    return 0 if not body else fn.end_lineno - body[0].lineno + 1


def offenders():
    out = []
    for path in _files():
        text = path.read_text()
        rel = path.relative_to(ROOT).as_posix()
        if text.count("\n") > MODULE_LINES:
            out.append(f"{rel}: module of {text.count(chr(10))} lines")
        tree = ast.parse(text)
        kernels = _kernels(tree)
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef):
                continue
            n = _body_lines(fn)
            if fn.name in kernels:
                nargs = len(fn.args.args) + len(fn.args.kwonlyargs)
                if n > KERNEL_LINES or nargs > KERNEL_PARAMS:
                    out.append(f"{rel}:{fn.lineno} kernel {fn.name}: {n} lines, {nargs} parameters")
            elif n > FUNCTION_LINES:
                out.append(f"{rel}:{fn.lineno} {fn.name}: {n} lines")
    return out


def test_the_checker_sees_kernels():
    tree = ast.parse("@njit(cache=True)\ndef a(x):\n    return x\ndef b_src(y):\n    return y\n"
                     "b = no_refcount(b_src, parallel=True)\ndef c(z):\n    return z\n")
    assert _kernels(tree) == {"a", "b_src"}


def test_functions_kernels_and_modules_are_within_their_sizes():
    assert offenders() == []


if __name__ == "__main__":
    print("\n".join(offenders()) or "all within the limits")
