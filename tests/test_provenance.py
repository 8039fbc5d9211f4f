"""Results you can trust: reuse only what the same parameters and code computed, one row per
configured run, names from the current config, counts of what was done."""

import json

import pandas as pd
import pytest
from helpers import indicators, invoke, last_line, write

from rths.columns import MEASUREMENT_COLUMNS
from rths.results import store
from rths.run import execute as execute_mod
from rths.run.study import run_study
from rths.study import load_study

BASE = """\
study: trust
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
  chirp: {type: chirp, f0_hz: 0.5, f1_hz: 5.0, amplitude_m: 0.005, duration_s: 0.5}
controllers:
  im: {nominal: {paper_table4: 2}}
  proposed: {kp: 2.0}
"""


def numbers(df):
    return df[[c for c in df.columns if c not in MEASUREMENT_COLUMNS]]


@pytest.fixture
def calls(monkeypatch):
    """The run ids the executor computes, in order."""
    seen = []
    real = execute_mod.prepare_run
    monkeypatch.setattr(execute_mod, "prepare_run", lambda run, *a: seen.append(run["run_id"]) or real(run, *a))
    return seen


def test_identical_signals_and_controllers_each_get_their_row(tmp_path, calls):
    cfg = write(tmp_path, """\
        study: twins
        signals:
          a: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
          b: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
        controllers:
          aem_ac: {}
          same: {type: aem_ac, R: 1e-4}
          other: {type: aem_ac, R: 1e-3}
        """)
    res = invoke("validate", cfg)
    assert res.exit_code == 0 and " 6 runs " in res.output, res.output
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 0, res.output
    df = indicators(tmp_path / "out", "twins")
    assert len(df) == 6 and df.run_id.is_unique
    assert sorted(zip(df.signal, df.controller)) == sorted(
        (s, c) for s in "ab" for c in ("aem_ac", "same", "other"))
    # the same computation is done once: the four alike runs are one, R = 1e-3 another
    assert len(calls) == 2
    by = df.set_index(["signal", "controller"])
    cols = ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct"]
    for s, c in [("a", "same"), ("b", "aem_ac"), ("b", "same")]:
        assert (by.loc[(s, c), cols] == by.loc[("a", "aem_ac"), cols]).all()
    assert by.loc[("a", "other"), "j2_nrms_pct"] != by.loc[("a", "aem_ac"), "j2_nrms_pct"]
    assert last_line(res) == "twins: 6 runs: 0 reused, 6 computed, 0 recomputed (stale), 0 failed"
    # every configured run has its own file, and is reused on its own
    assert len(list((tmp_path / "out" / "twins" / "runs").glob("*.json"))) == 6
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert last_line(res) == "twins: 6 runs: 6 reused, 0 computed, 0 recomputed (stale), 0 failed"
    assert len(calls) == 2


def test_renamed_signal_and_controller_show_their_new_names(tmp_path, calls):
    out = tmp_path / "out"
    assert invoke("run", write(tmp_path, BASE), "--out", out, "-q").exit_code == 0
    before = indicators(out, "trust")
    renamed = BASE.replace("sine:", "sine_2hz:").replace("proposed: {kp", "ffpi: {type: proposed, kp")
    res = invoke("run", write(tmp_path, renamed), "--out", out, "-q")
    assert res.exit_code == 0, res.output
    after = indicators(out, "trust")
    assert set(after.signal) == {"sine_2hz", "chirp"} and set(after.controller) == {"im", "ffpi"}
    assert len(after) == 4
    # the renamed runs are other configured runs (3 of 4); the numbers are the same
    assert last_line(res).endswith("4 runs: 1 reused, 3 computed, 0 recomputed (stale), 0 failed")
    pairs = {("sine", "im"): ("sine_2hz", "im"), ("sine", "proposed"): ("sine_2hz", "ffpi"),
             ("chirp", "im"): ("chirp", "im"), ("chirp", "proposed"): ("chirp", "ffpi")}
    b, a = before.set_index(["signal", "controller"]), after.set_index(["signal", "controller"])
    for old, new in pairs.items():
        assert a.loc[new, "j2_nrms_pct"] == b.loc[old, "j2_nrms_pct"]


def test_a_changed_gain_recomputes_only_that_controllers_runs(tmp_path, calls):
    out = tmp_path / "out"
    cfg = write(tmp_path, BASE)
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    before = indicators(out, "trust")
    ids = dict(zip(zip(before.signal, before.controller), before.run_id))
    calls.clear()
    res = invoke("run", cfg, "--out", out, "-q", "--set", "controllers.proposed.kp=1.5")
    assert res.exit_code == 0
    assert last_line(res).endswith("4 runs: 2 reused, 0 computed, 2 recomputed (stale), 0 failed")
    after = indicators(out, "trust")
    assert dict(zip(zip(after.signal, after.controller), after.run_id)) == ids  # ids untouched
    assert sorted(calls) == sorted(ids[(s, "proposed")] for s in ("sine", "chirp"))
    rec = json.loads((out / "trust" / "runs" / f"{ids[('sine', 'proposed')]}.json").read_text())
    assert rec["params"]["controller"]["kp"] == 1.5 and rec["format"] == store.RUN_FORMAT


def test_a_changed_code_fingerprint_recomputes_everything(tmp_path, calls, monkeypatch):
    out = tmp_path / "out"
    cfg = write(tmp_path, BASE)
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    first = indicators(out, "trust")
    calls.clear()
    other = dict(store.code_fingerprint(), sources="0000000000000000")
    monkeypatch.setattr(store, "code_fingerprint", lambda: other)
    res = invoke("run", cfg, "--out", out, "-q")
    assert last_line(res).endswith("4 runs: 0 reused, 0 computed, 4 recomputed (stale), 0 failed")
    assert len(calls) == 4
    pd.testing.assert_frame_equal(numbers(first), numbers(indicators(out, "trust")))
    rec = json.loads(next((out / "trust" / "runs").glob("*.json")).read_text())
    assert rec["code"]["sources"] == "0000000000000000"


def test_the_fingerprint_covers_the_kernels_not_the_cli():
    sources = {rel.as_posix() for rel, _ in store._result_sources(store.Path(store.__file__).parents[1])}
    assert {"blocks/kernels/plant.py", "blocks/compose.py", "blocks/builtin/controllers.py", "controllers.py",
            "indicators.py", "run/execute.py"} <= sources
    assert not any(s.startswith(("commands/", "figures/")) or s == "cli.py" for s in sources)


def test_error_rows_are_retried(tmp_path, monkeypatch):
    out = tmp_path / "out"
    cfg = write(tmp_path, BASE)
    real = execute_mod.prepare_run

    def flaky(p, base_dir, row):
        if p["params"]["controller"]["type"] == "im":
            raise RuntimeError("the rig's pump tripped")
        return real(p, base_dir, row)

    monkeypatch.setattr(execute_mod, "prepare_run", flaky)
    res = invoke("run", cfg, "--out", out, "-q")
    assert res.exit_code == 1 and last_line(res).endswith("0 recomputed (stale), 2 failed")
    df = indicators(out, "trust")
    assert set(df.loc[df.controller == "im", "status"]) == {"error"}
    assert df.loc[df.controller == "im", "message"].str.contains("pump tripped").all()
    monkeypatch.setattr(execute_mod, "prepare_run", real)
    res = invoke("run", cfg, "--out", out, "-q")
    assert last_line(res).endswith("4 runs: 2 reused, 0 computed, 2 recomputed (stale), 0 failed")
    assert set(indicators(out, "trust").status) == {"ok"}


@pytest.mark.parametrize("damage", ["truncate", "garbage", "checksum", "shape", "empty", "binary"])
def test_a_damaged_run_file_is_recomputed_never_trusted(tmp_path, calls, damage):
    out = tmp_path / "out"
    cfg = write(tmp_path, BASE)
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    first = indicators(out, "trust")
    f = out / "trust" / "runs" / f"{first.run_id[0]}.json"
    text = f.read_text()
    if damage == "truncate":
        f.write_text(text[: len(text) // 2])
    elif damage == "garbage":
        f.write_text("{not json")
    elif damage == "checksum":  # a plausible edit of a number
        rec = json.loads(text)
        rec["result"]["j2_nrms_pct"] = 0.001
        f.write_text(json.dumps(rec))
    elif damage == "shape":
        f.write_text(json.dumps([1, 2, 3]))
    elif damage == "empty":
        f.write_text("")
    else:
        f.write_bytes(b"\xff\xfe\x00\x01" * 10)
    calls.clear()
    res = invoke("run", cfg, "--out", out, "-q")
    assert res.exit_code == 0, res.output
    assert calls == [first.run_id[0]]
    assert last_line(res).endswith("4 runs: 3 reused, 0 computed, 1 recomputed (stale), 0 failed")
    assert "unreadable or failed its checksum" in res.output
    pd.testing.assert_frame_equal(numbers(first), numbers(indicators(out, "trust")))


def test_fresh_recomputes_everything(tmp_path, calls):
    out = tmp_path / "out"
    cfg = write(tmp_path, BASE)
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    calls.clear()
    res = invoke("run", cfg, "--out", out, "-q", "--fresh")
    # said as fresh: --fresh reads no stored run, so none of them is "stale"
    assert len(calls) == 4 and last_line(res) == "trust: 4 runs: 0 reused, 4 computed fresh (--fresh), 0 failed"
    assert "stale" not in res.output
    calls.clear()
    res = invoke("run", cfg, "--out", out, "-q")  # and what it stored is reused as any run
    assert calls == [] and last_line(res) == "trust: 4 runs: 4 reused, 0 computed, 0 recomputed (stale), 0 failed"


def test_one_controllers_gain_leaves_the_other_ids_and_adding_one_adds_ids_only(tmp_path):
    base = {r["run_id"] for r in load_study(write(tmp_path, BASE)).runs}
    more = BASE + "  aem_ac: {q: 3}\n"
    ids = {r["run_id"] for r in load_study(write(tmp_path, more, "more.yaml")).runs}
    assert base < ids and len(ids) == 6
    gain = load_study(write(tmp_path, BASE), ["controllers.proposed.ki=0.5"]).runs
    assert {r["run_id"] for r in gain} == base


def test_histories_of_equal_computations_are_each_written(tmp_path):
    cfg = write(tmp_path, """\
        study: twinhist
        save_histories: [b]
        signals:
          a: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
          b: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
        controllers:
          im: {}
        """)
    out = tmp_path / "out"
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    df = indicators(out, "twinhist").set_index("signal")
    hist = out / "twinhist" / "histories"
    assert (hist / f"{df.loc['b', 'run_id']}.parquet").is_file()
    assert not (hist / f"{df.loc['a', 'run_id']}.parquet").exists()
    # histories asked for later, for a stored run without them: that run is computed again
    res = invoke("run", cfg, "--out", out, "-q", "--set", "save_histories=true")
    assert last_line(res).endswith("2 runs: 1 reused, 0 computed, 1 recomputed (stale), 0 failed")
    assert (hist / f"{df.loc['a', 'run_id']}.parquet").is_file()


def test_run_study_counts_and_table_in_config_order(tmp_path):
    study = load_study(write(tmp_path, BASE))
    outcome = run_study(study, tmp_path / "out")
    assert list(zip(outcome.table.signal, outcome.table.controller)) == [
        ("sine", "im"), ("sine", "proposed"), ("chirp", "im"), ("chirp", "proposed")]
    assert (outcome.counts.total, outcome.counts.computed, outcome.counts.reused) == (4, 4, 0)
    meta = json.loads(__import__("pyarrow.parquet", fromlist=["x"]).read_schema(
        tmp_path / "out" / "trust" / "indicators.parquet").metadata[b"rths.code"])
    assert meta == store.code_fingerprint()


@pytest.mark.parametrize("kind", ["file", "under_file", "proc"])
def test_unusable_out_exits_2_before_any_run(tmp_path, kind, calls):
    cfg = write(tmp_path, BASE)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    out = {"file": blocker, "under_file": blocker / "sub", "proc": "/proc/rths-cannot-be-here"}[kind]
    res = invoke("run", cfg, "--out", out, "-q")
    assert res.exit_code == 2 and "nothing was run" in res.output and str(out).split("/")[-1] in res.output
    assert calls == [] and blocker.read_text() == "not a folder"
