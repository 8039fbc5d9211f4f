"""``rths check``: results against the stored baseline (``--baseline example:baseline``, shipped as package data in
rths/data/baselines/baseline/: the results of example:baseline, i.e. rths/examples/baseline.yaml).

The command is exercised through a local typer app with ``register(app)`` (the main CLI wires it
separately). A perturbed controller gain changes the run ids of the ``proposed`` runs only; the
check pairs each with its baseline run on the identifying columns (study, signal, controller,
record, pga_g, sweep axes) and fails it as "parameters changed", naming the parameter.
"""

import json
import math
import shutil
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import ROOT, group_app, invoke

from rths.bundled import example_path
from rths.commands.check import register as register_check
from rths.results import check as chk

CONFIG = example_path("baseline")
STORED = ROOT / "rths" / "data" / "baselines" / "baseline"
STUDIES = ("baseline", "baseline_vrths")
ONE_SAMPLE_MS = 1000 / 1024


APP = group_app(register_check, add_completion=False)


def check(*args):
    return invoke("check", *args, app=APP)


def closing(res):
    last = res.output.rstrip("\n").splitlines()[-1]
    assert chk.CLOSING_LINE.match(last), res.output
    return last


def run_config(out, *sets):
    args = ["run", str(CONFIG), "--out", str(out), "-q"]
    for s in sets:
        args += ["--set", s]
    res = invoke(*args)
    assert res.exit_code == 0, res.output


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """example:baseline run now (the results CI compares with the stored baseline)."""
    out = tmp_path_factory.mktemp("fresh")
    run_config(out)
    return out


@pytest.fixture
def results(fresh, tmp_path):
    """A copy of the fresh results to edit."""
    dst = tmp_path / "results"
    shutil.copytree(fresh, dst)
    return dst


@pytest.fixture
def base(fresh, tmp_path):
    """A baseline made from the fresh results with --update."""
    dst = tmp_path / "base"
    res = check(fresh, "--baseline", dst, "--update")
    assert res.exit_code == 0, res.output
    return dst


def edit(study_dir: Path, fn):
    """Rewrite study_dir/indicators.parquet through fn(df) -> df, keeping the schema metadata."""
    f = study_dir / "indicators.parquet"
    table = pq.read_table(f)
    df = fn(table.to_pandas())
    pq.write_table(pa.Table.from_pandas(df, preserve_index=False).replace_schema_metadata(table.schema.metadata), f)


def n_rows(root):
    return sum(len(pd.read_parquet(root / s / "indicators.parquet")) for s in STUDIES)


def row_index(df, signal, controller):
    idx = df.index[(df["signal"] == signal) & (df["controller"] == controller)]
    assert len(idx) == 1
    return idx[0]


# ----------------------------------------------------------------------------------------------
# (a) the CI regression check


def test_baseline_subset_passes_against_stored_baseline(fresh):
    from rths.study import load_studies

    for s in STUDIES:
        assert (STORED / s / "indicators.parquet").is_file() and (STORED / s / "summary.parquet").is_file()
        ids = pd.read_parquet(STORED / s / "indicators.parquet")["run_id"]
        assert all((STORED / s / "runs" / f"{i}.json").is_file() for i in ids)
    expected = sum(len(st.runs) for st in load_studies(CONFIG))
    assert n_rows(STORED) == expected == 16
    res = check(fresh, "--baseline", STORED)
    assert res.exit_code == 0, res.output
    assert closing(res) == f"{expected} passed, 0 failed"
    assert "Traceback" not in res.output


def test_the_shipped_baseline_is_example_baseline_and_package_data(fresh):
    import tomllib

    from rths.bundled import baseline_names, resolve_baseline

    assert baseline_names() == ["baseline"] and resolve_baseline("example:baseline") == STORED
    res = check(fresh, "--baseline", "example:baseline")
    assert res.exit_code == 0, res.output
    assert closing(res) == "16 passed, 0 failed"
    # a wheel holds what package-data names: every file of the baseline must match a pattern
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["rths"]
    pkg = ROOT / "rths"
    shipped = {p for pattern in patterns for p in pkg.glob(pattern) if p.is_file()}
    files = {p for p in STORED.parent.rglob("*") if p.is_file()}
    assert len(files) == 21 and files <= shipped, sorted(map(str, files - shipped))


def test_example_baselines_are_read_only_and_named(fresh, tmp_path):
    res = check(fresh, "--baseline", "example:baseline", "--update")
    assert res.exit_code == 2 and "rths/data/baselines/baseline" in res.output, res.output
    res = check(fresh, "--baseline", "example:quickstart")
    assert res.exit_code == 2 and "expected example:baseline" in res.output, res.output
    assert "Traceback" not in res.output


@pytest.mark.slow
def test_the_readme_check_example_runs_from_any_folder(tmp_path):
    """The README's line, as written but for the /tmp/bl folder, from an empty folder with the
    installed `rths` command: it needs nothing of the clone."""
    import os
    import re
    import subprocess
    import sys

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    lines = re.findall(r"^rths run example:baseline --out /tmp/bl -q && rths check /tmp/bl --baseline \S+$", readme,
                       re.M)
    assert lines == ["rths run example:baseline --out /tmp/bl -q && rths check /tmp/bl --baseline example:baseline"]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    command = lines[0].replace("/tmp/bl", str(tmp_path / "bl"))
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    res = subprocess.run(["bash", "-c", command], cwd=elsewhere, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stdout.rstrip("\n").splitlines()[-1] == "16 passed, 0 failed"
    assert not any(elsewhere.iterdir())  # nothing written where it ran


def test_report_api_on_identical_results(fresh):
    report = chk.check_results(fresh, STORED)
    assert report.ok and report.passed == 16 and report.failed == 0
    assert {name for name, in_r, in_b in report.studies if in_r and in_b} == set(STUDIES)
    r = report.runs[0]
    assert r.kind == chk.PASS and r.sample_rate_hz == 1024.0
    j1 = next(c for c in r.columns if c.column == "j1_delay_ms")
    assert j1.atol == ONE_SAMPLE_MS and j1.rtol == 0
    j2 = next(c for c in r.columns if c.column == "j2_nrms_pct")
    assert (j2.rtol, j2.atol) == (chk.DEFAULT_RTOL, chk.DEFAULT_ATOL) == (1e-6, 1e-9)


# ----------------------------------------------------------------------------------------------
# (b) a changed parameter, a changed indicator


def test_changed_gain_fails_as_parameters_changed_on_the_proposed_runs(results):
    run_config(results, "controllers.proposed.kp=2.2")  # resumes: only the proposed runs are stale
    res = check(results, "--baseline", STORED)
    assert res.exit_code == 1, res.output
    assert closing(res) == "13 passed, 3 failed"
    report = chk.check_results(results, STORED)
    bad = [r for r in report.runs if not r.passed]
    assert {r.kind for r in bad} == {chk.CHANGED}
    assert sorted((r.study, r.case["signal"]) for r in bad) == [
        ("baseline", "chirp"), ("baseline", "sine_2hz"), ("baseline_vrths", "syn@0.4g")]
    assert all(r.case["controller"] == "proposed" for r in bad)
    for r in bad:
        assert r.run_id == r.baseline_run_id  # the same configured run, with another gain
        assert r.run_id in res.output
        assert "controller.kp: 2.0 -> 2.2" in r.details[0]
    assert "parameters changed" in res.output and "controller.kp" in res.output  # the table may wrap the detail


def test_perturbed_indicator_fails_naming_the_column(results):
    df = pd.read_parquet(results / "baseline" / "indicators.parquet")
    i = row_index(df, "chirp", "im")
    rid = df.loc[i, "run_id"]

    def bump(d):
        d.loc[i, "j3_peak_pct"] *= 1 + 1e-4
        return d

    edit(results / "baseline", bump)
    res = check(results, "--baseline", STORED)
    assert res.exit_code == 1, res.output
    assert closing(res) == "15 passed, 1 failed"
    assert "j3_peak_pct" in res.output and rid in res.output and "outside tolerance" in res.output
    (bad,) = [r for r in chk.check_results(results, STORED).runs if not r.passed]
    assert bad.kind == chk.TOLERANCE and bad.run_id == rid and bad.worst.column == "j3_peak_pct"
    assert bad.worst.ratio == pytest.approx(1e-4 * df.loc[i, "j3_peak_pct"] / (1e-9 + 1e-6 * df.loc[i, "j3_peak_pct"]),
                                            rel=1e-6)


def test_perturbation_inside_the_tolerance_passes(results):
    edit(results / "baseline", lambda d: d.assign(j2_nrms_pct=d["j2_nrms_pct"] * (1 + 1e-8)))
    res = check(results, "--baseline", STORED)
    assert res.exit_code == 0, res.output
    assert closing(res) == "16 passed, 0 failed"
    assert "largest deviation" in res.output


def test_rtol_atol_and_per_column_tolerances(results):
    def bump(d):
        d.loc[0, "j2_nrms_pct"] *= 1 + 1e-4
        d.loc[1, "j1_delay_ms"] += 2 * ONE_SAMPLE_MS
        return d

    edit(results / "baseline", bump)
    assert check(results, "--baseline", STORED).exit_code == 1
    # --rtol widens J2 but not J1
    res = check(results, "--baseline", STORED, "--rtol", "1e-3")
    assert res.exit_code == 1 and closing(res) == "15 passed, 1 failed" and "j1_delay_ms" in res.output
    res = check(results, "--baseline", STORED, "--rtol", "1e-3", "--tol", "j1_delay_ms=0,2.0")
    assert res.exit_code == 0, res.output
    res = check(results, "--baseline", STORED, "--atol", "1", "--tol", "j1*=0,2")
    assert res.exit_code == 0, res.output
    res = check(results, "--baseline", STORED, "--tol", "j2_nrms_pct=1e-3", "--tol", "j1_delay_ms=0,2")
    assert res.exit_code == 0, res.output
    res = check(results, "--baseline", STORED, "--tol", "j3_peak_pct=1e-3", "--tol", "j1_delay_ms=0,2")
    assert res.exit_code == 1 and "j2_nrms_pct" in res.output


# ----------------------------------------------------------------------------------------------
# (c) J1 within one controller sample


@pytest.mark.parametrize("samples, code", [(1, 0), (-1, 0), (2, 1), (-2, 1)])
def test_j1_shift_of_one_sample_passes_two_fail(results, samples, code):
    df = pd.read_parquet(results / "baseline" / "indicators.parquet")
    i = row_index(df, "sine_2hz", "none")

    def shift(d):
        d.loc[i, "j1_delay_ms"] += samples * ONE_SAMPLE_MS
        return d

    edit(results / "baseline", shift)
    res = check(results, "--baseline", STORED)
    assert res.exit_code == code, res.output
    if code:
        assert closing(res) == "15 passed, 1 failed"
        assert "j1_delay_ms" in res.output and df.loc[i, "run_id"] in res.output
    else:
        assert closing(res) == "16 passed, 0 failed"


def _row(i, fs=1024.0, **kw):
    row = {"run_id": f"{i:016x}", "study": "syn", "signal": f"s{i}", "controller": "im", "status": "ok",
           "j1_delay_ms": 2 * 1000 / fs, "j2_nrms_pct": 1.0 + i, "j3_peak_pct": 2.0, "ate_max_mm": 0.1,
           "fail_time_s": math.nan, "message": "", "wall_s": 0.1, "kernel_s": 0.01}
    row.update(kw)
    return row


def make_study(folder: Path, rows, fs=1024.0, runs_json=True, meta_fs=True, params=None):
    folder.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(pd.DataFrame(rows), preserve_index=False)
    if meta_fs:
        table = table.replace_schema_metadata({"rths.config": json.dumps({"study": "syn", "sample_rate_hz": fs})})
    pq.write_table(table, folder / "indicators.parquet")
    if runs_json:
        (folder / "runs").mkdir(exist_ok=True)
        for r in rows:
            p = {"sample_rate_hz": fs, "signal": {"name": r["signal"]}, "controller": {"type": r["controller"]}}
            if params:
                p = params(r, p)
            record = {"rths_version": "0", "row": r, "params": p}
            (folder / "runs" / f"{r['run_id']}.json").write_text(json.dumps(record))
    return folder


@pytest.mark.parametrize("source", ["runs_json", "metadata", "default"])
def test_j1_tolerance_is_one_sample_of_the_runs_rate(tmp_path, source):
    fs = 512.0
    opts = {"runs_json": source == "runs_json", "meta_fs": source == "metadata"}
    rows = [_row(0, fs), _row(1, fs)]
    make_study(tmp_path / "base" / "syn", rows, fs, **opts)
    one = [dict(rows[0], j1_delay_ms=rows[0]["j1_delay_ms"] + 1000 / fs), rows[1]]
    make_study(tmp_path / "one" / "syn", one, fs, **opts)
    two = [dict(rows[0], j1_delay_ms=rows[0]["j1_delay_ms"] + 2000 / fs), rows[1]]
    make_study(tmp_path / "two" / "syn", two, fs, **opts)
    report = chk.check_results(tmp_path / "one", tmp_path / "base")
    assert report.runs[0].sample_rate_hz == (512.0 if source != "default" else 1024.0)
    assert report.ok == (source != "default")  # 1000/512 ms is two samples at the default 1024 Hz
    assert not chk.check_results(tmp_path / "two", tmp_path / "base").ok


# ----------------------------------------------------------------------------------------------
# (d) new, missing, status changes, NaN


def test_new_missing_status_and_nan_are_reported(results, base):
    df = pd.read_parquet(results / "baseline" / "indicators.parquet")
    gone = df.loc[row_index(df, "chirp", "pe"), "run_id"]
    div = df.loc[row_index(df, "sine_2hz", "im"), "run_id"]
    nan_res = df.loc[row_index(df, "chirp", "none"), "run_id"]
    nan_base = df.loc[row_index(df, "sine_2hz", "kf_adc"), "run_id"]

    def results_edit(d):
        extra = d.iloc[[0]].copy()
        extra["run_id"], extra["signal"] = "feedfacefeedface", "extra_signal"
        d = pd.concat([d[d.run_id != gone], extra], ignore_index=True)
        k = d.index[d.run_id == div][0]
        d.loc[k, ["status", "message", "fail_time_s"]] = ["diverged", "piston beyond the stroke limit", 1.5]
        d.loc[k, ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct", "ate_max_mm", "ate_mean_mm"]] = math.nan
        d.loc[d.run_id == nan_res, "j2_nrms_pct"] = math.nan
        return d

    def base_edit(d):
        d.loc[d.run_id == nan_base, "ate_mean_mm"] = math.nan
        return d

    edit(results / "baseline", results_edit)
    edit(base / "baseline", base_edit)
    res = check(results, "--baseline", base)
    assert res.exit_code == 1, res.output
    assert closing(res) == "12 passed, 5 failed"
    kinds = {(r.run_id or r.baseline_run_id): r.kind for r in chk.check_results(results, base).runs if not r.passed}
    assert kinds == {gone: chk.MISSING, "feedfacefeedface": chk.NEW, div: chk.STATUS, nan_res: chk.NAN,
                     nan_base: chk.NAN}
    for word in (gone, "missing", "feedfacefeedface", "new", div, "status changed", "diverged", "stroke limit",
                 nan_res, nan_base, "NaN mismatch", "j2_nrms_pct", "ate_mean_mm"):
        assert word in res.output, word
    # worst first: the structural failures lead, status first
    first = res.output.split("worst offenders")[1]
    assert first.index(div) < first.index(gone) < first.index("feedfacefeedface")


def test_study_in_only_one_side_is_new_or_missing(results, base):
    shutil.rmtree(results / "baseline_vrths")
    shutil.copytree(results / "baseline", results / "other")
    res = check(results, "--baseline", base)
    assert res.exit_code == 1
    report = chk.check_results(results, base)
    missing, new = report.by_kind(chk.MISSING), report.by_kind(chk.NEW)
    assert len(missing) == 2 and {r.study for r in missing} == {"baseline_vrths"}
    assert len(new) == 14 and {r.study for r in new} == {"other"}
    assert closing(res) == "14 passed, 16 failed"
    assert "in the baseline only" in res.output and "in the results only" in res.output
    # a study folder against a root: that study only
    res = check(results / "baseline", "--baseline", base)
    assert res.exit_code == 0 and closing(res) == "14 passed, 0 failed"
    res = check(results / "baseline", "--baseline", base / "baseline")
    assert res.exit_code == 0 and closing(res) == "14 passed, 0 failed"


def test_diverged_in_both_passes_but_is_noted(tmp_path):
    rows = [_row(0), _row(1, status="diverged", j1_delay_ms=math.nan, j2_nrms_pct=math.nan, j3_peak_pct=math.nan,
                           ate_max_mm=math.nan, fail_time_s=1.0, message="stroke")]
    make_study(tmp_path / "base" / "syn", rows)
    make_study(tmp_path / "same" / "syn", rows)
    res = check(tmp_path / "same", "--baseline", tmp_path / "base")
    assert res.exit_code == 0 and closing(res) == "2 passed, 0 failed"
    assert "not ok" in res.output and rows[1]["run_id"] in res.output
    recovered = [rows[0], _row(1)]
    make_study(tmp_path / "ok" / "syn", recovered)
    res = check(tmp_path / "ok", "--baseline", tmp_path / "base")
    assert res.exit_code == 1 and closing(res) == "1 passed, 1 failed" and "status changed" in res.output


def test_runs_pair_on_id_then_identifying_columns_and_name_changed_parameters(tmp_path):
    rows = [_row(0), _row(1)]
    make_study(tmp_path / "base" / "syn", rows)
    # another id (another rths version), same case: paired on the identifying columns
    other = [rows[0], dict(rows[1], run_id="00000000000000ff")]
    make_study(tmp_path / "rehash" / "syn", other)
    report = chk.check_results(tmp_path / "rehash", tmp_path / "base")
    assert report.ok and not report.notes
    # same run_id, renamed controller: matched on run_id, with a note
    renamed = [rows[0], dict(rows[1], controller="im2")]
    make_study(tmp_path / "renamed" / "syn", renamed, runs_json=False)
    report = chk.check_results(tmp_path / "renamed", tmp_path / "base")
    assert report.ok and any("controller: im -> im2" in n for n in report.notes)
    # same run, other parameters, same indicators: passes with a note naming them
    spaced = lambda r, p: dict(p, controller={"type": "im", "spacing": 5}) if r["run_id"].endswith("1") else p  # noqa: E731
    make_study(tmp_path / "base5" / "syn", rows, params=lambda r, p: dict(p, controller={"type": "im", "spacing": 1}))
    make_study(tmp_path / "same" / "syn", rows, params=spaced)
    report = chk.check_results(tmp_path / "same", tmp_path / "base5")
    assert report.ok and any("controller.spacing: 1 -> 5" in n for n in report.notes)
    # ... and with indicators that moved: fails as parameters changed, naming them
    moved = [rows[0], dict(rows[1], j2_nrms_pct=rows[1]["j2_nrms_pct"] * 1.1)]
    make_study(tmp_path / "changed" / "syn", moved, params=spaced)
    report = chk.check_results(tmp_path / "changed", tmp_path / "base5")
    (bad,) = [r for r in report.runs if not r.passed]
    assert bad.kind == chk.CHANGED and any("controller.spacing: 1 -> 5" in d for d in bad.details)
    # a key that only one side gives (another version's defaults) is no difference
    make_study(tmp_path / "extra" / "syn", moved,
               params=lambda r, p: dict(p, controller={"type": "im", "spacing": 1, "new_option": 3}))
    report = chk.check_results(tmp_path / "extra", tmp_path / "base5")
    (bad,) = [r for r in report.runs if not r.passed]
    assert bad.kind == chk.TOLERANCE


def test_worst_offenders_first_and_at_most_20(tmp_path):
    rows = [_row(i) for i in range(25)]
    make_study(tmp_path / "base" / "syn", rows)
    make_study(tmp_path / "res" / "syn", [dict(r, j2_nrms_pct=r["j2_nrms_pct"] * (1 + 1e-5 * (i + 1)))
                                          for i, r in enumerate(rows)])
    report = chk.check_results(tmp_path / "res", tmp_path / "base")
    worst = report.offenders()
    assert len(worst) == 20 and len(report.offenders(None)) == 25
    scores = [r.score for r in worst]
    assert scores == sorted(scores, reverse=True) and worst[0].run_id == rows[24]["run_id"]
    res = check(tmp_path / "res", "--baseline", tmp_path / "base")
    assert res.exit_code == 1 and closing(res) == "0 passed, 25 failed"
    assert "and 5 more failed runs" in res.output
    assert rows[24]["run_id"] in res.output and rows[0]["run_id"] not in res.output


# ----------------------------------------------------------------------------------------------
# (e) bad input


def test_bad_input_exits_2_naming_the_path(tmp_path, fresh):
    empty = tmp_path / "empty"
    empty.mkdir()
    corrupt = tmp_path / "corrupt" / "s"
    corrupt.mkdir(parents=True)
    (corrupt / "indicators.parquet").write_bytes(b"this is not parquet")
    foreign = tmp_path / "foreign" / "s"
    foreign.mkdir(parents=True)
    pd.DataFrame({"a": [1.0]}).to_parquet(foreign / "indicators.parquet")
    cases = [
        ((tmp_path / "nowhere", "--baseline", STORED), tmp_path / "nowhere"),
        ((fresh, "--baseline", tmp_path / "nobase"), tmp_path / "nobase"),
        ((empty, "--baseline", STORED), empty),
        ((fresh, "--baseline", empty), empty),
        ((corrupt.parent, "--baseline", STORED), corrupt / "indicators.parquet"),
        ((fresh, "--baseline", corrupt), corrupt / "indicators.parquet"),
        ((foreign, "--baseline", STORED), foreign / "indicators.parquet"),
        ((corrupt, "--baseline", tmp_path / "newbase", "--update"), corrupt / "indicators.parquet"),
        ((tmp_path / "nowhere", "--baseline", tmp_path / "newbase", "--update"), tmp_path / "nowhere"),
    ]
    for args, path in cases:
        res = check(*args)
        assert res.exit_code == 2, (args, res.output)
        assert str(path) in res.output, (args, res.output)
        assert "Traceback" not in res.output
    assert not (tmp_path / "newbase").exists()
    for opts in (["--tol", "j2_nrms_pct"], ["--tol", "j2_nrms_pct=abc"], ["--tol", "nosuch_col=1e-3"],
                 ["--rtol", "-1"], ["--tol", "j2_nrms_pct=-1"]):
        res = check(fresh, "--baseline", STORED, *opts)
        assert res.exit_code == 2, (opts, res.output)
        assert "Traceback" not in res.output
    res = check(fresh)  # --baseline is required
    assert res.exit_code == 2


# ----------------------------------------------------------------------------------------------
# (f) --update


def test_update_writes_the_baseline_and_a_check_then_passes(results, tmp_path):
    new = tmp_path / "new_baseline"
    res = check(results, "--baseline", new, "--update")
    assert res.exit_code == 0, res.output
    assert "wrote" in res.output and str(new) in res.output
    for s in STUDIES:
        ids = pd.read_parquet(new / s / "indicators.parquet")["run_id"]
        assert (new / s / "summary.parquet").is_file()
        assert sorted(p.stem for p in (new / s / "runs").glob("*.json")) == sorted(ids)
        assert pq.read_schema(new / s / "indicators.parquet").metadata[b"rths.config"]
    res = check(results, "--baseline", new)
    assert res.exit_code == 0 and closing(res) == "16 passed, 0 failed"
    # an intended change: fails against the old baseline, passes after --update (stale run files go)
    run_config(results, "controllers.proposed.kp=2.2")
    assert check(results, "--baseline", new).exit_code == 1
    assert check(results, "--baseline", new, "--update").exit_code == 0
    res = check(results, "--baseline", new)
    assert res.exit_code == 0 and closing(res) == "16 passed, 0 failed"
    ids = set(pd.read_parquet(new / "baseline" / "indicators.parquet")["run_id"])
    assert {p.stem for p in (new / "baseline" / "runs").glob("*.json")} == ids


def test_update_into_a_study_folder(results, tmp_path):
    dst = tmp_path / "one"
    assert check(results / "baseline", "--baseline", dst, "--update").exit_code == 0
    assert (dst / "baseline" / "indicators.parquet").is_file()  # a new folder is a root
    study = dst / "baseline"
    (study / "runs" / "stale.json").write_text("{}")
    assert check(results / "baseline", "--baseline", study, "--update").exit_code == 0  # a study folder: in place
    assert not (study / "runs" / "stale.json").exists() and not (study / "baseline").exists()
    res = check(results, "--baseline", study, "--update")  # two studies into one study folder
    assert res.exit_code == 2 and str(study) in res.output
    res = check(results / "baseline", "--baseline", study)
    assert res.exit_code == 0 and closing(res) == "14 passed, 0 failed"

