"""Identification from measured files: a known linear model + pure delay + noise, written as a
DAQ export, is identified back; its outputs feed later studies like a simulated identification."""

import json
import textwrap

import numpy as np
import pandas as pd
import pytest
from helpers import invoke
from measured_files import linear_rig, write_mat, write_text

from rths.identification import IdentificationSettings, identify, load_identified_nominal

NUM, DEN = [9792.0], [1.0, 202.1, 9793.0]  # rths's G0,2 of the default plant
NOISE = 2e-5  # m RMS on the response: 0.4 % of the 5 mm amplitude


def _coeffs(fit):
    return np.r_[fit.numerator, fit.denominator[1:]]


@pytest.mark.slow
def test_noisy_file_with_a_delay_gives_back_the_model_and_the_delay(tmp_path):
    t, u, y, _ = linear_rig(NUM, DEN, 1000.0, 30.0, delay_samples=3, noise_rms=NOISE)
    write_text(tmp_path / "rig.csv", {"Time [s]": t, "Command [mm]": 1e3 * u, "Measured [mm]": 1e3 * y}, fs=1000)
    s = IdentificationSettings.model_validate({"orders": [1, 2], "data": {"path": "rig.csv", "input_delay": "auto"}})
    data, fits, frf, summary = identify(s, 1000.0, base_dir=tmp_path)
    assert summary["input_delay_samples"] == 3
    g2 = fits[1]
    assert g2.status == "ok"
    np.testing.assert_allclose(_coeffs(g2), np.r_[NUM, DEN[1:]], rtol=5e-3)  # stated: 0.5 %
    assert g2.fit_pct > 99.0 and g2.frf_error_pct < 3.0
    # the 2 Hz phase delay: G's at 2 Hz + the input delay + the ZOH's half sample
    w = 2 * np.pi * 2.0
    want = 1e3 * -np.angle(NUM[0] / ((1j * w) ** 2 + DEN[1] * 1j * w + DEN[2])) / w + 3.0 + 0.5
    assert summary["delay_2hz_refined_ms"] == pytest.approx(want, abs=0.25)  # a quarter sample
    assert summary["pe_delay_ms"] == pytest.approx(round(want), abs=1.0)
    # without removing it, the delay is absorbed by a slower model (the paper's convention)
    s0 = IdentificationSettings.model_validate({"orders": [1, 2], "data": {"path": "rig.csv"}})
    _, fits0, _, summary0 = identify(s0, 1000.0, base_dir=tmp_path)
    assert summary0["input_delay_samples"] == 0 and fits0[1].fit_pct < g2.fit_pct
    assert np.max(np.abs(_coeffs(fits0[1]) / np.r_[NUM, DEN[1:]] - 1)) > 0.1


@pytest.mark.slow
def test_resampled_file_equals_a_test_sampled_at_the_controller_rate(tmp_path):
    t, u, y, _ = linear_rig(NUM, DEN, 4096.0, 30.0, noise_rms=NOISE)
    write_mat(tmp_path / "fast.mat", {"cmd_m": u, "dm_m": y}, fs=4096.0)
    write_mat(tmp_path / "slow.mat", {"cmd_m": u[::4], "dm_m": y[::4]}, fs=1024.0)
    cols = {"command": "cmd_m"}
    s_fast = IdentificationSettings.model_validate({"orders": [2], "data": {"path": "fast.mat", "columns": cols}})
    s_rs = IdentificationSettings.model_validate({"orders": [2], "data": {"path": "fast.mat", "columns": cols,
                                                                          "resample_hz": 1024}})
    s_slow = IdentificationSettings.model_validate({"orders": [2], "data": {"path": "slow.mat", "columns": cols}})
    fast = identify(s_fast, 1024.0, base_dir=tmp_path)
    rs = identify(s_rs, 1024.0, base_dir=tmp_path)
    slow = identify(s_slow, 1024.0, base_dir=tmp_path)
    assert fast[0].fs == 4096 and rs[0].fs == 1024 and rs[3]["data"]["resampled_from_hz"] == 4096
    np.testing.assert_allclose(_coeffs(fast[1][0]), np.r_[NUM, DEN[1:]], rtol=2e-3)
    # at 1024 Hz the ZOH fit of a (nearly) continuous test is faster than G (model-spec 5.2):
    # the resampled file must give what a 1024 Hz DAQ would have given
    np.testing.assert_allclose(_coeffs(rs[1][0]), _coeffs(slow[1][0]), rtol=2e-3)
    assert rs[1][0].denominator[1] > 1.03 * DEN[1]


MULTI = """\
defaults: {sample_rate_hz: 1000}
studies:
  - study: ident
    kind: identify
    identification:
      orders: [1, 2]
      data: {path: rig.csv, units: mm, input_delay: 2}
  - study: use
    signals: {sine: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 2, ramp_s: 0.5}}
    controllers:
      im: {nominal: {from: "study:ident", order: 2}}
      pe: {delay_ms: {from: "study:ident"}}
      kf_adc: {theta0: {from: "study:ident"}}
      proposed: {nominal: {from: "study:ident", order: 2}, x0: {from: "study:ident", estimator: kf}}
"""


def test_later_studies_read_an_identification_from_a_file(tmp_path):
    t, u, y, _ = linear_rig(NUM, DEN, 1000.0, 20.0, delay_samples=2, noise_rms=NOISE)
    write_text(tmp_path / "rig.csv", {"t": t, "cmd": 1e3 * u, "dm": 1e3 * y}, header=False)
    cfg = tmp_path / "multi.yaml"
    cfg.write_text(textwrap.dedent(MULTI))
    r = invoke("validate", cfg)
    assert r.exit_code == 0 and "measured data rig.csv" in r.output, r.output
    r = invoke("run", cfg, "--out", tmp_path / "res", "-q")
    assert r.exit_code == 0, r.output
    folder = tmp_path / "res" / "ident"
    for name in ("nominal_models.parquet", "summary.json", "identification.parquet", "frequency_response.parquet"):
        assert (folder / name).is_file()
    num, den = load_identified_nominal(folder, 2)
    np.testing.assert_allclose(np.r_[num, den[1:]], np.r_[NUM, DEN[1:]], rtol=5e-3)
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["input_delay_samples"] == 2 and summary["data"]["units"]["measured"].startswith("mm (given")
    df = pd.read_parquet(tmp_path / "res" / "use" / "indicators.parquet")
    assert (df["status"] == "ok").all() and len(df) == 4
    r = invoke("plot", folder)
    assert r.exit_code == 0 and "bode_ident.png" in r.output


def test_bad_measured_identification_exits_2_with_file_and_line(tmp_path):
    t, u, y, _ = linear_rig(NUM, DEN, 1000.0, 2.0)
    path = write_text(tmp_path / "rig.csv", {"t [s]": t, "cmd [mm]": 1e3 * u, "dm [mm]": 1e3 * y[:1500]})
    cfg = tmp_path / "id.yaml"
    cfg.write_text("study: id\nkind: identify\nidentification:\n  data: {path: rig.csv}\n")
    r = invoke("identify", cfg, "--out", tmp_path / "res")
    assert r.exit_code == 2 and f"{path}:1506: unequal lengths" in r.output, r.output
    cfg.write_text("study: id\nkind: identify\nidentification:\n  data: {path: rig.csv, units: feet}\n")
    r = invoke("identify", cfg, "--out", tmp_path / "res")
    assert r.exit_code == 2 and f"{cfg}:4: identification.data.units" in r.output, r.output
    cfg.write_text("study: id\nkind: identify\nidentification:\n  data: {path: nothere.csv}\n")
    r = invoke("identify", cfg, "--out", tmp_path / "res")
    assert r.exit_code == 2 and "nothere.csv: file not found" in r.output
