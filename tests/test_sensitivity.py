"""``kind: sensitivity``: Sobol indices of an analytic function (Ishigami) through rths's
sampling and analysis, and of a study whose answer is known (a parameter with no effect)."""

import json

import numpy as np
import pandas as pd
import pytest
from helpers import invoke

from rths.robust.sensitivity import saltelli_group, sample_seed, sobol_indices
from rths.robust.settings import SensitivitySpec
from rths.study import load_study


def ishigami(x, a=7.0, b=0.1):
    return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_indices(a=7.0, b=0.1):
    """The closed forms (Ishigami and Homma 1990; Sobol' and Levitan 1999)."""
    v1 = 0.5 * (1 + b * np.pi ** 4 / 5) ** 2
    v2 = a ** 2 / 8
    v13 = b ** 2 * np.pi ** 8 * (1 / 18 - 1 / 50)
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_ishigami_indices_within_tolerance():
    spec = SensitivitySpec.model_validate({"samples": 4096, "params": {
        "x1": {"low": -np.pi, "high": np.pi}, "x2": {"low": -np.pi, "high": np.pi},
        "x3": {"low": -np.pi, "high": np.pi}}})
    keys, rows = saltelli_group(spec, {}, study_seed=11)
    x = np.array(rows)
    assert keys == ["x1", "x2", "x3"] and x.shape == (4096 * 5, 3)
    assert x.min() >= -np.pi and x.max() <= np.pi
    problem = {"num_vars": 3, "names": keys, "bounds": [[-np.pi, np.pi]] * 3}
    s = sobol_indices(problem, ishigami(x), resamples=200, seed=1)
    s1, st = ishigami_indices()  # S1 = 0.314, 0.442, 0; ST = 0.558, 0.442, 0.244
    assert s["S1"] == pytest.approx(s1, abs=0.03)
    assert s["ST"] == pytest.approx(st, abs=0.03)
    assert (s["S1_conf"] > 0).all() and (s["S1_conf"] < 0.1).all()
    # seeded: the same study seed gives the same sample, another seed another one
    assert saltelli_group(spec, {}, 11)[1] == rows
    assert saltelli_group(spec, {}, 12)[1] != rows
    assert sample_seed(11) != sample_seed(12)


SENS = """\
study: sens
kind: sensitivity
seed: 3
signals:
  sine: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1.0, ramp_s: 0.25}
controllers:
  proposed: {kp: 2.0, ki: 1.0}
plant:
  damper: {enabled: false}
sensitivity:
  samples: 8
  indicator: j2_nrms_pct
  params:
    plant.actuator.m: {rel: 0.3}
    plant.damper.i: {low: 0.0, high: 2.0}
"""


def test_a_parameter_without_effect_has_zero_indices(tmp_path):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(SENS)
    study = load_study(cfg)
    assert len(study.runs) == 8 * 4
    res = invoke("run", cfg, "--out", tmp_path / "out")
    assert res.exit_code == 0, res.output
    assert "Sobol indices of j2_nrms_pct" in res.output
    folder = tmp_path / "out" / "sens"
    df = pd.read_parquet(folder / "indicators.parquet")
    assert {"plant.actuator.m", "plant.damper.i"} <= set(df.columns)
    assert df["plant.actuator.m"].between(56, 104).all() and df["plant.damper.i"].between(0, 2).all()
    t = pd.read_parquet(folder / "sensitivity.parquet").set_index("parameter")
    # the damper is disabled: its current changes nothing, so both estimators give exactly zero
    assert t.loc["plant.damper.i", "S1"] == 0.0 and t.loc["plant.damper.i", "ST"] == 0.0
    assert t.loc["plant.actuator.m", "ST"] > 0.5
    assert t.loc["plant.actuator.m", "low"] == pytest.approx(56.0) and t.loc["plant.actuator.m", "high"] == 104.0
    res = invoke("plot", folder)
    assert res.exit_code == 0 and (folder / "figures" / "sobol_sens.png").is_file()
    before = (folder / "sensitivity.parquet").read_bytes()
    assert invoke("run", cfg, "--out", tmp_path / "out", "-q").exit_code == 0
    assert (folder / "sensitivity.parquet").read_bytes() == before


def test_failed_runs_give_no_indices_unless_penalised(tmp_path):
    # a stroke limit below the 5 mm amplitude ends some runs as diverged
    text = SENS.replace("    plant.damper.i: {low: 0.0, high: 2.0}\n",
                        "    plant.stroke_limit: {low: 0.003, high: 0.02}\n")
    cfg = tmp_path / "s.yaml"
    cfg.write_text(text)
    assert invoke("run", cfg, "--out", tmp_path / "a", "-q").exit_code == 1  # runs diverged
    t = pd.read_parquet(tmp_path / "a" / "sens" / "sensitivity.parquet")
    assert (t["n_failed"] > 0).all() and t["S1"].isna().all()
    cfg.write_text(text.replace("  indicator: j2_nrms_pct\n",
                                "  indicator: j2_nrms_pct\n  failure: {penalty: 100.0}\n"))
    assert invoke("run", cfg, "--out", tmp_path / "b", "-q").exit_code == 1  # (penalised)
    t = pd.read_parquet(tmp_path / "b" / "sens" / "sensitivity.parquet").set_index("parameter")
    assert np.isfinite(t["ST"]).all() and t.loc["plant.stroke_limit", "ST"] > 0.5


@pytest.mark.parametrize("old, new, message", [
    ("samples: 8", "samples: 12", "expected a power of 2"),
    ("plant.damper.i: {low: 0.0, high: 2.0}", "plant.damper.enabled: {low: 0.0, high: 2.0}",
     "expected a numeric parameter"),
    ("plant.damper.i: {low: 0.0, high: 2.0}", "plant.damper.i: {low: 2.0, high: 1.0}", "expected low < high"),
])
def test_bad_sensitivity_settings_exit_2(tmp_path, old, new, message):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(SENS.replace(old, new))
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and f"{cfg}:" in res.output and message in res.output, res.output


def test_the_bundled_sensitivity_example_on_a_tiny_sample(tmp_path):
    res = invoke("run", "example:robust/sensitivity", "--out", tmp_path, "-q",
                 "--set", "sensitivity.samples=2", "--set", "vrths.duration_s=1")
    assert res.exit_code == 0, res.output
    t = pd.read_parquet(tmp_path / "sensitivity" / "sensitivity.parquet")
    assert len(t) == 7 and (t["n_runs"] == 2 * 9).all()
    meta = json.loads(__import__("pyarrow.parquet", fromlist=["x"]).read_schema(
        tmp_path / "sensitivity" / "indicators.parquet").metadata[b"rths.config"])
    assert meta["kind"] == "sensitivity"
