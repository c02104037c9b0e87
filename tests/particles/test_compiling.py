"""The line that says numba is compiling: written when a kernel compiles, once, and
not when the kernel is already compiled."""
import io
import json

import pytest
from numba import njit
from numba.core import event

from ffs.particles.engine.compiling import COMPILING, NOTICE, CompileNotice


def _compile_twice(notice):
    event.register("numba:compile", notice)
    try:
        def plus_one(x):
            return x + 1
        kernel = njit(plus_one)
        values = [kernel(1), kernel(2), kernel(1.5)]    # compiles for int64, then for float64
    finally:
        event.unregister("numba:compile", notice)
    return values


def test_notice_says_compiling_once_for_kernels_of_its_package():
    out = io.StringIO()
    assert _compile_twice(CompileNotice(prefix=__name__, stream=out)) == [2, 3, 2.5]
    assert out.getvalue() == COMPILING + "\n"


def test_notice_ignores_other_packages():
    out = io.StringIO()
    _compile_twice(CompileNotice(prefix="ffs.particles", stream=out))
    assert out.getvalue() == ""


def test_engine_listens_and_the_lines_name_the_first_run():
    import ffs.particles.engine  # noqa: F401  (registers NOTICE)
    assert NOTICE.prefix == "ffs.particles"
    assert COMPILING == "compiling kernels (first run only)…"


def test_threaded_kernels_are_cached_under_names_of_their_own():
    # numba finds a cached kernel by its file name and its bytecode, not by its options: the
    # threaded pass of a source must not share the serial one's index file
    from numba.core.caching import NullCache

    from ffs.particles._kernels import kicks as _kicks
    from ffs.particles._kernels import parallel as _parallel
    from ffs.particles._kernels import serial as _serial
    from ffs.particles._kernels import stepper as _stepper
    pairs = [(getattr(_serial, name), getattr(_parallel, name))
             for name in ("box_pass", "scan_pairs", "kick_pass", "free_pass", "finish_pass")]
    pairs += [(_stepper._run_steps_serial, _stepper._run_steps_parallel),
              (_kicks._kick_steps_serial, _kicks._kick_steps_parallel)]
    names = set()
    for serial, threaded in pairs:
        assert not isinstance(threaded._cache, NullCache), threaded
        names |= {serial._cache._cache_file._index_name, threaded._cache._cache_file._index_name}
    assert len(names) == 2 * len(pairs)


def test_importing_the_engine_leaves_the_thread_count_to_the_environment():
    """A Dask worker sets NUMBA_NUM_THREADS after its imports (the nanny's ``env``); numba
    refuses, at its next compile, a count that changed once its threads run, so importing
    the engine must not start them, and a threaded run then uses the environment's count."""
    import subprocess
    import sys
    code = ("import os, numba, ffs.particles.engine.stepping\n"
            "from numba.np.ufunc import parallel\n"
            "assert not parallel._is_initialized, 'threads started at import'\n"
            "os.environ['NUMBA_NUM_THREADS'] = '1'\n"
            "numba.config.reload_config()\n"
            "ffs.particles.engine.stepping._threaded(2)\n"
            "print(numba.config.NUMBA_NUM_THREADS, numba.get_num_threads())\n")
    env = {k: v for k, v in __import__("os").environ.items() if k != "NUMBA_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1", "1"]


@pytest.mark.slow  # compiles every kernel into an empty cache: a minute or more
def test_ffs_compile_leaves_the_cache_a_fresh_run_uses(tmp_path):
    """``ffs compile`` into an empty NUMBA_CACHE_DIR, then a run in a fresh process with one and
    two threads: numba broadcasts no compile event of ffs.particles there."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    first = subprocess.run([sys.executable, "-m", "ffs.cli", "compile", "--json"], env=env, capture_output=True,
                           text=True, timeout=1800)
    assert first.returncode == 0, first.stderr
    assert json.loads(first.stdout)["compiled"] > 0
    code = ("import json\nfrom ffs.particles.run.cache import compile_kernels\n"
            "print(json.dumps(compile_kernels()))\n")
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout.splitlines()[-1])["compiled"] == 0


def _kernels():
    import sys

    from numba.core.dispatcher import Dispatcher
    return {id(v): v for name, m in list(sys.modules.items()) if name.startswith("ffs.particles") and m
            for v in vars(m).values() if isinstance(v, Dispatcher)}


def test_parallel_compile_units_load_from_a_warm_cache():
    """With the kernels of a run in the cache, the units of the parallel compile compile nothing
    but the two inlined helpers they compile on their own (the window build, the flight of a
    window)."""
    from ffs.particles.run import warm
    from ffs.particles.run.simulate import simulate

    simulate(warm._tiny_config(1), progress=False)
    seen = []

    class Seen(event.Listener):
        def on_start(self, ev):
            fn = ev.data["dispatcher"].py_func
            if fn.__module__.startswith("ffs.particles"):
                seen.append(fn.__qualname__)

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", Seen()):
        compiled, failed = warm._run_units([(name, 1) for name in warm.COST[False]])
    assert failed == []
    assert set(seen) <= {"make_build_window.<locals>.build_window", "_flight_window"}, seen


_SIGNATURES = """
import json, sys
from numba.core.dispatcher import Dispatcher
from ffs.particles.run import warm
from ffs.particles.run.simulate import simulate
if sys.argv[1] == "run":
    simulate(warm._tiny_config(1).replace(n=200), progress=False)
else:
    assert warm._run_units([(name, 1) for name in warm.COST[False]])[1] == []
out = {}
for name, m in list(sys.modules.items()):
    if name.startswith("ffs.particles") and m:
        for v in vars(m).values():
            if isinstance(v, Dispatcher) and hasattr(getattr(v, "_cache", None), "_cache_file"):
                keys = v._cache._cache_file._load_index()
                out[v.py_func.__module__ + "." + v.py_func.__qualname__] = sorted(str(k[0]) for k in keys)
print(json.dumps(out))
"""


@pytest.mark.slow  # compiles every kernel of a serial run twice, into two empty caches: minutes
def test_parallel_compile_units_give_the_types_a_run_uses(tmp_path):
    """The signatures a run compiles in-process (FFS_COMPILE_WORKERS=1) into an empty cache are
    those the units of the parallel compile leave in another empty cache (and the units add
    none but the two inlined helpers they compile on their own)."""
    import os
    import subprocess
    import sys
    got = {}
    for what in ("run", "units"):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / what), FFS_COMPILE_WORKERS="1")
        out = subprocess.run([sys.executable, "-c", _SIGNATURES, what], env=env, capture_output=True, text=True,
                             timeout=1800)
        assert out.returncode == 0, out.stderr
        got[what] = {k: set(v) for k, v in json.loads(out.stdout.splitlines()[-1]).items() if v}
    run, units = got["run"], got["units"]
    missing = {k: v - units.get(k, set()) for k, v in run.items() if v - units.get(k, set())}
    assert not missing, missing
    extra = {k for k, v in units.items() if v - run.get(k, set())}
    assert extra <= {"ffs.particles._kernels.flight._flight_window"}, extra


def test_parallel_compile_shares_units_by_cost():
    from ffs.particles.run import warm

    units = [(name, 1) for name in warm.COST[False] if name not in warm.LATE]
    groups = warm._share(units, 2)
    assert sorted(u for g in groups for u in g) == sorted(units)
    load = [sum(warm.COST[False][n] for n, _ in g) for g in groups]
    assert max(load) - min(load) <= max(warm.COST[False][n] for n, _ in units)
    assert warm._share(units, 1) == [sorted(units, key=lambda u: -warm.COST[False][u[0]])]


def test_a_warm_cache_starts_no_parallel_compile(monkeypatch):
    from ffs.particles.run import warm
    from ffs.particles.run.simulate import simulate

    simulate(warm._tiny_config(1), progress=False)
    assert warm._loop_cached(False)
    monkeypatch.setattr(warm, "compile_in_parallel", lambda *a, **k: pytest.fail("parallel compile on a warm cache"))
    assert warm.warm_if_cold(1) is None


@pytest.mark.slow  # compiles every kernel of a serial run into an empty cache: a minute or so
def test_a_cold_run_compiles_in_parallel_the_cache_a_fresh_run_uses(tmp_path):
    """A run into an empty NUMBA_CACHE_DIR compiles its kernels in two processes; a fresh process
    then runs with no compile event of ffs.particles."""
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), FFS_COMPILE_WORKERS="2")
    code = ("import json\nfrom numba.core import event\nfrom ffs.particles.run import warm\n"
            "from ffs.particles.run.simulate import simulate\n"
            "done = []\nwarm.compile_in_parallel, run = (lambda *a, **k: done.append(run(*a, **k)) or done[-1]), "
            "warm.compile_in_parallel\n"
            "count = warm._Count()\n"
            "with event.install_listener('numba:compile', count):\n"
            "    simulate(warm._tiny_config(1).replace(n=200), progress=False)\n"
            "print(json.dumps([done, count.compiled]))\n")
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=1800)
    assert first.returncode == 0, first.stderr
    done, _ = json.loads(first.stdout.splitlines()[-1])
    assert len(done) == 1 and done[0]["workers"] == 2 and done[0]["failed"] == [] and done[0]["compiled"] > 0
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout.splitlines()[-1]) == [[], 0]
