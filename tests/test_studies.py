"""Multi-study files, references between studies, selection, grouped summaries, sweep forms."""

import json
import textwrap

import pandas as pd
import pytest
from helpers import invoke

from rths.bundled import example_path
from rths.study import load_studies
from rths.sweep import SweepError, expand_values, sweep_groups, sweep_points

PIPELINE = """\
defaults:
  sample_rate_hz: 1024
studies:
  - study: ident
    kind: identify
    identification:
      signal: {type: chirp, f0_hz: 0.1, f1_hz: 10.0, amplitude_m: 0.005, duration_s: 20}
      orders: [2]
      error_model: {nominal_order: 2}
      delay_test: {duration_s: 5}
  - study: gains
    signals:
      sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 3, ramp_s: 0.5}
    controllers:
      proposed: {nominal: {from: "study:ident", order: 2}, integral: raw}
    sweep:
      zip:
        controllers.proposed.kp: [0.5, 1.0, 2.0]
        controllers.proposed.ki: [0.0, 0.1, 0.0]
    select: {minimize: j3_peak_pct, controller: proposed}
  - study: use
    signals:
      sine: {type: sine, frequency_hz: 1.0, amplitude_m: 0.005, duration_s: 2, ramp_s: 0.5}
    controllers:
      pe: {delay_ms: {from: "study:ident"}}
      proposed:
        nominal: {from: "study:ident", order: 2}
        integral: raw
        kp: {from: "study:gains", selected: controllers.proposed.kp}
        ki: {from: "study:gains", selected: controllers.proposed.ki}
"""


def test_pipeline_of_studies_runs_in_order_and_passes_results_on(tmp_path):
    cfg = tmp_path / "p.yaml"
    cfg.write_text(PIPELINE)
    out = tmp_path / "out"
    # before anything ran, validation uses placeholders for the later studies
    studies = load_studies(cfg, out_dir=out)
    assert [s.name for s in studies] == ["ident", "gains", "use"]
    assert [s.deferred for s in studies] == [False, True, True]
    res = invoke("run", cfg, "--out", out, "-q")
    assert res.exit_code == 0, res.output
    sel = json.loads((out / "gains" / "selection.json").read_text())
    g = pd.read_parquet(out / "gains" / "indicators.parquet")
    best = g.loc[g.j3_peak_pct.idxmin()]
    assert sel["axes"] == {"controllers.proposed.kp": best["controllers.proposed.kp"],
                           "controllers.proposed.ki": best["controllers.proposed.ki"]}
    summary = json.loads((out / "ident" / "summary.json").read_text())
    models = pd.read_parquet(out / "ident" / "nominal_models.parquet")
    use = load_studies(cfg, out_dir=out, only=2)[0]
    assert not use.deferred
    params = {r["controller"]: r["params"]["controller"] for r in use.runs}
    assert params["pe"]["delay_ms"] == summary["pe_delay_ms"]
    assert params["proposed"]["kp"] == sel["axes"]["controllers.proposed.kp"]
    assert params["proposed"]["nominal"]["denominator"] == list(models.denominator[0])
    df = pd.read_parquet(out / "use" / "indicators.parquet")
    assert (df.status == "ok").all() and len(df) == 2


def test_unknown_earlier_study_is_an_error(tmp_path):
    cfg = tmp_path / "p.yaml"
    cfg.write_text(PIPELINE.replace('"study:gains"', '"study:later"'))
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and "no earlier study named 'later'" in res.output


def test_multi_study_errors_name_the_study_lines(tmp_path):
    cfg = tmp_path / "p.yaml"
    cfg.write_text(PIPELINE.replace("frequency_hz: 1.0", "frequency_hz: -1.0"))
    res = invoke("validate", cfg)
    assert res.exit_code == 2
    line = PIPELINE.splitlines().index([ln for ln in PIPELINE.splitlines() if "frequency_hz: 1.0" in ln][0]) + 1
    assert f"{cfg}:{line}: signals.sine.frequency_hz" in res.output


def test_grouped_summary_is_mean_and_std_over_signals(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(textwrap.dedent("""\
        study: grouped
        signals:
          a: {type: sine, frequency_hz: 1.0, amplitude_m: 0.005, duration_s: 2}
          b: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 2}
          c: {type: chirp, f0_hz: 0.5, f1_hz: 4.0, amplitude_m: 0.005, duration_s: 2}
        controllers:
          im: {}
          aem_ac: {}
        sweep:
          controllers.aem_ac.q: [2, 4]
        """))
    assert invoke("run", cfg, "--out", tmp_path / "out", "-q").exit_code == 0
    df = pd.read_parquet(tmp_path / "out" / "grouped" / "indicators.parquet")
    sm = pd.read_parquet(tmp_path / "out" / "grouped" / "summary.parquet")
    assert len(sm) == 3  # im, aem_ac q=2, aem_ac q=4
    q4 = sm[(sm.controller == "aem_ac") & (sm["controllers.aem_ac.q"] == 4)].iloc[0]
    rows = df[(df.controller == "aem_ac") & (df["controllers.aem_ac.q"] == 4)]
    assert q4.n_runs == 3 and q4.n_ok == 3
    assert q4.j2_nrms_pct_mean == pytest.approx(rows.j2_nrms_pct.mean(), rel=1e-12)
    assert q4.j2_nrms_pct_std == pytest.approx(rows.j2_nrms_pct.std(ddof=1), rel=1e-12)


def test_sweep_forms():
    assert expand_values("k", {"start": 0.1, "stop": 0.5, "step": 0.1}) == [0.1, 0.2, 0.3, 0.4, 0.5]
    assert expand_values("k", {"start": 2, "stop": 5, "step": 1}) == [2, 3, 4, 5]
    assert expand_values("k", {"start": 1.0, "stop": 0.0, "step": -0.5}) == [1.0, 0.5, 0.0]
    with pytest.raises(SweepError, match="never goes"):
        expand_values("k", {"start": 0, "stop": 1, "step": -1})
    with pytest.raises(SweepError, match="non-empty"):
        expand_values("k", [])
    sweep = {"a": [1, 2], "zip": {"b": [10, 20, 30], "c": ["x", "y", "z"]}}
    assert [keys for keys, _ in sweep_groups(sweep)] == [["a"], ["b", "c"]]
    points = list(sweep_points(sweep))
    assert len(points) == 6 and points[0] == [("a", 1), ("b", 10), ("c", "x")]
    assert points[-1] == [("a", 2), ("b", 30), ("c", "z")]
    with pytest.raises(SweepError, match="equally long"):
        sweep_groups({"zip": {"b": [1, 2], "c": [1]}})


def test_paper_prescribed_config_runs(tmp_path):
    res = invoke("run", "example:paper/prescribed", "--out", tmp_path, "-q")
    assert res.exit_code == 0, res.output
    df = pd.read_parquet(tmp_path / "prescribed" / "indicators.parquet")
    assert len(df) == 9 and (df.status == "ok").all()
    for _, part in df.groupby("signal"):
        j2 = part.set_index("controller").j2_nrms_pct
        assert j2["im"] > j2["aem_ac"] > j2["proposed"]


def test_paper_experiments_config_validates():
    res = invoke("validate", example_path("paper/experiments"))
    assert res.exit_code == 0, res.output
    assert "75 runs" in res.output and "20 runs" in res.output and "10 runs" in res.output
