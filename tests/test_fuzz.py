"""Generated input: every case is accepted, or refused with an error that names the field or the file.

Built with hypothesis: TOML configurations (generated and mutated), keyword configurations,
CSV and netCDF profiles, and result files with bytes flipped or cut off. A refused case must
raise ConfigError (or, for a file, a ValueError) whose message names ``[section] key`` or the
file; anything else (another exception type, a traceback from deep inside) fails. An accepted
configuration must write itself back to an equal one (``to_toml``); an accepted damaged
result must hold the same numbers as the intact one (the damage fell where nothing is read).
The small configurations of ``test_tiny_configurations_run`` are also run by the engine.

The default run takes about 30 s (25 s of CPU); ``-m slow`` runs the same tests with 10 times more cases.
The round-trip tests use the hypothesis profile "ffs-fuzz": 150 configurations through TOML
(``test_accepted_configurations_round_trip_through_toml``) and 6 runs through their files
(``test_tiny_results_round_trip_through_their_files``, about 0.5-1 s a case, most of it reading
the file) by default, derandomized; ``FFS_FUZZ_EXAMPLES=1500`` gives 1500 and 150, random.
"""
import json
import math
import os
import re
import string

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from ffs import particles
from ffs.particles import ConfigError, SimulationConfig, SimulationResult
from ffs.batch import tasks as runner
from ffs.particles.errors import SECTIONS
from ffs.flow.tensor import KEYS as D_KEYS

SCALES = [1, pytest.param(10, marks=pytest.mark.slow)]
NAMED = re.compile(r"^\[(box|particles|fluid|run|output)\]( \w+)?: ")
FIELDS = [k for keys in SECTIONS.values() for k in keys]
LY = 12.0
VALID = SimulationConfig(lx=15.0, ly=LY, lz=15.0, n=20, diameter=1.0, tau_v=2.0, shear_rate=0.1,
                         D={"xx": 0.2, "yy": 0.1, "zz": 0.1}, dt=0.2, warmup=1.0, sample=2.0, bins=6)


def fuzz_settings(n, scale):
    return settings(max_examples=n * scale, deadline=None, derandomize=scale == 1,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# The round-trip tests: derandomized by default; FFS_FUZZ_EXAMPLES cases (random) where it is set.
EXAMPLES = int(os.environ.get("FFS_FUZZ_EXAMPLES", "0") or 0)
settings.register_profile("ffs-fuzz", deadline=None, derandomize=not EXAMPLES, print_blob=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                                 HealthCheck.filter_too_much])


def round_trip_settings(n, share=1):
    """n cases, or ``share`` of FFS_FUZZ_EXAMPLES where it is set."""
    return settings(settings.get_profile("ffs-fuzz"), max_examples=max(n, int(EXAMPLES * share)) if EXAMPLES else n)


# ---------------------------------------------------------------- values
finite = st.floats(allow_nan=False, allow_infinity=False)
extreme = st.sampled_from([0.0, -0.0, 5e-324, 1e-308, 1e-200, 1e-120, 1e-12, 1e12, 1e100, 1e200, 1e308,
                           math.inf, -math.inf, math.nan, -1.0, 0.3, 2.0, 2 ** 63 - 1, 2 ** 31, -1, 2 * 10 ** 9])
scalar = st.one_of(finite, extreme, st.integers(-2 ** 63, 2 ** 63 - 1), st.booleans(),
                   st.sampled_from(["walls", "periodic", "lees-edwards", "exact", "euler", "couette", "", "x"]))
tensor = st.dictionaries(st.sampled_from(["xx", "yy", "zz", "xy", "xz", "yz", "qq"]), st.one_of(finite, extreme),
                         max_size=6)
value = st.one_of(scalar, tensor, st.lists(scalar, max_size=3))


def config_changes():
    """Some fields of VALID changed, some removed (None), now and then an unknown one."""
    keys = st.sampled_from(FIELDS + ["unknown_key"])
    return st.dictionaries(keys, st.one_of(value, st.none()), max_size=4)


def assert_named(err, *names):
    """A refused case names a ``[section] key`` or one of ``names`` (a file, a text)."""
    msg = str(err)
    assert NAMED.match(msg) or any(n in msg for n in names), msg


def check_config(build, *names):
    """build() gives a configuration that writes itself back, or raises a named ConfigError."""
    try:
        cfg = build()
    except ConfigError as err:
        assert_named(err, *names)
        return None
    assert SimulationConfig.from_toml_text(cfg.to_toml()) == cfg
    return cfg


# ---------------------------------------------------------------- TOML writer for generated tables
def toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"


def to_toml(fields):
    sections = {}
    for k, v in fields.items():
        sections.setdefault(next((s for s, keys in SECTIONS.items() if k in keys), "extra"), {})[k] = v
    return "".join(f"[{s}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in t.items()) for s, t in sections.items())


def changed_fields(changes):
    fields = {k: v for k, v in VALID.to_dict().items() if v is not None}
    for k, v in changes.items():
        if v is None:
            fields.pop(k, None)
        else:
            fields[k] = v
    return fields


# ---------------------------------------------------------------- configurations
@pytest.mark.parametrize("scale", SCALES)
def test_generated_toml_configurations(scale):
    @fuzz_settings(150, scale)
    @given(config_changes())
    def case(changes):
        check_config(lambda: SimulationConfig.from_toml_text(to_toml(changed_fields(changes))),
                     "[extra]", "configuration text")
    case()


@pytest.mark.parametrize("scale", SCALES)
def test_mutated_toml_text(scale):
    text = VALID.to_toml().encode()

    @fuzz_settings(150, scale)
    @given(st.lists(st.tuples(st.integers(0, len(text)), st.integers(0, 3), st.binary(max_size=4)), min_size=1,
                    max_size=4))
    def case(edits):
        b = bytearray(text)
        for pos, cut, new in edits:
            b[pos:pos + cut] = new
        s = bytes(b).decode("utf-8", "replace")
        check_config(lambda: SimulationConfig.from_toml_text(s), "configuration text", "unknown section")
    case()


@pytest.mark.parametrize("scale", SCALES)
def test_generated_keyword_configurations(scale):
    @fuzz_settings(200, scale)
    @given(config_changes())
    def case(changes):
        check_config(lambda: SimulationConfig(**changed_fields(changes)), "unknown_key: unknown field")
    case()


@pytest.mark.parametrize("scale", SCALES)
def test_tiny_configurations_run(scale):
    @fuzz_settings(8, scale)
    @given(st.fixed_dictionaries({
        "y_boundary": st.sampled_from(["walls", "periodic", "lees-edwards"]), "n": st.integers(1, 4),
        "diameter": st.floats(0.5, 2.0), "lx": st.floats(2.1, 3.2), "ly": st.floats(2.1, 4.0),
        "tau_v": st.floats(0.05, 50.0), "dt": st.floats(0.01, 1.0), "shear_rate": st.floats(-1.0, 1.0),
        "restitution": st.floats(0.5, 1.0), "scheme": st.sampled_from(["exact", "euler"]),
        "D": st.fixed_dictionaries({"xx": st.floats(0.0, 1.0), "yy": st.floats(0.0, 1.0), "zz": st.floats(0.0, 1.0)}),
        "seed": st.integers(0, 2 ** 63 - 1)}))
    def case(kw):
        d = kw["diameter"]
        kw["lx"] *= d                  # box lengths of 2.1 to 4 diameters: within the 64 cells the
        kw["ly"] *= d                  # engine always grants (sparser boxes: the engine's cell cap)
        if kw["y_boundary"] == "periodic":
            kw["shear_rate"] = 0.0
        # speeds are random: a step that may carry a sphere half a period is the engine's to
        # refuse (EngineError), not the configuration's; dt keeps 6 standard deviations inside
        speed = abs(kw["shear_rate"]) * kw["ly"] / 2 + 6.0 * math.sqrt(kw["tau_v"] * max(kw["D"].values()))
        period = kw["lx"] if kw["y_boundary"] == "walls" else min(kw["lx"], kw["ly"])
        kw["dt"] = min(kw["dt"], kw["dt"] * (0.5 * period - d) / max(speed, 1e-300))
        cfg = check_config(lambda: SimulationConfig(**kw, lz=kw["lx"], warmup=0.0, sample=10 * kw["dt"], bins=4))
        if cfg is not None:
            s = particles.simulate(cfg, progress=False).summary()
            assert s["particle_steps"] == cfg.n_particles * cfg.sample_steps
            assert s["min_gap_over_d"] is None or s["min_gap_over_d"] >= 1.0 - 1e-9
    case()


# ---------------------------------------------------------------- profiles
COLUMNS = ["y", "U", "D_xx", "D_yy", "D_zz", "D_xy", "D_xz", "D_yz", "junk", ""]
cell = st.one_of(finite.map(repr), extreme.map(repr), st.sampled_from(["", "nan", "x", "1e999", " 1 "]))


@pytest.mark.parametrize("scale", SCALES)
def test_generated_csv_profiles(scale, tmp_path_factory):
    folder = tmp_path_factory.mktemp("csv")

    @fuzz_settings(120, scale)
    @given(st.lists(st.sampled_from(COLUMNS), min_size=1, max_size=9), st.integers(0, 6), st.data())
    def case(header, nrows, data):
        rows = [[data.draw(cell) for _ in header] for _ in range(nrows)]
        if data.draw(st.booleans()):    # now and then a plausible, ordered y column
            for i, r in enumerate(rows):
                if "y" in header:
                    r[header.index("y")] = repr(LY * i / max(nrows - 1, 1))
        path = folder / "p.csv"
        path.write_text(",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows))
        check_config(lambda: VALID.replace(shear_rate=0.0, D=None, profile=str(path)), "p.csv")
    case()


@pytest.mark.parametrize("scale", SCALES)
def test_generated_and_damaged_netcdf_profiles(scale, tmp_path_factory):
    import xarray as xr

    folder = tmp_path_factory.mktemp("nc")
    y = np.linspace(0.0, LY, 6)
    good = xr.Dataset({c: ("y", np.full(6, 0.1)) for c in ("U", "D_xx", "D_yy", "D_zz", "D_xy")}, coords={"y": y})
    good.to_netcdf(folder / "good.nc", engine="h5netcdf")
    clean = (folder / "good.nc").read_bytes()

    @fuzz_settings(25, scale)
    @given(st.lists(st.tuples(st.integers(0, len(clean) - 1), st.integers(0, 255)), max_size=6),
           st.integers(0, len(clean)), st.dictionaries(st.sampled_from(COLUMNS[:6]), st.one_of(finite, extreme),
                                                       max_size=2))
    def case(flips, cut, values):
        if values:   # a well-formed file with changed values
            ds = good.copy(deep=True)
            for c, v in values.items():
                if c != "y":
                    ds[c][:] = v
            ds.to_netcdf(folder / "p.nc", engine="h5netcdf")
        else:        # the good file with bytes flipped, then cut off
            b = bytearray(clean)
            for pos, byte in flips:
                b[pos] = byte
            (folder / "p.nc").write_bytes(bytes(b[:cut]))
        check_config(lambda: VALID.replace(shear_rate=0.0, D=None, profile=str(folder / "p.nc")), "p.nc")
    case()


# ---------------------------------------------------------------- result files
@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("result") / "r.nc"
    runner.run_tasks([runner.Task(VALID, path)], progress=False)
    return path, SimulationResult.from_netcdf(path)


@pytest.mark.parametrize("scale", SCALES)
def test_result_files_with_bytes_flipped_or_cut(scale, result_file, tmp_path_factory):
    path, intact = result_file
    clean = path.read_bytes()
    folder = tmp_path_factory.mktemp("damaged")

    @fuzz_settings(20, scale)
    @given(st.lists(st.tuples(st.integers(0, len(clean) - 1), st.integers(0, 255)), min_size=1, max_size=8),
           st.one_of(st.none(), st.integers(0, len(clean) - 1)), st.booleans())
    def case(flips, cut, block):
        b = bytearray(clean)
        for pos, byte in flips:
            if block:
                b[pos:pos + 256] = bytes([byte]) * len(b[pos:pos + 256])
            else:
                b[pos] = byte
        damaged = folder / "r.nc"
        damaged.write_bytes(bytes(b if cut is None else b[:cut]))
        finished = runner.is_finished(runner.Task(VALID, damaged))
        try:
            back = SimulationResult.from_netcdf(damaged)
        except ValueError as err:
            assert "r.nc" in str(err), str(err)
            assert not finished
            return
        assert finished
        assert back.summary() == intact.summary() and back.config == intact.config
        assert back.profiles.equals(intact.profiles) and back.histograms.equals(intact.histograms)
        np.testing.assert_array_equal(back.final_state.pos, intact.final_state.pos)
    case()
    assert not any(n.endswith(".tmp") for n in os.listdir(folder))


# ---------------------------------------------------------------- round trips
INT_TYPES = [int, np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64]


def integers(lo, hi):
    """Integers in [lo, hi] as int or as a NumPy integer of a type that holds them."""
    def typed(t, x):
        info = np.iinfo(t) if t is not int else None
        return t(x) if info is None or info.min <= x <= info.max else x
    return st.builds(typed, st.sampled_from(INT_TYPES), st.integers(lo, hi))


def reals(lo, hi):
    """Floats in [lo, hi] as float, np.float64, np.float32 or an int where one lies there."""
    x = st.floats(lo, hi, allow_subnormal=False)
    return st.one_of(x, x.map(np.float64), x.map(np.float32).filter(lambda v: lo <= float(v) <= hi),
                     st.integers(math.ceil(lo), math.floor(hi)) if math.ceil(lo) <= math.floor(hi) else x)


flags = st.one_of(st.booleans(), st.booleans().map(np.bool_))
components = st.dictionaries(st.sampled_from(list(D_KEYS)), reals(-0.05, 0.5), max_size=6)
# file names: any text a file name may be on Linux, now and then bytes that are not UTF-8
names = st.one_of(st.text(st.characters(exclude_characters="/\0"), min_size=1, max_size=12),
                  st.text(string.ascii_letters, min_size=1, max_size=4).map(lambda t: t + "\udcff"))
FIELD_VALUES = {
    "lx": reals(2.5, 80.0), "ly": reals(2.5, 80.0), "lz": reals(2.5, 80.0),
    "y_boundary": st.sampled_from(["walls", "periodic", "lees-edwards"]),
    "n": integers(1, 40), "volume_fraction": reals(1e-4, 0.05), "diameter": reals(0.05, 1.0),
    "collisions": flags, "restitution": reals(0.0, 1.0), "wall_restitution": reals(0.0, 1.0),
    "tau_v": reals(1e-6, 1e9), "shear_rate": reals(-5.0, 5.0), "D": components, "turbulence": flags,
    "D_scale": st.dictionaries(st.sampled_from(list(D_KEYS)), reals(0.0, 3.0), max_size=6),
    "dt": reals(1e-3, 1.0), "warmup": reals(0.0, 50.0), "sample": reals(0.01, 50.0),
    "seed": integers(0, 2 ** 63 - 1), "scheme": st.sampled_from(["exact", "euler"]), "threads": integers(1, 64),
    "sample_every": integers(1, 1000), "bins": integers(1, 500), "core_bins": integers(2, 500),
    "hist_bins": integers(2, 500), "hist_width": reals(0.1, 50.0),
    "checkpoint_every": st.one_of(st.none(), integers(1, 10 ** 12), st.builds(
        lambda x, unit, pad: f"{pad}{x:g}{pad}{unit}{pad}", st.floats(1e-3, 1e6), st.sampled_from(["s", "min", "h"]),
        st.sampled_from(["", " ", "\t", "\u3000"]))),
}
INTEGER_FIELDS = ("n", "seed", "threads", "sample_every", "bins", "core_bins", "hist_bins")


def _profile_csv(path, ly):
    y = [float(v) for v in np.linspace(0.0, ly, 5)]
    rows = "".join(f"{v!r},{0.01 * v!r},0.2,0.1,0.1,0.0\n" for v in y)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("y,U,D_xx,D_yy,D_zz,D_xy\n" + rows)


def _plain(cfg):
    """Every integer field an int, every real a float, every flag a bool: plain types only."""
    for k, v in cfg.to_dict().items():
        if v is None or isinstance(v, str):
            continue
        if k in INTEGER_FIELDS or k == "checkpoint_every":
            assert type(v) is int, (k, v, type(v))
        elif isinstance(v, dict):
            assert all(type(x) is float for x in v.values()), (k, v)
        elif isinstance(v, (np.generic, np.ndarray)):
            raise AssertionError(f"{k} = {v!r} is a NumPy {type(v).__name__}")


def test_accepted_configurations_round_trip_through_toml(tmp_path_factory):
    folder = tmp_path_factory.mktemp("round trip")

    @round_trip_settings(150)
    @given(st.fixed_dictionaries({}, optional=FIELD_VALUES), st.sampled_from([None, "couette", "file"]), names)
    def case(changes, profile, name):
        fields = {**VALID.to_dict(), **changes}
        if "volume_fraction" in changes:
            fields.pop("n")
        if profile is not None:     # the uniform form's fields give way to a profile
            fields.update(D=None, shear_rate=0.0, profile=profile)
            if profile == "file":
                try:
                    _profile_csv(os.fsencode(folder / name), float(fields["ly"]))
                except OSError:     # a name the file system refuses
                    assume(False)
                fields["profile"] = name     # relative to the configuration's folder
        try:
            cfg = SimulationConfig(**fields, base_dir=folder)
        except ConfigError as err:
            assert_named(err)
            return
        _plain(cfg)
        text = cfg.to_toml()
        toml = folder / "config.toml"
        toml.write_text(text, encoding="utf-8")
        back = SimulationConfig.from_toml(toml)
        assert back == cfg
        _plain(back)
        assert back.to_toml() == text and back.profile_path == cfg.profile_path
        assert SimulationConfig.from_toml_text(text, flow=cfg.flow) == cfg
    case()


def test_tiny_results_round_trip_through_their_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("results")

    @round_trip_settings(6, share=0.1)
    @given(st.fixed_dictionaries({
        "y_boundary": st.sampled_from(["walls", "periodic", "lees-edwards"]), "n": integers(1, 4),
        "lx": reals(2.2, 3.2), "ly": reals(2.2, 4.0), "tau_v": reals(0.05, 50.0), "dt": reals(0.01, 0.3),
        "shear_rate": reals(-0.5, 0.5), "collisions": flags, "scheme": st.sampled_from(["exact", "euler"]),
        "D": st.fixed_dictionaries({"xx": reals(0.0, 0.2), "yy": reals(0.0, 0.2), "zz": reals(0.0, 0.2)}),
        "seed": integers(0, 2 ** 63 - 1), "sample_every": integers(1, 3), "bins": integers(1, 6),
        "core_bins": integers(2, 6), "hist_bins": integers(2, 8)}))
    def case(kw):
        if kw["y_boundary"] == "periodic":
            kw["shear_rate"] = 0.0
        speed = abs(float(kw["shear_rate"])) * float(kw["ly"]) + 6.0 * math.sqrt(
            float(kw["tau_v"]) * max(map(float, kw["D"].values())))
        kw["dt"] = min(float(kw["dt"]), 0.2 / max(speed, 1e-300))   # a step carries no sphere half a period
        try:
            cfg = SimulationConfig(**kw, diameter=1.0, lz=kw["lx"], warmup=kw["dt"], sample=6 * kw["dt"])
        except ConfigError as err:
            assert_named(err)
            return
        res = particles.simulate(cfg, progress=False)
        path = res.to_netcdf(folder / "r.nc")
        back = SimulationResult.from_netcdf(path)
        assert back.config == cfg and back.summary() == res.summary()
        _plain(back.config)
    case()
    assert sorted(os.listdir(folder)) == ["r.nc"]
