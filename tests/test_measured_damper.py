"""MR-damper fitting: the Bouc-Wen path kernel against its twin, and known parameters recovered
from generated displacement-force tests."""

import json

import naive
import numpy as np
import pandas as pd
import pytest
from helpers import invoke
from measured_files import damper_rig

from rths.measured.damper_fit import DamperFitConfig, bouc_wen_E, fit_damper, load_tests
from rths.plant import DamperParams

TRUE = DamperParams()


def test_bouc_wen_path_kernel_matches_the_naive_twin(rng):
    t = np.arange(1500) / 1000.0
    x = 0.006 * np.sin(2 * np.pi * 1.5 * t) + 0.002 * np.sin(2 * np.pi * 4.1 * t) + 2e-6 * rng.standard_normal(len(t))
    for C, beta, gamma, n in ((5000, 200, 200, 2.0), (3000, 500, 100, 1.5), (8000, 50, 300, 3.2)):
        E = bouc_wen_E(x, 1000.0, C, beta, gamma, n, 8)
        want = naive.naive_bouc_wen_path(x, C, beta, gamma, n)
        np.testing.assert_allclose(E, want, atol=2e-6 * np.max(np.abs(want)))


def _rel(a, b):
    return abs(a / b - 1)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    folder = tmp_path_factory.mktemp("damper")
    return folder, damper_rig(folder, currents=(0.0, 2.0, 5.0), cases=((0.005, 1.0), (0.003, 5.0)))


def test_per_level_fit_recovers_the_parameters(rig):
    folder, tests = rig
    cfg = DamperFitConfig.model_validate({"tests": tests, "velocity": "savgol"})
    params, rows, _ = fit_damper(load_tests(cfg), cfg)
    for p in params.values():
        d = TRUE.model_copy(update={"i": p["current_a"]})
        assert _rel(p["beta"], d.beta) < 0.03 and _rel(p["gamma"], d.gamma) < 0.03 and _rel(p["n"], d.n) < 0.01
        assert _rel(p["zeta"], d.zeta) < 0.01 and _rel(p["lambda"], d.lam) < 0.01
        assert DamperParams.model_validate(p["plant_damper"]).zeta == pytest.approx(p["zeta"])
    assert all(r["fit_pct"] > 99.0 for r in rows)  # 0.5 % force noise
    assert [round(r["frequency_hz"], 1) for r in rows[:2]] == [1.0, 5.0]


def test_current_dependent_fit_recovers_the_current_laws(rig):
    folder, tests = rig
    cfg = DamperFitConfig.model_validate({"tests": tests, "velocity": "savgol", "mode": "current_dependent"})
    (p,) = fit_damper(load_tests(cfg), cfg)[0].values()
    for key in ("zeta_a", "zeta_b", "lambda_a", "lambda_b", "beta", "gamma", "n"):
        assert _rel(p[key], getattr(TRUE, key)) < 0.02, key
    d = DamperParams.model_validate(p["plant_damper"])
    assert d.model_copy(update={"i": 2.0}).zeta == pytest.approx(TRUE.model_copy(update={"i": 2.0}).zeta, rel=0.01)


def test_central_differences_are_biased_but_close(rig):
    folder, tests = rig
    cfg = DamperFitConfig.model_validate({"tests": tests, "velocity": "central"})
    params, rows, _ = fit_damper(load_tests(cfg), cfg)
    for p in params.values():
        d = TRUE.model_copy(update={"i": p["current_a"]})
        assert _rel(p["beta"], d.beta) < 0.10 and _rel(p["zeta"], d.zeta) < 0.02 and _rel(p["lambda"], d.lam) < 0.02


def test_the_scale_of_E_is_free_as_documented(rig):
    """C fixed at half the true value (s = 1/2): the same force, with beta, gamma times s^(1-n) and zeta / s."""
    folder, tests = rig
    level0 = [t for t in tests if t["current_a"] == 0.0]
    cfg = DamperFitConfig.model_validate({"tests": level0, "velocity": "savgol"})
    half = cfg.model_copy(update={"C": TRUE.C / 2})
    (p,), (q,) = fit_damper(load_tests(cfg), cfg)[0].values(), fit_damper(load_tests(half), half)[0].values()
    assert q["zeta"] == pytest.approx(2 * p["zeta"], rel=2e-3)
    assert q["beta"] == pytest.approx(p["beta"] * 2 ** (p["n"] - 1), rel=5e-3)
    assert q["gamma"] == pytest.approx(p["gamma"] * 2 ** (p["n"] - 1), rel=5e-3)
    assert q["n"] == pytest.approx(p["n"], rel=1e-3)


def test_cli_writes_parameters_fits_and_the_hysteresis_figure(rig, tmp_path):
    folder, tests = rig
    files = [t["path"] for t in tests if t["current_a"] == 2.0]
    r = invoke("fit-damper", *files, "--current", "2", "--set", "velocity=savgol", "--out", tmp_path, "--name", "mr")
    assert r.exit_code == 0, r.output
    body = json.loads((tmp_path / "mr" / "damper_fit.json").read_text())
    assert list(body["parameters"]) == ["2"] and len(body["tests"]) == 2
    df = pd.read_parquet(tmp_path / "mr" / "damper_tests.parquet")
    assert list(df["current_a"]) == [2.0, 2.0] and (df["fit_pct"] > 99).all()
    assert (tmp_path / "mr" / "figures" / "hysteresis.png").stat().st_size > 20_000


def test_bad_damper_input_exits_2(rig, tmp_path):
    folder, tests = rig
    f0 = tests[0]["path"]
    r = invoke("fit-damper", f0, tests[1]["path"], "--current", "0", "--current", "1", "--current", "2",
               "--out", tmp_path)
    assert r.exit_code == 2 and "--current" in r.output
    r = invoke("fit-damper", f0, "--current", "0", "--mode", "current_dependent", "--out", tmp_path)
    assert r.exit_code == 2 and "2 or more currents" in r.output
    r = invoke("fit-damper", f0, "--current", "0", "--column", "force=Load", "--out", tmp_path)
    assert r.exit_code == 2 and f"{f0}:7: columns.force: no column 'Load'" in r.output
    r = invoke("fit-damper", "--out", tmp_path)
    assert r.exit_code == 2 and "no tests" in r.output
