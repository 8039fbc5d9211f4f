"""What ships with rths: the built-in records (``{builtin: NAME}``, ``rths records``), the example
configs (``rths examples``, ``example:NAME``) and the config's JSON Schema (``rths schema``).

Nothing here reads a file outside the package and the test's temporary folders, so the suite runs
the same in a clone with nothing beside it and against an installed wheel.
"""

import json
import re
import tempfile
import textwrap
from pathlib import Path

import jsonschema
import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, invoke
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rths.bundled import EXAMPLE_PREFIX, example_names, example_path, examples_dir, resolve_config, schema_path
from rths.errors import ConfigError, InputFileError
from rths.ground_motions import BUILTIN_RECORDS, builtin_data, builtin_digest, builtin_record
from rths.json_schema import config_schema, schema_text
from rths.study import load_studies, load_study
from rths.study.yamlio import load_with_lines

EXPECTED_EXAMPLES = ["baseline", "quickstart", "benchmark/identification", "benchmark/silva2020", "benchmark/table3",
                     "paper/error_model_size", "paper/experiments", "paper/identification", "paper/im_order",
                     "paper/kf_initial", "paper/prescribed", "paper/vrths", "robust/monte_carlo", "robust/sensitivity",
                     "tune/proposed_gains"]
MODELINE = re.compile(r"^# yaml-language-server: \$schema=(?P<path>\S+)$")
_SHARED = "sha" + "red"  # spelt in two parts so that this file does not match what it looks for
OLD_PLACE = re.compile(re.escape(f"../{_SHARED}") + "|" + re.escape(f"/{_SHARED}/"))


def _files_below(folder: Path):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())


# ----------------------------------------------------------------------------------------------
# built-in records in configs
# ----------------------------------------------------------------------------------------------

VRTHS = """\
study: v
vrths:
  records:
    quake: {builtin: NAME}
  scaling: {pga_g: [0.4]}
  duration_s: 2.0
controllers:
  im: {}
"""


def test_builtin_record_in_a_config_carries_the_data_digest(tmp_path):
    cfg = tmp_path / "v.yaml"
    cfg.write_text(VRTHS.replace("NAME", "kobe"))
    study = load_study(cfg)
    rec = study.runs[0]["params"]["vrths"]["record"]
    assert rec == {"builtin": "kobe", "name": None, "sha256": builtin_digest("kobe")}
    # the same bytes as a file record have the same digest (the identity of the data, not its form)
    (tmp_path / "kobe.csv").write_bytes(builtin_data("kobe"))
    cfg.write_text(VRTHS.replace("{builtin: NAME}", "{type: file, path: kobe.csv}"))
    file_rec = load_study(cfg).runs[0]["params"]["vrths"]["record"]
    assert file_rec["sha256"] == rec["sha256"] and file_rec["type"] == "file"


def test_changed_builtin_data_is_never_reused(tmp_path, monkeypatch):
    """The digest of the shipped data is part of a run's parameters: a run stored from other data
    (a changed package) is recomputed, one from the same data reused."""
    import rths.ground_motions.specs as gm_mod  # where the built-in specs look the digest up

    cfg = tmp_path / "v.yaml"
    cfg.write_text(VRTHS.replace("NAME", "kobe"))
    out = tmp_path / "out"

    def run():
        res = invoke("run", cfg, "--out", out, "-q")
        assert res.exit_code == 0, res.output
        return res.output

    assert "1 runs: 0 reused, 1 computed" in run()
    assert "1 runs: 1 reused, 0 computed" in run()
    monkeypatch.setattr(gm_mod, "builtin_digest", lambda name: "0" * 16)
    assert "1 recomputed (stale)" in run()
    stored = json.loads(next((out / "v" / "runs").glob("*.json")).read_text())
    assert stored["params"]["vrths"]["record"]["sha256"] == "0" * 16


def test_a_record_moved_from_a_file_into_the_package_checks_equal(tmp_path):
    """The same bytes as a file record and as {builtin: NAME}: the same configured runs (ids),
    bit-identical indicators, so `rths check` with zero tolerances passes; other data with the
    same names fails as parameters changed, naming the record's sha256."""
    (tmp_path / "ec.csv").write_bytes(builtin_data("el_centro"))
    before, after = tmp_path / "before.yaml", tmp_path / "after.yaml"
    before.write_text(VRTHS.replace("{builtin: NAME}", "{type: file, path: ec.csv}"))
    after.write_text(VRTHS.replace("NAME", "el_centro"))
    for cfg, out in ((before, "b"), (after, "a")):
        assert invoke("run", cfg, "--out", tmp_path / out, "-q").exit_code == 0
    exact = ["--rtol", "0", "--atol", "0", "--tol", "j1*=0,0"]
    res = invoke("check", tmp_path / "a", "--baseline", tmp_path / "b", *exact)
    assert res.exit_code == 0 and res.output.rstrip().endswith("1 passed, 0 failed"), res.output
    a = pd.read_parquet(tmp_path / "a" / "v" / "indicators.parquet")
    b = pd.read_parquet(tmp_path / "b" / "v" / "indicators.parquet")
    assert list(a.run_id) == list(b.run_id)
    data = bytearray(builtin_data("el_centro"))
    lines = data.split(b"\n")
    lines[40] = lines[40].split(b",")[0] + b",2.5"  # t = 0.78 s, inside the 2 s used
    (tmp_path / "ec.csv").write_bytes(b"\n".join(lines))
    assert invoke("run", before, "--out", tmp_path / "b", "-q").exit_code == 0
    from rths.results.check import CHANGED, check_results

    (run,) = check_results(tmp_path / "a", tmp_path / "b").runs
    assert run.kind == CHANGED and "vrths.record.sha256" in " ".join(run.details)


def test_bad_builtin_name_names_file_line_field_and_choices(tmp_path):
    cfg = tmp_path / "v.yaml"
    cfg.write_text(VRTHS.replace("NAME", "el_centr") + textwrap.dedent("""\
        signals:
          dis1: {type: reference_response, record: {builtin: Kobe}}
          dis2: {type: reference_response, record: {path: kobe.csv}}
        """))
    res = invoke("validate", cfg)
    assert res.exit_code == 2
    out = res.output
    assert (f"{cfg}:4: vrths.records.quake.builtin: expected one of el_centro, kobe, morgan_hill "
            f"(found 'el_centr')") in out
    assert f"{cfg}:10: signals.dis1.record.builtin: expected one of el_centro, kobe, morgan_hill (found 'Kobe')" in out
    assert f"{cfg}:11: signals.dis2.record: expected a record:" in out and "{builtin: NAME}" in out
    assert "3 problems; nothing was run" in out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(st.sampled_from(BUILTIN_RECORDS), st.text(max_size=20),
                 st.sampled_from(BUILTIN_RECORDS).map(str.upper),
                 st.sampled_from(BUILTIN_RECORDS).map(lambda s: s + " ")))
def test_builtin_name_property_loads_or_is_a_config_error(name):
    """Any text as a built-in name: the study loads (the name is a built-in record) or the loader
    raises its own ConfigError naming the field; never another exception."""
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "v.yaml"
        cfg.write_text(VRTHS.replace("NAME", json.dumps(name)), encoding="utf-8")
        try:
            study = load_study(cfg)
        except ConfigError as exc:
            assert name not in BUILTIN_RECORDS
            assert any("vrths.records.quake" in loc or loc.endswith(": yaml") for loc, _ in exc.issues), exc.issues
            return
        assert name in BUILTIN_RECORDS
        assert study.runs[0]["params"]["vrths"]["record"]["builtin"] == name


def test_file_records_are_taken_from_the_config_folder_whatever_the_cwd(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "ec.csv").write_bytes(builtin_data("el_centro"))
    (tmp_path / "studies").mkdir()
    cfg = tmp_path / "studies" / "v.yaml"
    cfg.write_text(VRTHS.replace("{builtin: NAME}", "{type: file, path: ../data/ec.csv}"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    study = load_study(Path("..") / "studies" / "v.yaml")
    assert study.runs[0]["params"]["vrths"]["record"]["sha256"] == builtin_digest("el_centro")
    res = invoke("run", Path("..") / "studies" / "v.yaml", "--out", "out", "-q")
    assert res.exit_code == 0, res.output
    assert (elsewhere / "out" / "v" / "indicators.parquet").is_file()
    monkeypatch.chdir(tmp_path / "data")  # a path relative to the cwd would not be found from here
    res = invoke("validate", cfg)
    assert res.exit_code == 0, res.output


def test_rths_records_lists_the_measured_figures():
    res = invoke("records")
    assert res.exit_code == 0, res.output
    for name, dt, npts, dur, pga, pga_g in (("el_centro", "0.02", "2060", "41.18", "3.1349", "0.3196"),
                                            ("kobe", "0.01", "5095", "50.94", "6.3298", "0.6452"),
                                            ("morgan_hill", "0.005", "7995", "39.97", "2.3892", "0.2435")):
        line = next(ln for ln in res.output.splitlines() if f" {name} " in ln)
        assert [c.strip() for c in line.split("│")[2:7]] == [dt, npts, dur, pga, pga_g], line
    assert "Silva et al." in res.output and "m/s^2" in res.output
    rows = json.loads(invoke("records", "--json").output)
    assert [r["name"] for r in rows] == list(BUILTIN_RECORDS)
    for r in rows:
        gm = builtin_record(r["name"])
        assert r["points"] == len(gm) and r["pga_m_s2"] == gm.pga and r["dt_s"] == gm.dt
        assert r["sha256"] == builtin_digest(r["name"]) and r["source"].startswith("RTHS benchmark")


# ----------------------------------------------------------------------------------------------
# the bundled examples
# ----------------------------------------------------------------------------------------------


def test_examples_are_the_package_data_and_list():
    assert example_names() == EXPECTED_EXAMPLES
    # one copy of each config: rths/examples/ (configs/ in a clone is a link to it)
    configs = ROOT / "configs"
    assert not configs.exists() or (configs.is_symlink()
                                    and configs.resolve() == (ROOT / "rths" / "examples").resolve())
    res = invoke("examples")
    assert res.exit_code == 0, res.output
    for name in EXPECTED_EXAMPLES:
        assert re.search(rf"^│ {re.escape(name)} ", res.output, re.M), name
    assert "experiments_identification (identify)" in res.output and "el_centro, kobe, morgan_hill" in res.output
    assert invoke("examples", "list").output == res.output


def test_examples_show_and_unknown_names():
    res = invoke("examples", "show", "paper/vrths")
    assert res.exit_code == 0 and res.output == example_path("paper/vrths").read_text()
    for bad in ("paper/vrth", "../pyproject", "vrths", "/etc/passwd"):
        res = invoke("examples", "show", bad)
        assert res.exit_code == 2, (bad, res.output)
        assert f"no bundled example named {bad!r}: expected one of baseline, quickstart, benchmark/" in res.output
    res = invoke("run", "example:paper/vrth", "--out", "unused")
    assert res.exit_code == 2
    assert "example:paper/vrth: no bundled example named 'paper/vrth'" in res.output
    assert "nothing was run" in res.output


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.text(max_size=30), st.sampled_from(EXPECTED_EXAMPLES),
                 st.sampled_from(EXPECTED_EXAMPLES).map(lambda s: s + ".yaml"),
                 st.sampled_from(EXPECTED_EXAMPLES).map(lambda s: f" {s}\t"),
                 st.sampled_from(EXPECTED_EXAMPLES).map(lambda s: "paper/../" + s),
                 st.sampled_from(EXPECTED_EXAMPLES).map(lambda s: "./" + s),
                 st.sampled_from(EXPECTED_EXAMPLES).map(lambda s: EXAMPLE_PREFIX + s)))
def test_example_name_property_resolves_inside_the_folder_or_is_a_config_error(name):
    """example:TEXT is a bundled file whose name is listed, or rths's own ConfigError."""
    try:
        path = resolve_config(EXAMPLE_PREFIX + name)
    except ConfigError as exc:
        (loc, msg), = exc.issues
        assert loc == EXAMPLE_PREFIX + name and "expected one of baseline" in msg
        assert name.strip().removeprefix(EXAMPLE_PREFIX).removesuffix(".yaml") not in EXPECTED_EXAMPLES
        return
    key = name.strip().removeprefix(EXAMPLE_PREFIX).removesuffix(".yaml")
    assert key in EXPECTED_EXAMPLES
    assert path == examples_dir() / f"{key}.yaml" and path.is_file()


def test_config_arguments_that_are_not_examples_are_paths():
    assert resolve_config("configs/x.yaml") == Path("configs/x.yaml")
    assert resolve_config(Path("example.yaml")) == Path("example.yaml")


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "robust/monte_carlo" else n
                                  for n in EXPECTED_EXAMPLES])
def test_every_example_validates_and_needs_no_file_beside_it(name, tmp_path):
    """Each example loads from the package, and a copy of it alone in an empty folder loads too
    (its records are built in, its references are to studies of the same file)."""
    studies = load_studies(example_path(name), out_dir=tmp_path / "out")
    alone = tmp_path / "alone" / "x.yaml"
    alone.parent.mkdir()
    alone.write_bytes(example_path(name).read_bytes())
    copies = load_studies(alone, out_dir=tmp_path / "out")
    assert [s.name for s in copies] == [s.name for s in studies]
    assert [[r["run_id"] for r in s.runs] for s in copies] == [[r["run_id"] for r in s.runs] for s in studies]
    text = example_path(name).read_text()
    assert not OLD_PLACE.search(text)
    assert "type: file" not in text and "type: csv" not in text


def test_examples_copy_keeps_layout_and_schema_and_refuses_to_clobber(tmp_path):
    dest = tmp_path / "mine"
    res = invoke("examples", "copy", "paper/vrths", "example:quickstart.yaml", "--to", dest)
    assert res.exit_code == 0, res.output
    assert _files_below(dest) == ["paper/vrths.yaml", "quickstart.yaml", "schema.json"]
    assert (dest / "paper" / "vrths.yaml").read_bytes() == example_path("paper/vrths").read_bytes()
    first = (dest / "paper" / "vrths.yaml").read_text().splitlines()[0]
    assert (dest / "paper" / MODELINE.match(first)["path"]).resolve() == (dest / "schema.json").resolve()
    assert invoke("examples", "copy", "paper/vrths", "--to", dest).exit_code == 0  # same bytes
    (dest / "paper" / "vrths.yaml").write_text("study: edited\n")
    res = invoke("examples", "copy", "paper/vrths", "--to", dest)
    assert res.exit_code == 2 and "exists and differs" in res.output and "--force" in res.output
    assert (dest / "paper" / "vrths.yaml").read_text() == "study: edited\n"  # nothing copied
    assert invoke("examples", "copy", "paper/vrths", "--to", dest, "--force").exit_code == 0
    assert (dest / "paper" / "vrths.yaml").read_bytes() == example_path("paper/vrths").read_bytes()
    res = invoke("validate", dest / "paper" / "vrths.yaml")
    assert res.exit_code == 0 and "45 runs" in res.output
    everything = tmp_path / "all"
    assert invoke("examples", "copy", "--to", everything).exit_code == 0
    assert _files_below(everything) == sorted([f"{n}.yaml" for n in EXPECTED_EXAMPLES] + ["schema.json"])
    res = invoke("examples", "copy", "nope", "--to", tmp_path / "x")
    assert res.exit_code == 2 and "no bundled example named 'nope'" in res.output and not (tmp_path / "x").exists()


def test_running_an_example_writes_only_below_out(tmp_path, monkeypatch):
    before = {p: p.stat().st_mtime_ns for p in examples_dir().rglob("*")}
    monkeypatch.chdir(tmp_path)
    res = invoke("run", "example:quickstart", "-q", "--set", "signals.sine_2hz.duration_s=1",
                 "--set", "signals.chirp.duration_s=1", "--set", "vrths.records.synthetic.duration_s=1")
    assert res.exit_code == 0, res.output
    df = pd.read_parquet(tmp_path / "results" / "quickstart" / "indicators.parquet")
    assert len(df) == 12 and (df.status == "ok").all()
    assert {p: p.stat().st_mtime_ns for p in examples_dir().rglob("*")} == before


# ----------------------------------------------------------------------------------------------
# the JSON Schema
# ----------------------------------------------------------------------------------------------


def test_shipped_schema_is_what_rths_schema_prints(tmp_path):
    res = invoke("schema")
    assert res.exit_code == 0
    assert res.output == schema_text()
    assert schema_path().read_text(encoding="utf-8") == res.output, \
        "rths/examples/schema.json is stale: run `rths schema --out rths/examples/schema.json`"
    res = invoke("schema", "--out", tmp_path / "s" / "schema.json")
    assert res.exit_code == 0 and (tmp_path / "s" / "schema.json").read_text() == schema_text()


DOC_CONFIGS = sorted((ROOT / "docs").rglob("*.yaml")) if (ROOT / "docs").is_dir() else []


def test_schema_is_draft7_and_every_shipped_config_names_and_satisfies_it():
    """The bundled examples and the configs under docs/ (a clone's): first line names the schema
    (a path relative to the file), and the config satisfies it."""
    schema = config_schema()
    jsonschema.Draft7Validator.check_schema(schema)
    validator = jsonschema.Draft7Validator(schema)
    if (ROOT / "docs").is_dir():
        assert [p.name for p in DOC_CONFIGS] == ["extending.yaml"]
    for path in [example_path(n) for n in EXPECTED_EXAMPLES] + DOC_CONFIGS:
        name = path.name
        first = path.read_text().splitlines()[0]
        m = MODELINE.match(first)
        assert m, f"{path}: first line {first!r}"
        assert (path.parent / m["path"]).resolve() == (ROOT / "rths" / "examples" / "schema.json").resolve() \
            or (path.parent / m["path"]).resolve() == schema_path().resolve()
        data, _ = load_with_lines(path.read_text(), str(path))
        errors = [f"{list(e.absolute_path)}: {e.message}" for e in validator.iter_errors(data)]
        assert not errors, (name, errors[:5])


GOOD = {
    "tracking": {"study": "a", "signals": {"s": {"type": "sine", "frequency_hz": 2, "amplitude_m": 0.005,
                                                 "duration_s": 1}}, "controllers": {"im": {}, "none": None}},
    "typed controller": {"study": "a", "signals": {"s": {"type": "chirp", "f0_hz": 1, "f1_hz": 2, "amplitude_m": 0.005,
                                                         "duration_s": 1}},
                         "controllers": {"mine": {"type": "proposed", "kp": 1.5, "nominal": {"paper_table4": 3}}}},
    "vrths builtin": {"study": "a", "vrths": {"records": {"e": {"builtin": "el_centro"}}, "scaling": {"factor": [1.0]}},
                      "controllers": {"aem_ac": {"q": 3}}},
    "identify": {"study": "i", "kind": "identify", "identification": {"orders": [1, 2]}},
    "user blocks": {"study": "b", "plant": {"block": "lag.py:FirstOrderLag", "params": {"tau_ms": 5}},
                    "sensors": [{"block": "lag.py:Quantiser", "lsb_m": 1e-5}],
                    "signals": {"s": {"type": "sine", "frequency_hz": 1, "amplitude_m": 0.005, "duration_s": 1}},
                    "controllers": {"mine": {"block": "gain_block.py:Gain", "g": 1.0},
                                    "proposed": {"block": "gain_block.py:Gain"}}},
    "tune": {"study": "t", "kind": "tune", "signals": {"s": {"type": "sine", "frequency_hz": 2, "amplitude_m": 0.005,
                                                           "duration_s": 1}},
             "controllers": {"proposed": {"kp": 1.0}},
             "tune": {"controller": "proposed", "params": {"kp": {"low": 0, "high": 3}, "q": {"choices": [2, 3]},
                                                           "R": {"low": 1e-6, "high": 1e-3, "log": True}},
                      "objective": {"statistic": "quantile", "q": 0.9, "failure": {"penalty": 100}},
                      "optimiser": {"name": "cma", "trials": 4}}},
    "sensitivity": {"study": "s", "kind": "sensitivity", "vrths": {"records": {"e": {"builtin": "el_centro"}}},
                    "controllers": {"aem_ac": {}},
                    "sensitivity": {"samples": 4, "params": {"plant.actuator.m": {"rel": 0.1},
                                                             "plant.damper.i": {"low": 0, "high": 1}}}},
    "perturbed with comparison": {"study": "p", "signals": {"s": {"type": "sine", "frequency_hz": 2,
                                                                  "amplitude_m": 0.005, "duration_s": 1}},
                                  "controllers": {"im": {}}, "perturb": {"samples": 2, "params": {
                                      "plant.actuator.m": {"dist": "normal", "rel_std": 0.1}}},
                                  "comparison": {"indicators": ["j2_nrms_pct"], "bootstrap": 100}},
    "multi with a tune": {"studies": [
        {"study": "t", "kind": "tune", "signals": {"s": {"type": "sine", "frequency_hz": 2, "amplitude_m": 0.005,
                                                         "duration_s": 1}},
         "controllers": {"proposed": {}},
         "tune": {"controller": "proposed", "params": {"kp": {"low": 0, "high": 3}}, "optimiser": {"trials": 2}}},
        {"study": "u", "signals": {"s": {"type": "sine", "frequency_hz": 2, "amplitude_m": 0.005, "duration_s": 1}},
         "controllers": {"proposed": {"kp": {"from": "study:t", "selected": "controllers.proposed.kp"}}}}]},
    "multi": {"defaults": {"sample_rate_hz": 512, "substeps": 2},
              "studies": [{"study": "i", "kind": "identify"},
                          {"study": "t", "signals": {"s": {"type": "sine", "frequency_hz": 2, "amplitude_m": 0.005,
                                                           "duration_s": 1}},
                           "controllers": {"pe": {"delay_ms": {"from": "study:i"}},
                                           "proposed": {"nominal": {"from": "study:i", "order": 2}}}}]},
}
BAD = {
    "misspelt key": {"study": "a", "signals": {}, "controlers": {"im": {}}},
    "bad builtin": {"study": "a", "vrths": {"records": {"e": {"builtin": "el_centr"}}}, "controllers": {"im": {}}},
    "record without a form": {"study": "a", "vrths": {"records": {"e": {"path": "x.csv"}}}, "controllers": {"im": {}}},
    "unknown controller type": {"study": "a", "signals": {}, "controllers": {"x": {"type": "pid"}}},
    "untyped controller under another name": {"study": "a", "signals": {}, "controllers": {"x": {"kp": 1}}},
    "field of another controller": {"study": "a", "signals": {}, "controllers": {"im": {"kp": 1}}},
    "bad enum": {"study": "a", "signals": {}, "controllers": {"proposed": {"integral": "sum"}}},
    "bad reference key": {"study": "a", "signals": {}, "controllers": {"im": {"nominal": {"from": "x", "orderr": 2}}}},
    "identify with controllers": {"study": "i", "kind": "identify", "controllers": {"im": {}}},
    "tune without tune": {"study": "t", "kind": "tune", "signals": {}, "controllers": {"im": {}}},
    "tune: unknown optimiser": {"study": "t", "kind": "tune", "signals": {}, "controllers": {"proposed": {}},
                                "tune": {"controller": "proposed", "params": {"kp": {"low": 0, "high": 1}},
                                         "optimiser": {"name": "pso", "trials": 3}}},
    "tune: log as text": {"study": "t", "kind": "tune", "signals": {}, "controllers": {"proposed": {}},
                          "tune": {"controller": "proposed", "params": {"kp": {"low": 0.1, "high": 1, "log": "yes"}},
                                   "optimiser": {"trials": 3}}},
    "sensitivity: misspelt key": {"study": "s", "kind": "sensitivity", "signals": {}, "controllers": {"im": {}},
                                  "sensitivity": {"sample": 4, "params": {"plant.actuator.m": {"rel": 0.1}}}},
    "comparison: bootstrap as text": {"study": "a", "signals": {}, "controllers": {"im": {}},
                                      "comparison": {"bootstrap": "many"}},
    "multi: misspelt default": {"defaults": {"sample_rate": 512}, "studies": [{"study": "i", "kind": "identify"}]},
    "multi: study without a name": {"studies": [{"kind": "identify"}]},
    "block without a reference": {"study": "a", "signals": {}, "controllers": {"mine": {"block": ""}}},
    "plant block not a reference": {"study": "a", "signals": {}, "plant": {"block": {"path": "x.py"}},
                                    "controllers": {"im": {}}},
    "short envelope": {"study": "a", "vrths": {"records": {"s": {"type": "synthetic", "seed": 1, "envelope": [1, 2]}}},
                       "controllers": {"im": {}}},
}


@pytest.mark.parametrize("case", list(GOOD))
def test_schema_accepts_what_the_loader_accepts(case, tmp_path):
    data = GOOD[case]
    assert not list(jsonschema.Draft7Validator(config_schema()).iter_errors(data))
    if case == "user blocks":  # the block files of tests/test_blocks.py
        from test_blocks import PLANT_FILE, _good_block

        (tmp_path / "lag.py").write_text(PLANT_FILE)
        _good_block(tmp_path)
    cfg = tmp_path / "c.yaml"
    cfg.write_text(json.dumps(data))  # JSON is YAML
    load_studies(cfg, out_dir=tmp_path)


@pytest.mark.parametrize("case", list(BAD))
def test_schema_flags_what_the_loader_rejects(case, tmp_path):
    data = BAD[case]
    assert list(jsonschema.Draft7Validator(config_schema()).iter_errors(data)), case
    cfg = tmp_path / "c.yaml"
    cfg.write_text(json.dumps(data))
    with pytest.raises((ConfigError, InputFileError)):
        load_studies(cfg, out_dir=tmp_path)


# ----------------------------------------------------------------------------------------------
# nothing refers to the folder beside the clone that held the records before
# ----------------------------------------------------------------------------------------------


def test_nothing_in_the_repository_refers_to_shared():
    pattern = OLD_PLACE
    roots = [ROOT / d for d in ("rths", "tests", "scripts", "docs", ".ci", "README.md", "pyproject.toml")]
    hits = []
    for root in roots:
        files = [root] if root.is_file() else [p for p in root.rglob("*") if p.is_file()] if root.is_dir() else []
        for f in files:
            if f.suffix in (".pyc", ".parquet", ".png"):
                continue
            for i, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
                if pattern.search(line):
                    hits.append(f"{f.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not hits, hits


def test_records_are_bit_identical_to_what_a_file_record_of_their_bytes_reads(tmp_path):
    from rths.ground_motions import read_csv_record

    for name in BUILTIN_RECORDS:
        (tmp_path / f"{name}.csv").write_bytes(builtin_data(name))
        a, b = builtin_record(name), read_csv_record(tmp_path / f"{name}.csv")
        assert np.array_equal(a.t, b.t) and np.array_equal(a.accel, b.accel)
