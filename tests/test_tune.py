"""``rths tune``: the objective by hand, every optimiser seeded and reproducible, resume after
SIGKILL equal to an uninterrupted tune, best values taken by a later study, bad input."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT, invoke, rths_process, write

from rths.robust.settings import ObjectiveSpec, ParamRange
from rths.robust.tune import objective_of
from rths.study import load_studies, load_study

TUNE = """\
study: tiny_tune
kind: tune
seed: 4
signals:
  sine: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1.0, ramp_s: 0.25}
controllers:
  proposed: {kp: 2.0, ki: 1.0, R: 1.0e-4}
perturb:
  samples: 3
  params:
    plant.actuator.m: {dist: normal, rel_std: 0.1}
    plant.damper.i: {dist: uniform, low: 0.0, high: 1.0}
tune:
  controller: proposed
  params:
    kp: {low: 0.0, high: 5.0}
    ki: {low: 0.0, high: 10.0}
    R: {low: 1.0e-7, high: 1.0e-2, log: true}
  objective: {indicator: j2_nrms_pct, statistic: mean, bootstrap: 200}
  optimiser: {name: optuna-tpe, trials: 8, seed: 1, startup_trials: 4}
"""


def tune(cfg, out, *extra):
    res = invoke("tune", cfg, "--out", out, *extra)
    assert res.exit_code == 0, res.output
    return res


def trials(out, study="tiny_tune"):
    return pd.read_parquet(Path(out) / study / "trials.parquet")


def same_trials(a, b):
    cols = [c for c in a.columns if c != "wall_s"]  # a measurement, like the runs' timings
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)


# ----------------------------------------------------------------------------------------------
# the objective


def _rows(values, statuses=None, seeds=(1, 2, 3), cases=("a", "b")):
    statuses = statuses or ["ok"] * len(values)
    it = iter(zip(values, statuses))
    rows = []
    for s in seeds:
        for c in cases:
            v, st = next(it)
            rows.append({"signal": c, "status": st, "j2_nrms_pct": v if st == "ok" else np.nan,
                         "axes": {"seed": s, "plant.actuator.m": 80.0 + s, "controllers.p.kp": 1.0}})
    return rows


def test_objective_statistics_and_failures_by_hand():
    rows = _rows([1.0, 2.0, 3.0, 4.0, 5.0, 6.0], ["ok", "ok", "diverged", "ok", "ok", "error"])
    keys = (("controllers.p.kp",), ["plant.actuator.m"])
    mean_pen = ObjectiveSpec(statistic="mean", failure={"penalty": 100.0}, bootstrap=50)
    value, lo, hi, counts = objective_of(rows, mean_pen, *keys)
    assert value == pytest.approx((1 + 2 + 100 + 4 + 5 + 100) / 6)  # a failure is never dropped
    assert counts == {"n_runs": 6, "n_failed": 2, "n_diverged": 1, "n_error": 1}
    assert lo <= value <= hi
    value, lo, hi, _ = objective_of(rows, ObjectiveSpec(statistic="mean", bootstrap=50), *keys)
    assert value == np.inf  # failure: inf (the default)
    value, *_ = objective_of(rows, ObjectiveSpec(statistic="max", failure={"penalty": 50.0}, bootstrap=50), *keys)
    assert value == 50.0
    ok = _rows([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    value, *_ = objective_of(ok, ObjectiveSpec(statistic="quantile", q=0.9, bootstrap=50), *keys)
    assert value == pytest.approx(np.quantile([1, 2, 3, 4, 5, 6], 0.9))
    # the interval resamples whole plant samples: with equal samples it has no width
    same = _rows([1.0, 2.0, 1.0, 2.0, 1.0, 2.0])
    assert objective_of(same, ObjectiveSpec(bootstrap=50), *keys)[:3] == (1.5, 1.5, 1.5)


def test_unit_cube_mapping():
    assert ParamRange(low=1e-6, high=1e-2, log=True).from_unit(0.5) == pytest.approx(1e-4)
    assert ParamRange(low=0.0, high=4.0).from_unit(0.25) == 1.0
    c = ParamRange(choices=[2, 3, 4, 5])
    assert [c.from_unit(u) for u in (0.0, 0.24, 0.25, 0.99, 1.0)] == [2, 2, 3, 5, 5]


# ----------------------------------------------------------------------------------------------
# tunes


def test_tune_writes_trials_best_and_a_selection_a_later_study_reads(tmp_path):
    cfg = write(tmp_path, TUNE)
    res = tune(cfg, tmp_path / "out")
    assert "baseline (configured)" in res.output and "best" in res.output
    t = trials(tmp_path / "out")
    assert list(t["trial"]) == list(range(-1, 8)) and t["role"].iloc[0] == "baseline"
    assert list(t.columns[3:6]) == ["kp", "ki", "R"]
    assert (t["n_runs"] == 3).all() and (t["status"] == "ok").all()
    assert t.iloc[0][["kp", "ki", "R"]].tolist() == [2.0, 1.0, 1e-4]
    assert ((t["objective_lo"] <= t["objective"]) & (t["objective"] <= t["objective_hi"])).all()
    assert t["kp"].between(0, 5).all() and t["R"].between(1e-7, 1e-2).all()
    best = json.loads((tmp_path / "out" / "tiny_tune" / "best.json").read_text())
    trial_rows = t[t.role == "trial"]
    assert best["best"]["objective"] == trial_rows["objective"].min()
    assert best["best"]["trial"] == int(trial_rows.loc[trial_rows["objective"].idxmin(), "trial"])
    assert best["baseline"]["objective"] == t["objective"].iloc[0]
    assert set(best["axes"]) == {"controllers.proposed.kp", "controllers.proposed.ki", "controllers.proposed.R"}
    # every run of every trial is stored: a tune is a set of runs
    assert len(list((tmp_path / "out" / "tiny_tune" / "runs").glob("*.json"))) == 3 * 9
    # a later study takes the best values
    later = tmp_path / "later.yaml"
    later.write_text("""
study: later
signals: {sine: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1.0}}
controllers:
  proposed:
    kp: {from: out/tiny_tune, selected: controllers.proposed.kp}
    ki: {from: out/tiny_tune, selected: controllers.proposed.ki}
    R: {from: out/tiny_tune, selected: controllers.proposed.R}
""")
    spec = load_study(later).config.controllers["proposed"]
    assert (spec.kp, spec.ki, spec.R) == (best["params"]["kp"], best["params"]["ki"], best["params"]["R"])
    # best.json alone is enough too
    (tmp_path / "out" / "tiny_tune" / "selection.json").unlink()
    assert load_study(later).config.controllers["proposed"].kp == best["params"]["kp"]
    res = invoke("plot", tmp_path / "out" / "tiny_tune")
    assert res.exit_code == 0 and "tune_tiny_tune.png" in res.output
    res = invoke("report", tmp_path / "out" / "tiny_tune")
    assert res.exit_code == 0 and "Best trial" in (tmp_path / "out" / "tiny_tune" / "report.html").read_text()


def test_a_multi_study_file_tunes_then_uses_the_best_values(tmp_path):
    study = TUNE.replace("\n", "\n    ").rstrip()
    text = ("studies:\n  - " + study + "\n  - study: use\n    signals: {sine: {type: sine, frequency_hz: 2, "
            "amplitude_m: 0.005, duration_s: 1.0}}\n    controllers:\n      proposed:\n"
            "        kp: {from: 'study:tiny_tune', selected: controllers.proposed.kp}\n")
    cfg = write(tmp_path, text, "multi.yaml")
    first = load_studies(cfg, out_dir=tmp_path / "out")[1]
    assert first.deferred and first.config.controllers["proposed"].kp == 2.0  # the configured value stands in
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 0, res.output
    best = json.loads((tmp_path / "out" / "tiny_tune" / "best.json").read_text())
    used = pd.read_parquet(tmp_path / "out" / "use" / "indicators.parquet")
    assert len(used) == 1
    import pyarrow.parquet as pq

    meta = json.loads(pq.read_schema(tmp_path / "out" / "use" / "indicators.parquet").metadata[b"rths.config"])
    assert meta["controllers"]["proposed"]["kp"] == best["params"]["kp"]


@pytest.mark.parametrize("name", ["optuna-tpe", "cma", "differential_evolution"])
def test_every_optimiser_is_seeded_and_reproducible(tmp_path, name):
    text = TUNE.replace("name: optuna-tpe, trials: 8", f"name: {name}, trials: 7")
    cfg = write(tmp_path, text)
    tune(cfg, tmp_path / "a", "-q")
    tune(cfg, tmp_path / "b", "-q")
    a, b = trials(tmp_path / "a"), trials(tmp_path / "b")
    same_trials(a, b)
    assert len(a) == 8 and a["kp"].nunique() == 8  # the baseline and 7 distinct trials
    other = write(tmp_path, text.replace("seed: 1,", "seed: 2,"), "other.yaml")
    tune(other, tmp_path / "c", "-q")
    assert not np.array_equal(trials(tmp_path / "c")["kp"].to_numpy()[1:], a["kp"].to_numpy()[1:])


def test_choices_and_more_trials_continue_the_same_sequence(tmp_path):
    text = TUNE.replace("    R: {low: 1.0e-7, high: 1.0e-2, log: true}\n", "    q: {choices: [2, 3, 4, 5]}\n")
    cfg = write(tmp_path, text)
    tune(cfg, tmp_path / "out", "-q")
    first = trials(tmp_path / "out")
    assert set(first["q"].iloc[1:]) <= {2, 3, 4, 5} and first["q"].iloc[0] == 4  # the configured q
    res = tune(cfg, tmp_path / "out", "--set", "tune.optimiser.trials=11")
    assert "9 read back, 3 computed" in res.output  # baseline + 8 stored, 3 new
    more = trials(tmp_path / "out")
    same_trials(more.iloc[:9].reset_index(drop=True), first)
    tune(cfg, tmp_path / "fresh", "-q", "--set", "tune.optimiser.trials=11")
    same_trials(more, trials(tmp_path / "fresh"))


def test_a_changed_objective_recomputes_the_trials_but_reuses_the_runs(tmp_path):
    cfg = write(tmp_path, TUNE)
    tune(cfg, tmp_path / "out", "-q")
    res = tune(cfg, tmp_path / "out", "--set", "tune.objective.indicator=j3_peak_pct")
    assert "0 read back, 9 computed" in res.output
    t = trials(tmp_path / "out")
    assert (t["n_runs"] == 3).all()


@pytest.mark.slow
def test_a_killed_tune_resumes_to_the_uninterrupted_result(tmp_path):
    text = TUNE.replace("trials: 8", "trials: 30").replace("samples: 3", "samples: 4") \
        .replace("duration_s: 1.0", "duration_s: 2.0")
    cfg = write(tmp_path, text)
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    cmd = [sys.executable, "-m", "rths", "tune", str(cfg), "-q", "--out"]
    whole = rths_process("tune", cfg, "-q", "--out", tmp_path / "whole", env=env)
    assert whole.returncode == 0, whole.stdout + whole.stderr
    killed_dir = tmp_path / "killed"
    proc = subprocess.Popen(cmd + [str(killed_dir)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    folder = killed_dir / "tiny_tune" / "trials"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if folder.is_dir() and len(list(folder.glob("0*.json"))) >= 3:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    assert proc.wait() == -signal.SIGKILL
    done = len(list(folder.glob("0*.json")))
    assert 3 <= done < 30 and not (killed_dir / "tiny_tune" / "best.json").exists()
    resumed = rths_process("tune", cfg, "--out", killed_dir, env=env)
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    same_trials(trials(killed_dir), trials(tmp_path / "whole"))
    a = json.loads((killed_dir / "tiny_tune" / "best.json").read_text())
    b = json.loads((tmp_path / "whole" / "tiny_tune" / "best.json").read_text())
    assert a == b
    # and once more: everything is read back, nothing computed
    again = invoke("tune", cfg, "--out", killed_dir)
    assert "31 read back, 0 computed" in again.output


BAD = [
    ("controller: proposed", "controller: pid", "tune.controller", "no controller named 'pid'"),
    ("    kp: {low: 0.0, high: 5.0}", "    gain: {low: 0.0, high: 5.0}", "tune.params.gain",
     "not a parameter of controller 'proposed'"),
    ("    kp: {low: 0.0, high: 5.0}", "    kp: {low: 5.0, high: 1.0}", "tune.params.kp", "expected low < high"),
    ("R: {low: 1.0e-7", "R: {low: 0.0", "tune.params.R", "log: expected low > 0"),
    ("name: optuna-tpe", "name: pso", "tune.optimiser.name", "optuna-tpe"),
    ("statistic: mean", "statistic: quantile", "tune.objective", "expected q"),
    ("indicator: j2_nrms_pct", "indicator: J2", "tune.objective.indicator", "string should match"),
]


@pytest.mark.parametrize("old, new, where, message", BAD)
def test_bad_tune_settings_exit_2_with_file_and_line(tmp_path, old, new, where, message):
    assert old in TUNE
    cfg = write(tmp_path, TUNE.replace(old, new))
    res = invoke("tune", cfg, "--out", tmp_path / "o")
    assert res.exit_code == 2, res.output
    line = next(i for i, text in enumerate(TUNE.replace(old, new).splitlines(), 1) if new.strip() in text)
    assert f"{cfg}:" in res.output and where in res.output and message.lower() in res.output.lower()
    assert any(f"{cfg}:{n}:" in res.output for n in range(line - 3, line + 1)), res.output
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_tune_needs_a_tune_study_and_a_tuned_axis_cannot_be_swept(tmp_path):
    plain = write(tmp_path, TUNE.replace("kind: tune\n", "").split("tune:\n")[0], "plain.yaml")
    res = invoke("tune", plain)
    assert res.exit_code == 2 and "expected a study with kind: tune" in res.output
    swept = write(tmp_path, TUNE + "sweep: {controllers.proposed.kp: [1, 2]}\n", "swept.yaml")
    res = invoke("validate", swept)
    assert res.exit_code == 2 and "also a sweep or perturbation axis" in res.output


def test_the_bundled_tune_example_on_a_tiny_set(tmp_path):
    # CI's version of example:tune/proposed_gains: 2 plants, 2 s of each record, 3 trials
    res = invoke("tune", "example:tune/proposed_gains", "--out", tmp_path, "-q",
                 "--set", "perturb.samples=2", "--set", "vrths.duration_s=2",
                 "--set", "tune.optimiser.trials=3", "--set", "tune.objective.bootstrap=50")
    assert res.exit_code == 0, res.output
    t = trials(tmp_path, "proposed_gains")
    assert len(t) == 4 and (t["n_runs"] == 6).all() and t.iloc[0][["kp", "ki", "R"]].tolist() == [2.0, 1.0, 1e-4]


def test_a_value_the_controller_rejects_is_an_invalid_trial_not_a_crash(tmp_path):
    # q = 1 is below the controller's minimum (2): such a trial is 'invalid', objective inf
    text = TUNE.replace("    R: {low: 1.0e-7, high: 1.0e-2, log: true}\n", "    q: {choices: [1, 4]}\n") \
        .replace("name: optuna-tpe, trials: 8", "name: optuna-tpe, trials: 6")
    tune(write(tmp_path, text), tmp_path / "out", "-q")
    t = trials(tmp_path / "out")
    bad = t[t["q"] == 1]
    assert len(bad) > 0 and (bad["status"] == "invalid").all() and np.isinf(bad["objective"]).all()
    assert bad["message"].str.contains("controllers.proposed.q").all()
    assert (t.loc[t["q"] == 4, "status"] == "ok").all()
    best = json.loads((tmp_path / "out" / "tiny_tune" / "best.json").read_text())
    assert best["params"]["q"] == 4
