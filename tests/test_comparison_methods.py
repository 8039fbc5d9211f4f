"""PE (eq. 28) and KF-ADC (eq. 29): exactness, recovery and the kernel against its twin."""

import textwrap

import naive
import numpy as np
import pytest
from helpers import invoke

from rths.controllers import KfAdcController, PeController, lagrange_extrapolation_weights
from rths.plant import PlantParams
from rths.signals import SineSignal
from rths.simulate import simulate_tracking

FS = 1024.0
# a kinematic plant with room for the start-up jumps of an extrapolator fed a non-zero start
FREE = PlantParams(model="ideal", stroke_limit=1e6, damper={"enabled": False})


def test_order_3_weights_are_eq_28(rng):
    for eta in rng.uniform(0, 30, size=5):
        expected = [eta**3 / 6 + eta**2 + 11 * eta / 6 + 1, -(eta**3 / 2 + 5 * eta**2 / 2 + 3 * eta),
                    eta**3 / 2 + 2 * eta**2 + 1.5 * eta, -(eta**3 / 6 + eta**2 / 2 + eta / 3)]
        np.testing.assert_allclose(lagrange_extrapolation_weights(3, eta), expected, rtol=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_pe_extrapolates_polynomials_of_its_order_exactly(order, rng):
    tau_ms = 21.5
    coef = rng.normal(size=order + 1)
    t = np.arange(200) / FS
    poly = lambda x: sum(c * x**j for j, c in enumerate(coef)) * 1e-3  # noqa: E731
    res = simulate_tracking(poly(t), FS, PeController(type="pe", order=order, delay_ms=tau_ms), FREE)
    assert res.status == "ok"
    # from the tick with a full history on, d^c_k = p(t_k + tau)
    np.testing.assert_allclose(res.dc[order:], poly(t[order:] + tau_ms * 1e-3), rtol=1e-9, atol=1e-15)
    if order < 4:  # one degree more is not exact
        wrong = simulate_tracking(poly(t) + 1e-3 * t ** (order + 1), FS,
                                  PeController(type="pe", order=order, delay_ms=tau_ms), FREE)
        ahead = t[order:] + tau_ms * 1e-3
        assert np.abs(wrong.dc[order:] - poly(ahead) - 1e-3 * ahead ** (order + 1)).max() > 1e-12


def test_kf_adc_recovers_the_fir_inverse_of_a_linear_plant(rng):
    # the ideal actuator is the linear plant d^m_{k+1} = d^c_k, whose inverse is theta = [1, 0, 0, 0];
    # a white desired signal excites every direction of the 4-tap regressor
    d = 1e-3 * rng.normal(size=3000)
    spec = KfAdcController(type="kf_adc", theta0=[0.6, 0.3, -0.2, 0.1], P0=1.0, R=1e-10)
    res = simulate_tracking(d, FS, spec, FREE)
    assert res.status == "ok"
    np.testing.assert_allclose(res.xhat[-1], [1, 0, 0, 0], atol=1e-6)
    # from then on d^c = d, and d^m follows with exactly the plant's one-tick delay
    np.testing.assert_allclose(res.dc[-1000:], d[-1000:], atol=1e-8)


@pytest.mark.parametrize("spec", [
    PeController(type="pe", order=3, delay_ms=21.5),
    PeController(type="pe", order=2, delay_ms=5.0),
    KfAdcController(type="kf_adc", theta0=[297.1, -740.2, 612.9, -168.8]),
    KfAdcController(type="kf_adc", q=3, spacing=5, theta0=[3.0, -2.5, 0.5], P0=[1.0, 2.0, 3.0]),
], ids=["pe3", "pe2", "kfadc", "kfadc-L5"])
def test_kernel_matches_twin(spec):
    d = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=0.005, duration_s=1.5, ramp_s=0.5).generate(FS)
    res = simulate_tracking(d, FS, spec)
    tw = naive.naive_tracking(d.copy(), FS, 2, PlantParams(), spec)
    assert res.status == tw["status"]
    n = min(len(res.dm), tw["n"])
    np.testing.assert_allclose(res.dm[:n], tw["dm"][:n], rtol=0, atol=1e-9 * np.abs(tw["dm"]).max())
    np.testing.assert_allclose(res.dc[:n], tw["dc"][:n], rtol=0, atol=1e-9 * np.abs(tw["dc"]).max())
    if spec.type == "kf_adc":
        np.testing.assert_allclose(res.xhat[:n], tw["xhat"][:n], rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("body, field, words", [
    ("pe: {order: 5, delay_ms: 21.5}", "controllers.pe.order", "less than or equal to 4"),
    ("pe: {delay_ms: -3}", "controllers.pe.delay_ms", "greater than 0"),
    ("kf_adc: {theta0: [1.0, 2.0]}", "controllers.kf_adc", "theta0: expected 4 values"),
])
def test_bad_comparison_method_settings(tmp_path, body, field, words):
    cfg = tmp_path / "s.yaml"
    cfg.write_text(f"study: s\nsignals:\n  a: {{type: sine, frequency_hz: 2, amplitude_m: 0.005, duration_s: 1}}\n"
                   f"controllers:\n  {body}\n")
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and f"{cfg}:5: {field}" in res.output and words in res.output


def test_kf_adc_divergence_is_a_row(tmp_path):
    # wildly wrong initial taps with a huge covariance run away: a diverged row, not a crash
    cfg = tmp_path / "s.yaml"
    cfg.write_text(textwrap.dedent("""\
        study: runaway
        signals:
          sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 5.0}
        controllers:
          kf_adc: {theta0: [-40.0, 90.0, -70.0, 21.0], P0: 1.0e6}
          pe: {delay_ms: 21.5}
        """))
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1, res.output  # kf_adc's run diverges
    import pandas as pd

    df = pd.read_parquet(tmp_path / "out" / "runaway" / "indicators.parquet").set_index("controller")
    assert df.loc["kf_adc", "status"] == "diverged" and df.loc["pe", "status"] == "ok"
