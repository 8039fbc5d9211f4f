"""The RTHS benchmark's sample controller (``lead_pi``: a phase lead on d, a PI on the error, both
Tustin; Silva et al. 2020): the compiled block, driven open loop on given d and d^m, against a
plain numpy/scipy twin with the converters written again in exact arithmetic; hand cases of the
filters and of the converters; closed loops on the benchmark plant and rths's servo plant; its
config errors."""

import math
import textwrap
from fractions import Fraction

import numpy as np
import pytest
from helpers import invoke, replay_loop
from pydantic import ValidationError
from scipy import signal as sps

from rths.blocks.builtin import BUILTIN
from rths.blocks.builtin.lead_pi import LeadPiBlock, lead_pi_setup
from rths.blocks.protocol import Context
from rths.controllers import LeadPiController
from rths.indicators import tracking_indicators
from rths.plant import PlantParams
from rths.sensors import BandLimitedNoise, Converter
from rths.simulate import simulate_tracking

LEAD_NUM, LEAD_DEN = [50.8316, 8570.40], [1.0, 8570.40]


# ---------------------------------------------------------------- open loop: a plant that replays d^m
# (bench_blocks.ReplayPlant: x_k = the given d^m, whatever the command)


def open_loop(spec, fs, d, dm):
    """The block's commands and histories in rths's composed (compiled) loop, d^m given."""
    loop = replay_loop(LeadPiBlock, spec, fs, d, dm)
    state = loop.states[1]
    return loop.dc, state.dff, state.dfb


# ---------------------------------------------------------------- the twin


def exact_round(v, quantum):
    """The nearest multiple of quantum, halves away from zero (Fraction arithmetic: exact)."""
    r = Fraction(abs(v)) / Fraction(quantum)
    n = math.floor(r)
    if r - n >= Fraction(1, 2):
        n += 1
    return math.copysign(float(n * Fraction(quantum)), v)


def saturate(v, limit):
    return max(-limit, min(limit, v))


def twin(fs, d, dm, num=LEAD_NUM, den=LEAD_DEN, kp=2.0, ki=95.0, limit=None, quantum=None):
    """The controller as difference equations of scipy's bilinear transfer functions, per sample in
    Python floats: y_p = D/A(lead(d)), e = A/D(y_p - d^m), d^c = PI(e); D/A quantise then saturate,
    A/D saturate then quantise."""
    bl, al = sps.bilinear(num, den, fs)
    bp, ap = sps.bilinear([kp, ki], [1.0, 0.0], fs)
    bl, al, bp, ap = (list(map(float, np.atleast_1d(v) / np.atleast_1d(a)[0])) for v, a in
                      ((bl, al), (al, al), (bp, ap), (ap, ap)))

    def dac(v):  # quantise, then saturate
        v = exact_round(v, quantum) if quantum else v
        return saturate(v, limit) if limit else v

    def adc(v):  # saturate, then quantise
        v = saturate(v, limit) if limit else v
        return exact_round(v, quantum) if quantum else v

    u1 = y1 = e1 = v1 = 0.0
    yp_out, dc = [], []
    for u, m in zip(map(float, d), map(float, dm)):
        y = bl[0] * u + bl[1] * u1 - al[1] * y1
        yp = dac(y)
        e = adc(yp - m)
        v = bp[0] * e + bp[1] * e1 - ap[1] * v1
        u1, y1, e1, v1 = u, y, e, v
        yp_out.append(yp)
        dc.append(v)
    return np.array(dc), np.array(yp_out)


def inputs(fs, seconds=4.0, seed=7):
    """d: a 5 mm chirp 0.2-20 Hz with 20 um of noise; d^m: d 0.9 times, 8 ms late, with 30 um of
    noise; then, over the last 2 %, a burst that drives the lead's output and the error past
    +/- 3.8 (d alternates between +/- 0.5 m every 7 ticks, which the lead amplifies 10-50 times;
    d^m at -/+ 1 m)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    t = np.arange(n) / fs
    f0, f1 = 0.2, 20.0
    d = 0.005 * np.sin(2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / seconds * t * t)) + rng.normal(0, 2e-5, n)
    lag = int(round(0.008 * fs))
    dm = np.concatenate([np.zeros(lag), 0.9 * d[:-lag]]) + rng.normal(0, 3e-5, n)
    burst = n - n // 50
    sign = np.where((np.arange(n - burst) // 7) % 2 == 0, 1.0, -1.0)
    d[burst:] = 0.5 * sign
    dm[burst:] = -1.0 * sign
    return d, dm, burst


@pytest.mark.parametrize("converters", [True, False])
@pytest.mark.parametrize("fs", [4096.0, 1024.0, 1000.0])  # 1000 Hz: sqrt(T) and T/2 not powers of 2
def test_the_block_is_the_twin_of_tustin_difference_equations(fs, converters):
    d, dm, burst = inputs(fs)
    spec = LeadPiController(type="lead_pi", **({} if converters else {"converters": None}))
    dc, yp, dfb = open_loop(spec, fs, d, dm)
    tdc, typ = twin(fs, d, dm, **({"limit": 3.8, "quantum": 2.0 ** -18} if converters else {}))
    # the regular part against its own scale, the burst against its own
    for part in (slice(0, burst), slice(burst, None)):
        rel = np.abs(dc[part] - tdc[part]).max() / np.abs(tdc[part]).max()
        assert rel < 1e-12, rel
        rel = np.abs(yp[part] - typ[part]).max() / np.abs(typ[part]).max()
        assert rel < 1e-12, rel
    np.testing.assert_array_equal(dfb, dc)  # the command is the PI's output
    if converters:  # the burst did reach the converters' saturation
        assert np.abs(yp[burst:]).max() == 3.8
        q = 2.0 ** -18
        inside = np.abs(yp) < 3.8  # y_p on the D/A's grid (3.8 itself is not on it: rounded, then saturated)
        np.testing.assert_array_equal(np.round(yp[inside] / q) * q, yp[inside])
        assert np.count_nonzero(~inside) > 10
    else:
        assert np.abs(yp[burst:]).max() > 4.0


def test_the_compiled_loop_and_the_plain_python_step_give_the_same_bits():
    fs = 1024.0
    d, dm, _ = inputs(fs, seconds=1.0)
    spec = LeadPiController(type="lead_pi")
    dc, yp, _ = open_loop(spec, fs, d, dm)
    s = lead_pi_setup(spec, Context(fs, len(d)))
    py = np.array([LeadPiBlock.step(s, k, d, dm[k], 0.0) for k in range(len(d))])
    np.testing.assert_array_equal(py, dc)
    np.testing.assert_array_equal(s.dff, yp)


# ---------------------------------------------------------------- hand cases


@pytest.mark.parametrize("fs", [4096.0, 1024.0])
def test_the_lead_has_unit_dc_gain_and_its_high_frequency_gain_after_tustin(fs):
    s = lead_pi_setup(LeadPiController(type="lead_pi"), Context(fs, 4))

    def gain(z):  # the discrete lead's transfer function at z
        return s.lc * s.lb / (z - s.la) + s.ld

    assert gain(1.0) == pytest.approx(1.0, rel=1e-12)
    assert gain(-1.0) == pytest.approx(50.8316, rel=1e-12)  # Tustin maps s = inf to z = -1
    # and against scipy's bilinear transfer function on the unit circle
    b, a = sps.bilinear(LEAD_NUM, LEAD_DEN, fs)
    w = np.linspace(0.01, 3.1, 7)
    _, h = sps.freqz(b, a, worN=w)
    np.testing.assert_allclose([gain(np.exp(1j * x)) for x in w], h, rtol=1e-12)
    # the pole: Tustin's image of s = -8570.4, inside the unit circle (negative: 8570.4 > 2 f_s)
    c = 8570.40 / (2 * fs)
    assert s.la == pytest.approx((1 - c) / (1 + c), rel=1e-13) and -1 < s.la < 0


@pytest.mark.parametrize("converters", [None, {}])
@pytest.mark.parametrize("fs", [4096.0, 1024.0])
def test_the_pi_step_response_is_the_trapezoidal_ramp(fs, converters):
    # d = 0 (the lead's output 0), d^m = -E: e = E at every tick (E on the A/D's grid)
    kp, ki, T, E = 2.0, 95.0, 1.0 / fs, 1000 * 2.0 ** -18
    n = 200
    spec = LeadPiController(type="lead_pi", converters=converters)
    dc, yp, _ = open_loop(spec, fs, np.zeros(n), np.full(n, -E))
    assert dc[0] == pytest.approx((kp + ki * T / 2) * E, rel=1e-14)
    k = np.arange(n)
    np.testing.assert_allclose(dc, kp * E + ki * T * (k + 0.5) * E, rtol=1e-12)
    assert not yp.any()


def test_the_internal_converters_round_halves_away_and_their_orders():
    # G_T = 1 (num = den), kp = 1, ki = 0: d^c = e = A/D(D/A(d) - d^m); a coarse grid (0.25) and a
    # saturation off it (0.9), so that saturate-then-round and round-then-saturate differ
    spec = LeadPiController(type="lead_pi", lead_numerator=[1.0, 1.0], lead_denominator=[1.0, 1.0], kp=1.0, ki=0.0,
                            converters={"saturation": 0.9, "quantum": 0.25})
    cases = [  # d, d^m, y_p, d^c
        (0.125, 0.0, 0.25, 0.25),  # a half: away from zero
        (-0.125, 0.0, -0.25, -0.25),
        (0.1, 0.0, 0.0, 0.0),
        (0.3749, 0.0, 0.25, 0.25),
        (1.2, 0.0, 0.9, 1.0),  # D/A: 1.2 -> 1.25 -> 0.9; A/D of 0.9: -> 0.9 -> 1.0
        (0.0, 0.125, 0.0, -0.25),  # the error's half: away from zero
        (0.0, -2.0, 0.0, 1.0),  # A/D: 2.0 -> 0.9 -> 1.0 (rounded then saturated would be 0.9)
        (-1.2, 0.0, -0.9, -1.0),
    ]
    d, dm, yp_hand, dc_hand = (np.array(c) for c in zip(*cases))
    dc, yp, _ = open_loop(spec, 1024.0, d, dm)
    np.testing.assert_array_equal(yp, yp_hand)
    np.testing.assert_array_equal(dc, dc_hand)


# ---------------------------------------------------------------- closed loops


def sine(fs, seconds=5.0, f=1.0, amp=0.005):
    return amp * np.sin(2 * np.pi * f * np.arange(int(seconds * fs)) / fs)


def test_it_tracks_on_the_benchmark_plant_with_its_converters_and_noise():
    fs = 4096.0
    d = sine(fs)
    plant = PlantParams(model="silva2020")
    sensors = [BandLimitedNoise(type="band_limited_noise", seed=1), Converter(type="converter")]
    res = simulate_tracking(d, fs, LeadPiController(type="lead_pi"), plant, sensors=sensors)
    # the PI alone (G_T = 1) and no controller, for scale
    pi = simulate_tracking(d, fs, LeadPiController(type="lead_pi", lead_numerator=LEAD_DEN), plant, sensors=sensors)
    none = simulate_tracking(d, fs, plant=plant, sensors=sensors)
    assert res.status == pi.status == none.status == "ok"
    j, jpi, j0 = (tracking_indicators(r.d, r.dm, fs) for r in (res, pi, none))
    # measured (1 Hz, 5 mm, 5 s): J2 2.94 %, J1 4.64 ms; the PI alone 6.56 %, 10.5 ms; none 15.6 %, 24.9 ms
    assert j["j2_nrms_pct"] < 3.5, j
    assert j["j2_nrms_pct"] < 0.5 * jpi["j2_nrms_pct"] and j["j2_nrms_pct"] < 0.25 * j0["j2_nrms_pct"], (jpi, j0)
    assert j["j1_delay_ms"] < 6.0 and jpi["j1_delay_ms"] > 8.0
    q = 2.0 ** -18
    np.testing.assert_array_equal(np.round(res.dff / q) * q, res.dff)  # y_p on the D/A's grid
    assert np.abs(res.dc - res.dfb).max() <= q / 2  # the plant got the PI's output through the sensor's D/A


def test_it_tracks_on_the_servo_plant_at_1024_hz():
    fs = 1024.0
    d = sine(fs, f=2.0)
    res = simulate_tracking(d, fs, LeadPiController(type="lead_pi", converters=None))
    none = simulate_tracking(d, fs)
    assert res.status == "ok"
    j, j0 = tracking_indicators(res.d, res.dm, fs), tracking_indicators(none.d, none.dm, fs)
    # measured (2 Hz, 5 mm, 5 s): J2 5.67 %, J1 4.9 ms; none 26.9 %, 21.5 ms
    assert j["j2_nrms_pct"] < 7.0 and j["j2_nrms_pct"] < 0.25 * j0["j2_nrms_pct"], (j, j0)


def test_an_ensemble_of_lead_pi_runs_equals_the_single_runs(monkeypatch):
    import rths.blocks.ensemble as ensemble
    from rths.blocks.ensemble import run_lanes
    from rths.simulate import prepare_tracking

    # fresh lane memory full of NaN, none reused: a history read before it is written would show
    monkeypatch.setattr(ensemble, "_POOL", [])
    monkeypatch.setattr(ensemble, "_fresh_memory", lambda n: np.full(n, np.nan))
    monkeypatch.setattr(ensemble, "ARENA_POOL_BYTES", 0)
    fs = 4096.0
    d = sine(fs, seconds=0.5)
    specs = [LeadPiController(type="lead_pi"), LeadPiController(type="lead_pi", kp=1.0),
             LeadPiController(type="lead_pi", converters=None)]
    prepared = [prepare_tracking(d, fs, s, PlantParams(model="silva2020"), sensors=[Converter(type="converter")])
                for s in specs]
    for pr, loop in zip(prepared, run_lanes(prepared)):
        assert loop.lanes == 3
        lane, alone = pr.finish(loop), pr.run()
        for name in ("dc", "dm", "dff", "da", "dfb"):
            np.testing.assert_array_equal(getattr(lane, name), getattr(alone, name))
        assert np.isfinite(lane.dc).all() and lane.status == "ok"
    assert not ensemble.NO_LANES


# ---------------------------------------------------------------- config


def test_defaults_are_the_benchmarks_and_it_is_registered():
    spec = LeadPiController(type="lead_pi")
    assert (spec.lead_numerator, spec.lead_denominator, spec.kp, spec.ki) == (LEAD_NUM, LEAD_DEN, 2.0, 95.0)
    assert (spec.converters.saturation, spec.converters.quantum) == (3.8, 2.0 ** -18)
    assert BUILTIN["controller"]["lead_pi"] is LeadPiBlock


@pytest.mark.parametrize("kw, field, message", [
    ({"lead_numerator": [1.0, 2.0, 3.0]}, "lead_numerator", "expected a first-order s-polynomial"),
    ({"lead_denominator": [8570.4]}, "lead_denominator", "expected a first-order s-polynomial"),
    ({"lead_denominator": [0.0, 8570.4]}, "lead_denominator", "expected a nonzero leading coefficient"),
    ({"lead_denominator": [1.0, -5.0]}, "lead_denominator", "expected a stable lead pole, -d0/d1 < 0, found 5"),
    ({"lead_denominator": [1.0, 0.0]}, "lead_denominator", "expected a stable lead pole"),
    ({"converters": {"quantum": 0.0}}, "converters.quantum", "greater than 0"),
])
def test_bad_settings_name_their_field(kw, field, message):
    with pytest.raises(ValidationError) as err:
        LeadPiController(type="lead_pi", **kw)
    (e,) = err.value.errors()
    assert ".".join(map(str, e["loc"])) == field and message in e["msg"], e


def test_a_config_names_the_bad_lead_polynomial_and_its_line(tmp_path):
    text = textwrap.dedent("""\
        study: lead
        sample_rate_hz: 4096
        plant: {model: silva2020}
        sensors:
          - {type: converter}
        signals:
          sine: {type: sine, frequency_hz: 1.0, amplitude_m: 0.005, duration_s: 1.0}
        controllers:
          lead_pi: {}
          mine:
            type: lead_pi
            lead_denominator: [1.0, 8570.4, 3.0]
            converters: null
        """)
    cfg = tmp_path / "lead.yaml"
    cfg.write_text(text)
    res = invoke("validate", cfg)
    assert res.exit_code == 2, res.output
    assert f"{cfg}:12: controllers.mine.lead_denominator: expected a first-order s-polynomial" in res.output, res.output
    assert "controllers.lead_pi" not in res.output  # `lead_pi: {}` takes its type from its name
    cfg.write_text(text.replace("[1.0, 8570.4, 3.0]", "[1.0, 8570.4]"))
    res = invoke("validate", cfg)
    assert res.exit_code == 0, res.output
