"""Property-based fuzzing of the config loader: every mutant of every shipped config, and of
configs that use every feature (references between studies, selections, perturbations, sensors,
user blocks, the benchmark's partition and protocol keys, chirp and sine records, file inputs,
identification results, anchors; tests/config_mutants.py), either loads or raises rths's own error
naming the file, within a time bound. The loader's catch-all is off (``RTHS_NO_CATCH_ALL=1``), so
an internal error fails a test with its traceback. ``RTHS_FUZZ_EXAMPLES`` sets the examples per
strategy, ``RTHS_FUZZ_MUTANTS`` the seeded mutants of scripts/config_fuzz.py's kind (10^4 there)."""

import os
import time

import config_mutants
import pytest
import yaml
from helpers import fuzz_settings, key_paths
from hypothesis import event, given
from hypothesis import strategies as st

import rths.study.expand as expand_mod
from rths.errors import ConfigError, RthsError
from rths.study import load_studies
from rths.study.locations import INTERNAL_ERROR, catch_all_enabled

EXAMPLES = int(os.environ.get("RTHS_FUZZ_EXAMPLES", "500"))
MUTANTS = int(os.environ.get("RTHS_FUZZ_MUTANTS", "800"))
TIME_BOUND_S = 20.0
# the loader's catch-all off (tests/conftest.py): an internal error fails the test with its traceback
# instead of becoming "rths could not check this config ... please report it"
pytestmark = pytest.mark.usefixtures("no_catch_all")
FUZZ = fuzz_settings(EXAMPLES)


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """The seeds (tests/config_mutants.py): every bundled example and configs that use every feature,
    in a folder with the data files, the user block and the identification result they read."""
    folder = tmp_path_factory.mktemp("corpus")
    texts = config_mutants.build_corpus(folder)
    # every seed loads as it is (the fuzz starts from valid configs)
    for name in texts:
        load_studies(folder / name, out_dir=folder / "out")
    return Corpus(folder, texts)


class Corpus(tuple):
    """(folder, {name: bytes}), shown short in hypothesis's falsifying examples."""

    def __new__(cls, folder, texts):
        return super().__new__(cls, (folder, texts))

    def __repr__(self):
        return f"Corpus({self[0]}, {len(self[1])} configs)"


SPECIAL = [".nan", ".inf", "-.inf", "-1", "0", "1e999", "-1e999", "1e-320", "[]", "{}", "null", "~", "&a x",
           "*a", "*nope", "!!binary aGk=", "!!set {a}", "!foo x", "!!python/object:os.system x", "<<: *a",
           "2024-01-01", "99999999999999999999999999", "0x10", "1_000", "'", '"', "\t", "\x00", "\x07", "\ufeff",
           "é", "{start: 0, stop: 1e9, step: 1}", "{start: 0, stop: 1, step: 1e-9}", "[[[[[[[[[[", "? [a]\n: b",
           "--- \n", "... ", "%YAML 1.1\n", "- ", ": ", "| \n  x", "> ", "# ", "yes", "on", "1e-3", "true",
           "study:nope", "{from: study:nope}", "{from: /nonexistent}", "{from: data, selected: kp}", "x" * 300,
           "1e308", "-1e308", "3.8e-106", "1e30", "1000000000000000000000000000000", "[a, b]",
           "{type: csv, path: data}"]


@st.composite
def text_mutant(draw, texts):
    name = draw(st.sampled_from(sorted(texts)))
    data = bytearray(texts[name])
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "insert", "special", "line_dup", "line_swap", "byte"]))
        i = draw(st.integers(0, len(data)))
        if op == "delete":
            del data[i:i + draw(st.integers(1, 40))]
        elif op == "insert":
            data[i:i] = draw(st.binary(min_size=1, max_size=8))
        elif op == "special":
            j = min(len(data), i + draw(st.integers(0, 12)))
            data[i:j] = draw(st.sampled_from(SPECIAL)).encode("utf-8", "surrogatepass")
        elif op == "byte" and data:
            data[min(i, len(data) - 1)] = draw(st.integers(0, 255))
        else:
            lines = bytes(data).split(b"\n")
            a, b = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            if op == "line_dup":
                lines.insert(b, lines[a])
            else:
                lines[a], lines[b] = lines[b], lines[a]
            data = bytearray(b"\n".join(lines))
    return name, bytes(data)


VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.sampled_from([0, 1, -1, 2**63, 10**400 // 10**390])
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=20)
    | st.sampled_from(["none", "im", "proposed", "sine", "file", "synthetic", "study:ident", "data/rec.csv",
                       "paper_3story", "paper_eq24", "controllers.proposed.kp", "j2_nrms_pct"]),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=12), children, max_size=4),
    max_leaves=8,
)


@st.composite
def data_mutant(draw, texts):
    name = draw(st.sampled_from(sorted(texts)))
    data = yaml.safe_load(texts[name].decode())
    for _ in range(draw(st.integers(1, 3))):
        paths = list(key_paths(data))
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["replace", "delete", "add"]))
        if not path:
            data = draw(VALUES) if op == "replace" else data
            continue
        parent = data
        for p in path[:-1]:
            parent = parent[p]
        last = path[-1]
        if op == "replace":
            parent[last] = draw(VALUES)
        elif op == "delete":
            del parent[last]
        elif isinstance(parent, dict):
            value = draw(VALUES)  # drawn before the key, as `parent[key] = value` evaluates them
            parent[draw(st.text(max_size=12) | st.sampled_from(["type", "path", "from", "q", "kp", "zip"]))] = value
        else:
            parent.insert(last, draw(VALUES))
        if not isinstance(data, (dict, list)):
            break
    return name, yaml.safe_dump(data, allow_unicode=True, sort_keys=False).encode()


SET_ITEMS = st.lists(st.one_of(
    st.text(max_size=30),
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(
        ["sample_rate_hz", "substeps", "controllers.proposed.kp", "plant.actuator.m", "sweep.plant.actuator.m",
         "sweep.controllers.proposed.kp", "signals.sine.duration_s", "indicators.window.start_s", "a..b", ".x",
         "sweep", "sweep.", "controllers", "study", "plant", "vrths.scaling.pga_g", "seed", "perturb.samples",
         "sensors.0.streams", "sensors.1.enabled", "sensors.9.x", "sweep.sensors.0.enabled", "vrths.scaling.pga_g.0",
         "vrths.partition", "vrths.protocol", "controllers.proposed.q"]),
        st.sampled_from(SPECIAL) | st.text(max_size=10)),
), max_size=3)


def _check(folder, name, data, overrides=()):
    """Load one mutant; only rths's own errors, naming the file; within the time bound."""
    target = folder / name
    target.write_bytes(data)
    t0 = time.perf_counter()
    try:
        studies = load_studies(target, list(overrides), out_dir=folder / "out")
        from rths.cli import _validate_one

        for s in studies:
            _validate_one(target, s)
        event("loaded")
    except ConfigError as exc:
        event("refused: config error")
        assert exc.issues, "a ConfigError without issues"
        for loc, msg in exc.issues:
            assert str(target) in loc or loc.startswith("--set"), (loc, msg)
            assert INTERNAL_ERROR not in msg, (loc, msg)
    except RthsError as exc:
        event("refused: rths error")
        assert str(target) in str(exc) or "--set" in str(exc), str(exc)
    finally:
        elapsed = time.perf_counter() - t0
    assert elapsed < TIME_BOUND_S, f"{name}: {elapsed:.1f} s"


@pytest.fixture
def small_caps(monkeypatch):
    # the caps are tested at their real size below; here they bound the time of each mutant
    monkeypatch.setattr(expand_mod, "MAX_RUNS", 5_000)


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_text_mutants_load_or_raise_our_error(corpus, small_caps, data):
    folder, texts = corpus
    name, mutant = data.draw(text_mutant(texts))
    _check(folder, name, mutant)


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_data_mutants_load_or_raise_our_error(corpus, small_caps, data):
    folder, texts = corpus
    name, mutant = data.draw(data_mutant(texts))
    _check(folder, name, mutant)


@pytest.mark.slow
@FUZZ
@given(data=st.data())
def test_set_overrides_load_or_raise_our_error(corpus, small_caps, data):
    folder, texts = corpus
    name = data.draw(st.sampled_from(sorted(texts)))
    _check(folder, name, texts[name], data.draw(SET_ITEMS))


def test_catch_all_is_off_in_the_fuzz():
    assert not catch_all_enabled()


@pytest.mark.slow
def test_seeded_mutants_raise_no_internal_error(corpus, small_caps):
    """scripts/config_fuzz.py's mutants (values, structure, bytes, --set/--only/--study with list
    elements), fewer: each loads or is refused with rths's own error; none raises an internal one."""
    folder, texts = corpus
    counts, sites = config_mutants.run(folder, dict(texts), MUTANTS, seed=int(os.environ.get("RTHS_FUZZ_SEED", "0")))
    report = "\n\n".join(f"{n} x {site}\n{mutant.how} mutant of {mutant.name}: {mutant.command(folder)}\n{out.detail}"
                         for site, (n, mutant, out) in sites.items())
    assert not sites, f"{counts}\n{report}"
    assert counts.get("loaded", 0) > 0.05 * MUTANTS  # the mutants reach the expansion, not only the parser
