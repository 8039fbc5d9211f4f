"""Identification (issue: nominal models of order 1-4, delay, x0, theta0) and its use by studies."""

import json
import textwrap

import naive
import numpy as np
import pandas as pd
import pytest
from helpers import invoke
from scipy import signal as sps

from rths.blocks.kernels.kalman import kf_pass
from rths.bundled import example_path
from rths.controllers import NoneController
from rths.identification import fit_nominal_models, fit_pct, kfadc_theta0, run_identification_test, simulate_model
from rths.nominal import PAPER_TABLE4, inverse_coefficients
from rths.plant import PlantParams
from rths.signals import ChirpSignal
from rths.simulate import simulate_tracking
from rths.study import load_study

FS = 1024.0
CHIRP = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=0.005, duration_s=60.0)


@pytest.fixture(scope="module")
def paper_identification(tmp_path_factory):
    """example:paper/identification on the default plant, run once for this module."""
    out = tmp_path_factory.mktemp("ident")
    res = invoke("identify", "example:paper/identification", "--out", out, "-q")
    assert res.exit_code == 0, res.output
    folder = out / "identification"
    return folder, pd.read_parquet(folder / "nominal_models.parquet"), json.loads((folder / "summary.json").read_text())


@pytest.mark.slow
def test_known_linear_system_is_identified_back():
    # the paper's own G0,3 simulated with scipy.signal (ZOH at f_s) on the sampled chirp
    u = CHIRP.generate(FS)
    num, den = PAPER_TABLE4[3]
    Ad, Bd, Cd, Dd, _ = sps.cont2discrete(sps.tf2ss(num, den), 1 / FS, method="zoh")
    y = sps.dlsim((Ad, Bd, Cd, Dd, 1 / FS), u)[1].ravel()
    fits, _ = fit_nominal_models(u, y, FS, [1, 2, 3], (0.1, 10.0))
    g3 = fits[2]
    assert g3.status == "ok"
    np.testing.assert_allclose(g3.numerator, num, rtol=5e-3)
    np.testing.assert_allclose(g3.denominator, den, rtol=5e-3)
    assert g3.fit_pct > 99.99
    # model-spec 5.1: the lower-order OE fits of G0,3's response are the paper's G0,1 and G0,2
    np.testing.assert_allclose([*fits[0].numerator, *fits[0].denominator], [48.59, 1, 44.95], rtol=5e-4)
    np.testing.assert_allclose([*fits[1].numerator, *fits[1].denominator], [9931, 1, 201.8, 9933], rtol=5e-4)


def test_second_order_with_pure_delay_gives_the_oe_optimal_first_order_fit():
    """A first-order fit of G2 e^{-s tau} must be the global minimiser of the OE cost.

    Independent check: the cost of b/(s+a) is evaluated with the exact first-order ZOH
    recursion on a grid around the fit, and the fit must beat every grid point.
    """
    wn, zeta, delay = 2 * np.pi * 8.0, 0.7, 10  # 8 Hz, 10 samples ~ 9.8 ms
    # a 0.1-1 Hz chirp stays well below wn, where G2 e^{-s tau} ~ 1 / (1 + (2 zeta/wn + tau) s)
    u = CHIRP.model_copy(update={"f1_hz": 1.0, "duration_s": 30.0}).generate(FS)
    y = simulate_model([wn**2], [1, 2 * zeta * wn, wn**2], u, FS)
    y = np.concatenate([np.zeros(delay), y[:-delay]])
    fit = fit_nominal_models(u, y, FS, [1], (0.1, 1.0))[0][0]
    assert fit.status == "ok" and fit.fit_pct > 99
    b, a = fit.numerator[0], fit.denominator[1]
    assert b / a == pytest.approx(1.0, rel=0.02)  # unit DC gain
    assert 1 / a == pytest.approx(2 * zeta / wn + delay / FS, rel=0.03)  # lag = sum of the delays

    def cost(bb, aa):
        e = np.exp(-aa / FS)
        yy = np.zeros_like(u)
        for k in range(1, len(u)):  # y_k = e y_{k-1} + (b/a)(1 - e) u_{k-1}
            yy[k] = e * yy[k - 1] + bb / aa * (1 - e) * u[k - 1]
        return np.sum((yy - y) ** 2)

    best = cost(b, a)
    for db in (0.99, 1.0, 1.01):
        for da in (0.99, 1.0, 1.01):
            if (db, da) != (1.0, 1.0):
                assert cost(b * db, a * da) > best


def test_default_plant_matches_table4(paper_identification):
    """Orders 1-3 within 3 % of paper Table 4 in every coefficient; order 4 reported with its fit."""
    _, models, summary = paper_identification
    models = models.set_index("order")
    for order in (1, 2, 3):
        row = models.loc[order]
        num, den = PAPER_TABLE4[order]
        assert row.status == "ok"
        np.testing.assert_allclose(row.numerator, num, rtol=0.03)
        np.testing.assert_allclose(row.denominator, den, rtol=0.03)
        np.testing.assert_allclose(row.inverse_coefficients, inverse_coefficients(row.numerator, row.denominator))
    # model-spec 5.2 "cont" identification: 9792/(s^2+202.1s+9793), fit 99.61 %
    np.testing.assert_allclose(models.loc[2].denominator, [1, 202.1, 9793], rtol=2e-3)
    assert models.loc[2].fit_pct == pytest.approx(99.61, abs=0.02)
    assert models.loc[4].fit_pct > 99.9 and models.loc[4].status in ("ok", "weak")
    # the frequency-domain check of the time-domain fits (coherent part of 0.1-10 Hz)
    assert models.loc[1].frf_error_pct > 5.0
    assert all(models.loc[o].frf_error_pct < 2.0 for o in (2, 3, 4))
    assert 20.0 <= summary["delay_2hz_ms"] <= 23.0
    assert summary["pe_delay_ms"] == summary["delay_2hz_ms"]
    # model-spec 5.4, one KF pass with the own G0,2: [-0.0212, 0.0060, 0.0135, 0.0013]
    np.testing.assert_allclose(summary["x0_kf"], [-0.0212, 0.0060, 0.0135, 0.0013], atol=1e-3)
    assert len(summary["x0_ls"]) == 4 and len(summary["kfadc_theta0"]) == 4
    assert sum(summary["kfadc_theta0"]) == pytest.approx(1.0, abs=0.05)  # a unity-DC inverse


def test_identification_outputs(paper_identification):
    folder, models, summary = paper_identification
    assert list(models.columns[:5]) == ["order", "numerator", "denominator", "fit_pct", "inverse_coefficients"]
    for row in models.itertuples():
        assert row.denominator[0] == 1.0 and len(row.denominator) == row.order + 1
    hist = pd.read_parquet(folder / "identification.parquet")
    assert list(hist.columns) == ["t_s", "u_m", "y_m", "force_n"] and len(hist) == 60 * 1024
    assert fit_pct(hist.y_m.to_numpy(), hist.y_m.to_numpy()) == 100.0
    frf = pd.read_parquet(folder / "frequency_response.parquet")
    assert {"f_hz", "H_real", "H_imag", "coherence"} <= set(frf.columns)
    assert summary["provenance"]["config"]["identification"]["orders"] == [1, 2, 3, 4]


def test_tracking_study_uses_exactly_the_identified_coefficients(paper_identification, tmp_path):
    folder, models, _ = paper_identification
    row = models.set_index("order").loc[3]
    numerator, denominator = [float(v) for v in row.numerator], [float(v) for v in row.denominator]
    body = textwrap.dedent(f"""\
        study: from_ident
        signals:
          sine: {{type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}}
        controllers:
          im_identified: {{type: im, nominal: {{from: {folder}, order: 3}}}}
          im_explicit: {{type: im, nominal: {{numerator: {numerator}, denominator: {denominator}}}}}
          aem_ac: {{x0: {{from: {folder}, estimator: kf}}}}
        """)
    cfg = tmp_path / "s.yaml"
    cfg.write_text(body)
    study = load_study(cfg)
    nominal = study.runs[0]["params"]["controller"]["nominal"]
    assert nominal["numerator"] == list(row.numerator) and nominal["denominator"] == list(row.denominator)
    assert "order 3" in nominal["source"]
    summary = json.loads((folder / "summary.json").read_text())
    assert study.runs[2]["params"]["controller"]["x0"] == summary["x0_kf"]
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 0, res.output
    df = pd.read_parquet(tmp_path / "out" / "from_ident" / "indicators.parquet").set_index("controller")
    for col in ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct"]:
        assert df.loc["im_identified", col] == df.loc["im_explicit", col]


@pytest.mark.parametrize("ref, words", [
    ("{from: nowhere, order: 2}", "identification result not found"),
    ("{from: IDENT, order: 5}", "expected 1, 2, 3 or 4"),
    ("{from: IDENT, order: 2, extra: 1}", "expected {from, order}"),
])
def test_bad_identification_reference_fails_before_any_run(paper_identification, tmp_path, ref, words):
    folder, _, _ = paper_identification
    cfg = tmp_path / "s.yaml"
    cfg.write_text("study: s\nsignals:\n  a: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1}\n"
                   f"controllers:\n  im:\n    nominal: {ref.replace('IDENT', str(folder))}\n")
    res = invoke("run", cfg, "--out", tmp_path / "out")
    assert res.exit_code == 2
    assert f"{cfg}:6: controllers.im.nominal" in res.output and words in res.output
    assert not (tmp_path / "out").exists()


def test_malformed_identification_result(tmp_path):
    bad = tmp_path / "ident"
    bad.mkdir()
    (bad / "nominal_models.parquet").write_text("not parquet")
    cfg = tmp_path / "s.yaml"
    cfg.write_text("study: s\nsignals:\n  a: {type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1}\n"
                   f"controllers:\n  im: {{nominal: {{from: {bad}, order: 2}}}}\n")
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and "nominal_models.parquet" in res.output and "not a readable Parquet" in res.output


@pytest.mark.parametrize("edit, field", [
    ("orders: [1, 5]", "identification.orders"),
    ("frf_band_hz: [0.1, 20.0]", "identification"),
    ("signal: {type: chirp, f0_hz: 1.0, f1_hz: 1.0, amplitude_m: 0.005, duration_s: 10}", "identification"),
])
def test_bad_identification_config(tmp_path, edit, field):
    cfg = tmp_path / "i.yaml"
    cfg.write_text(f"study: i\nkind: identify\nidentification:\n  {edit}\n")
    res = invoke("identify", cfg, "--out", tmp_path / "out")
    assert res.exit_code == 2 and f"{cfg}:" in res.output and field in res.output


def test_identify_command_rejects_a_tracking_study(tmp_path):
    res = invoke("identify", example_path("quickstart"), "--out", tmp_path)
    assert res.exit_code == 2 and "expected identify" in res.output


@pytest.mark.slow
def test_a_chirp_below_the_dynamics_gives_weak_models_not_silent_ones():
    # 0.1-0.5 Hz does not excite the plant's 10-100 Hz dynamics: orders 3-4 add nothing
    sig = CHIRP.model_copy(update={"f1_hz": 0.5})
    data = run_identification_test(sig, FS)
    fits, _ = fit_nominal_models(data.u, data.y, FS, [1, 2, 3, 4], (0.1, 0.5))
    assert [f.status for f in fits][2:] == ["weak", "weak"]
    assert "does not determine" in fits[3].message


def test_held_input_is_a_zero_order_hold_through_the_closed_loop_sub_steps(paper_identification):
    # `input: held` equals the uncompensated closed loop (d^c_k = the chirp sample, held over
    # the tick): the same responses, hence the same fits to round-off
    held = run_identification_test(CHIRP, FS, input_mode="held")
    loop = simulate_tracking(CHIRP.generate(FS), FS, NoneController(type="none"), PlantParams(), 2)
    assert loop.status == "ok" and held.status == "ok"
    np.testing.assert_array_equal(held.y, loop.dm)
    fit = fit_nominal_models(held.u, held.y, FS, [2], (0.1, 10.0))[0][0]
    ref = fit_nominal_models(loop.d, loop.dm, FS, [2], (0.1, 10.0))[0][0]
    np.testing.assert_allclose(fit.denominator, ref.denominator, rtol=1e-9)
    np.testing.assert_allclose(fit.numerator, ref.numerator, rtol=1e-9)
    # spec 5.2: with ZOH commands G0,2 is 8913/(s^2+187.5s+8914), slower than the continuous fit
    np.testing.assert_allclose(fit.denominator, [1, 187.5, 8914], rtol=0.005)
    np.testing.assert_allclose(fit.numerator, [8913], rtol=0.005)
    cont = paper_identification[1].set_index("order").loc[2]
    assert fit.denominator[1] < 0.95 * cont.denominator[1] and fit.denominator[2] < 0.95 * cont.denominator[2]


def test_kf_pass_matches_the_naive_update(rng):
    H = rng.normal(size=(200, 4)) * 5e-3
    z = H @ np.array([0.1, -0.2, 0.05, 0.3]) + 1e-5 * rng.normal(size=200)
    xhat, P, hist = np.zeros(4), np.eye(4), np.zeros((200, 4))
    kf_pass(H, z, xhat, P, 1e-4, hist)
    x_ref, P_ref = np.zeros(4), np.eye(4)
    for k in range(200):
        x_ref, P_ref, _ = naive.kf_update_naive(x_ref, P_ref, H[k], z[k], 1e-4)
        np.testing.assert_allclose(hist[k], x_ref, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(P, P_ref, rtol=1e-9, atol=1e-15)


def test_kfadc_theta0_recovers_a_known_fir_inverse(rng):
    y = rng.normal(size=2000)
    theta = np.array([1.5, -0.8, 0.4, -0.1])
    u = np.zeros_like(y)
    # d^c_{k-1} = theta' [d^m_k .. d^m_{k-3}]
    for k in range(3, len(y)):
        u[k - 1] = theta @ y[k - 3 : k + 1][::-1]
    np.testing.assert_allclose(kfadc_theta0(u, y, 4), theta, rtol=1e-9)


def test_the_held_test_is_the_bare_plant_whatever_its_noise_and_error_bound():
    noisy = PlantParams(sensor_noise={"displacement_rms_m": 1e-4, "seed": 1}, error_limit=1e-4)
    sig = CHIRP.model_copy(update={"duration_s": 2.0})
    a = run_identification_test(sig, FS, noisy, input_mode="held")
    b = run_identification_test(sig, FS, PlantParams(), input_mode="held")
    assert a.status == "ok" and np.array_equal(a.y, b.y)
