"""Analytic ground accelerations (rths.ground_motions.analytic): the RTHS benchmark's chirp and a
sine, named as records (``{type: chirp, ...}``, ``{type: sine, ...}``) and evaluated at the loop's
own sample times t_k = k / f_s.

What is measured:

* the chirp's spectrum (0.1-10 Hz over 60 s at 4096 Hz): the one-sided amplitude sqrt(2) |X(f)|,
  X(f) = dt sum_k a_k exp(-2 pi i f t_k), is flat at its stationary-phase value
  A sqrt(T / (2 (f1 - f0))) within 15 % between f0 + 0.5 Hz and f1 - 0.5 Hz (measured 12.1 %, the
  Fresnel ripple; its mean within 0.06 %), and the energy above f1 + 0.5 Hz is below 0.2 % of the
  whole (measured 0.07 %);
* its instantaneous frequency, from the zero crossings (linearly interpolated between samples), is
  f0 + (f1 - f0) t / T to 1e-6 relative (measured 3e-8), after the target time too;
* the samples are the formula at k / f_s to 1e-15 relative, at 1024 and 4096 Hz;
* a vRTHS study with a chirp record validates and runs, and a changed f1_hz changes its runs'
  parameters (the store recomputes them) but not their ids;
* any chirp or sine input validates or is refused with a ValidationError / ConfigError naming
  the field (hypothesis), and a valid one samples to finite values or our ValueError.
"""

import json
import math
import os
from unittest import mock

import numpy as np
import pytest
from helpers import fuzz_settings
from hypothesis import event, given, settings
from hypothesis import strategies as st
from pydantic import TypeAdapter, ValidationError

from rths.errors import ConfigError, RthsError
from rths.ground_motions import (
    MAX_ANALYTIC_DURATION_S,
    MAX_ANALYTIC_FREQUENCY_HZ,
    ChirpRecordSpec,
    G,
    RecordSpec,
    SineRecordSpec,
    analytic,
    grid_count,
    load_record,
    resample,
    synthetic_record,
)
from rths.results.store import STALE_PARAMS, encode_run, read_run, reuse_verdict
from rths.study import load_studies
from rths.study.locations import INTERNAL_ERROR
from rths.vrths import prepare_ground_motion

RECORD = TypeAdapter(RecordSpec)
PROPS = fuzz_settings(200)


def chirp(**kw):
    return RECORD.validate_python({"type": "chirp", **kw})


def chirp_formula(t, f0, f1, T, A=1.0):
    """The benchmark's Chirp Signal block, written out in scalar arithmetic."""
    return A * math.sin(2 * math.pi * (f0 * t + (f1 - f0) * t * t / (2 * T)))


# ----------------------------------------------------------------------------------------------
# the chirp's spectrum and instantaneous frequency


def test_chirp_spectrum_is_flat_in_band_and_small_outside():
    f0, f1, T, fs, A = 0.1, 10.0, 60.0, 4096.0, 1.0
    ag, _ = prepare_ground_motion(chirp(f0_hz=f0, f1_hz=f1, duration_s=T), ".", fs, "chirp", factor=1.0)
    dt = 1.0 / fs
    X = np.fft.rfft(ag, 1 << 20) * dt  # zero-padded: 0.004 Hz between bins
    f = np.fft.rfftfreq(1 << 20, dt)
    amp = np.sqrt(2.0) * np.abs(X)  # one-sided: sum 2 |X|^2 df = sum a^2 dt = A^2 T / 2
    stationary = A * math.sqrt(T / (2 * (f1 - f0)))
    band = (f >= f0 + 0.5) & (f <= f1 - 0.5)
    assert np.max(np.abs(amp[band] / stationary - 1)) < 0.15
    assert np.mean(amp[band]) / stationary == pytest.approx(1.0, abs=0.01)
    energy = np.abs(X) ** 2
    assert energy[f > f1 + 0.5].sum() / energy.sum() < 0.002
    one_sided = 2 * energy.sum() - energy[0] - energy[-1]  # the 0 and Nyquist bins once
    assert one_sided * (f[1] - f[0]) == pytest.approx(np.sum(ag ** 2) * dt, rel=1e-9)  # Parseval


def _zero_crossing_frequency(a, fs):
    """(midpoint times, 1 / (2 x time between crossings)): exact for a linear chirp's crossings."""
    neg = np.signbit(a)
    i = np.nonzero(neg[1:] != neg[:-1])[0]
    i = i[a[i] != 0.0]
    tc = (i - a[i] / (a[i + 1] - a[i])) / fs
    return 0.5 * (tc[1:] + tc[:-1]), 0.5 / np.diff(tc)


@pytest.mark.parametrize("f0, f1, T, D", [(0.1, 10.0, 60.0, 60.0),  # the quickstart's band
                                          (1.0, 5.0, 10.0, 20.0)])  # past the target time: 9 Hz at 20 s
def test_chirp_instantaneous_frequency(f0, f1, T, D):
    fs = 4096.0
    spec = chirp(f0_hz=f0, f1_hz=f1, duration_s=D, target_time_s=T)
    ag, _ = prepare_ground_motion(spec, ".", fs, "chirp", factor=1.0)
    t, f_est = _zero_crossing_frequency(ag, fs)
    expected = f0 + (f1 - f0) * t / T
    assert len(t) > 150 and t[-1] > D - 0.2  # about 2 (f0 D + (f1 - f0) D^2 / (2 T)) crossings
    np.testing.assert_allclose(f_est, expected, rtol=1e-6)
    np.testing.assert_allclose(spec.instantaneous_frequency_hz(t), expected, rtol=1e-15)


# ----------------------------------------------------------------------------------------------
# sampled at the loop's own times


@pytest.mark.parametrize("fs", [1024.0, 4096.0])
def test_samples_are_the_formula_at_k_over_fs(fs):
    # the benchmark's input file: 0.1-40 Hz over 90 s; here a target time before the end as well
    for kw in ({"f0_hz": 0.1, "f1_hz": 40.0, "duration_s": 90.0},
               {"f0_hz": 0.0, "f1_hz": 10.0, "duration_s": 12.5, "target_time_s": 10.0, "amplitude_m_s2": 2.5}):
        spec = chirp(**kw)
        T = kw.get("target_time_s", kw["duration_s"])
        ag, gm = prepare_ground_motion(spec, ".", fs, "chirp", factor=1.0)
        n = math.floor(kw["duration_s"] * fs) + 1
        assert len(ag) == n == len(gm) == grid_count(kw["duration_s"], fs)
        expected = [chirp_formula(k / fs, kw["f0_hz"], kw["f1_hz"], T, kw.get("amplitude_m_s2", 1.0)) for k in range(n)]
        np.testing.assert_allclose(ag, expected, rtol=1e-15, atol=0)
        np.testing.assert_array_equal(gm.t, np.arange(n) / fs)
    sine = RECORD.validate_python({"type": "sine", "frequency_hz": 3.7, "amplitude_m_s2": 0.8, "duration_s": 7.3})
    ag, _ = prepare_ground_motion(sine, ".", fs, "sine", factor=1.0)
    n = math.floor(7.3 * fs) + 1
    np.testing.assert_allclose(ag, [0.8 * math.sin(2 * math.pi * 3.7 * (k / fs)) for k in range(n)], rtol=1e-15, atol=0)


def test_each_rate_gets_its_own_samples_not_an_interpolation():
    spec = chirp(f0_hz=0.1, f1_hz=40.0, duration_s=20.0)
    slow, _ = prepare_ground_motion(spec, ".", 1024.0, "c", factor=1.0)
    fast, _ = prepare_ground_motion(spec, ".", 4096.0, "c", factor=1.0)
    np.testing.assert_array_equal(fast[::4], slow)  # 4k / 4096 = k / 1024 exactly
    between = fast[2::4]  # halfway between the 1024 Hz samples: the formula, not their mean
    expected = [chirp_formula((4 * k + 2) / 4096.0, 0.1, 40.0, 20.0) for k in range(len(between))]
    np.testing.assert_allclose(between, expected, rtol=1e-15, atol=0)
    interpolated = 0.5 * (slow[:-1] + slow[1:])
    # what a record resampled from the 1024 Hz samples would have had: off by up to 1 - cos(pi 40 / 1024)
    assert np.max(np.abs(between - interpolated)) > 0.005


def test_length_scaling_cut_and_pad_follow_the_record_convention():
    fs = 1024.0
    spec = chirp(f0_hz=0.5, f1_hz=8.0, duration_s=5.0)
    base, _ = prepare_ground_motion(spec, ".", fs, "c", factor=1.0)
    # a record of the same length resampled at fs has the same count
    rec = synthetic_record(1, duration_s=5.0, dt=0.005)
    assert len(resample(rec, fs)) == len(base) == 5121
    # factor: the benchmark's eq_intensity; pga_g: the peak of the loop's samples
    scaled, gm = prepare_ground_motion(spec, ".", fs, "c", factor=0.4)
    np.testing.assert_allclose(scaled, 0.4 * base, rtol=1e-15, atol=0)
    assert gm.pga == pytest.approx(0.4 * np.max(np.abs(base)), rel=1e-15)
    to_pga, gm = prepare_ground_motion(spec, ".", fs, "c", pga_g=0.3)
    assert np.max(np.abs(to_pga)) == pytest.approx(0.3 * G, rel=1e-15) and gm.pga / G == pytest.approx(0.3)
    # vrths.duration_s cuts (or extends with rest), pad_s appends zeros
    cut, _ = prepare_ground_motion(spec, ".", fs, "c", factor=1.0, duration_s=3.0, pad_s=1.0)
    assert len(cut) == 3073 + 1024
    np.testing.assert_array_equal(cut[:3073], base[:3073])
    assert not np.any(cut[3073:])
    longer, _ = prepare_ground_motion(spec, ".", fs, "c", factor=1.0, duration_s=7.0, pad_s=0.5)
    assert len(longer) == 7169 + 512
    np.testing.assert_array_equal(longer[:5121], base)
    assert not np.any(longer[5121:])


def test_load_record_samples_at_the_given_or_default_rate():
    spec = chirp(f0_hz=0.1, f1_hz=40.0, duration_s=90.0, name="bench")
    gm = load_record(spec)  # what a listing of records shows: the study's default rate
    assert gm.name == "bench" and len(gm) == 90 * 1024 + 1 and gm.dt == 1 / 1024 and gm.duration_s == 90.0
    assert 0.9999 < gm.pga <= 1.0 and "chirp" in gm.source and "1024" in gm.source
    assert load_record(spec, fs=4096.0, name="c4").name == "c4" and len(load_record(spec, fs=4096.0)) == 90 * 4096 + 1
    assert load_record(chirp(f0_hz=1, f1_hz=2, duration_s=1)).name == "chirp-1-2Hz"
    sine = RECORD.validate_python({"type": "sine", "frequency_hz": 2, "amplitude_m_s2": 0.5, "duration_s": 3})
    assert isinstance(sine, SineRecordSpec) and load_record(sine).name == "sine-2Hz"
    with pytest.raises(ValueError, match="duration_s: 3 s at 0.2 Hz is fewer than 2 samples"):
        load_record(sine, fs=0.2)
    with pytest.raises(ValueError, match=r"fs: expected a positive sample rate"):
        load_record(sine, fs=float("nan"))


# ----------------------------------------------------------------------------------------------
# validation


def test_validation_names_the_field():
    cases = [
        ({"type": "chirp", "f0_hz": -1, "f1_hz": 10, "duration_s": 5}, ("chirp", "f0_hz"),
         "greater than or equal to 0"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 0, "duration_s": 5}, ("chirp", "f1_hz"), "greater than 0"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": 0}, ("chirp", "duration_s"), "greater than 0"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": 1e9}, ("chirp", "duration_s"),
         "less than or equal"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 2e5, "duration_s": 5}, ("chirp", "f1_hz"), "less than or equal"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": 5, "target_time_s": -1}, ("chirp", "target_time_s"),
         "greater than 0"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": 5, "target_time_s": 1e-9}, ("chirp",),
         "target_time_s: the frequency reaches 4.95e+10 Hz at duration_s = 5 s"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": 5, "amplitude_m_s2": 0},
         ("chirp", "amplitude_m_s2"), "greater than 0"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": float("inf")}, ("chirp", "duration_s"), "finite"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10}, ("chirp", "duration_s"), "required"),
        ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": 5, "frequency_hz": 2}, ("chirp", "frequency_hz"),
         "Extra inputs"),
        ({"type": "sine", "frequency_hz": 2, "duration_s": 5}, ("sine", "amplitude_m_s2"), "required"),
        ({"type": "sine", "frequency_hz": 0, "amplitude_m_s2": 1, "duration_s": 5}, ("sine", "frequency_hz"),
         "greater than 0"),
        ({"type": "sine", "frequency_hz": 2, "amplitude_m_s2": 1, "duration_s": 5, "f0_hz": 1}, ("sine", "f0_hz"),
         "Extra inputs"),
    ]
    for raw, loc, text in cases:
        with pytest.raises(ValidationError) as ei:
            RECORD.validate_python(raw)
        err = ei.value.errors()[0]
        assert err["loc"] == loc and text in err["msg"], (raw, err)
    # the limits themselves are accepted
    chirp(f0_hz=0, f1_hz=MAX_ANALYTIC_FREQUENCY_HZ, duration_s=MAX_ANALYTIC_DURATION_S)
    assert MAX_ANALYTIC_DURATION_S == 5000.0
    assert isinstance(chirp(f0_hz=10, f1_hz=0.1, duration_s=5), ChirpRecordSpec)  # a down-sweep, as Simulink's


def test_config_errors_name_file_line_and_field(tmp_path):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(VRTHS.format(chirp="{type: chirp, f0_hz: 0.1, f1_hz: -10, duration_s: 5}") +
                   "    s: {type: sine, frequency_hz: 2, duration_s: 5, target_time_s: 1}\n")
    with pytest.raises(ConfigError) as ei:
        load_studies(cfg)
    msg = str(ei.value)
    assert f"{cfg}:11: vrths.records.chirp.f1_hz: Input should be greater than 0 (found -10)" in msg
    assert f"{cfg}:12: vrths.records.s.amplitude_m_s2: Field required" in msg
    assert f"{cfg}:12: vrths.records.s.target_time_s: unknown key" in msg
    cfg.write_text(VRTHS.format(chirp="{type: chrip, f0_hz: 0.1, f1_hz: 10, duration_s: 5}"))
    with pytest.raises(ConfigError, match=r"c.yaml:11: vrths.records.chirp: expected a record: .*\{type: chirp, "
                                          r"f0_hz: \.\.\., f1_hz: \.\.\., duration_s: \.\.\.\}, \{type: sine"):
        load_studies(cfg)
    # a run's length at the study's rate is bounded as for any record (MAX_TICKS), the record named
    cfg.write_text(VRTHS.format(chirp="{type: chirp, f0_hz: 0.1, f1_hz: 10, duration_s: 5000}").replace(
        "sample_rate_hz: 1024", "sample_rate_hz: 8192"))
    with pytest.raises(ConfigError, match=r"c.yaml:11: vrths.records.chirp: 5000.5 s at 8192 Hz is 4.1e\+07 ticks"):
        load_studies(cfg)


def test_the_config_schema_knows_the_new_forms():
    """The schema generated from the models (``rths schema``; rths/examples/schema.json is
    regenerated from it separately) accepts a chirp and a sine record and flags a bad one."""
    import jsonschema

    from rths.json_schema import config_schema

    validator = jsonschema.Draft7Validator(config_schema())

    def study(record):
        return {"study": "a", "controllers": {"none": {}}, "vrths": {"records": {"r": record}}}

    for good in ({"type": "chirp", "f0_hz": 0.1, "f1_hz": 40, "duration_s": 90},
                 {"type": "chirp", "f0_hz": 0, "f1_hz": 10, "duration_s": 20, "target_time_s": 10, "amplitude_m_s2": 2},
                 {"type": "sine", "frequency_hz": 2, "amplitude_m_s2": 0.5, "duration_s": 10, "name": "s"}):
        assert not list(validator.iter_errors(study(good))), good
    for bad in ({"type": "chirp", "f0_hz": 0.1, "f1_hz": -1, "duration_s": 90},
                {"type": "chirp", "f0_hz": 0.1, "f1_hz": 10, "duration_s": 9000},
                {"type": "sine", "frequency_hz": 2, "duration_s": 10},
                {"type": "sine", "frequency_hz": 2, "amplitude_m_s2": 1, "duration_s": 10, "seed": 1}):
        assert list(validator.iter_errors(study(bad))), bad


# ----------------------------------------------------------------------------------------------
# a study

VRTHS = """\
study: chirp_vrths
sample_rate_hz: 1024
controllers:
  none: {{}}
  proposed: {{kp: 2.0, ki: 1.0}}
vrths:
  structure: {{preset: paper_3story}}
  scaling: {{factor: [0.4]}}
  pad_s: 0.5
  records:
    chirp: {chirp}
"""


def test_vrths_study_with_a_chirp_validates_runs_and_tracks_f1(tmp_path):
    from rths.run.execute import execute_run

    cfg = tmp_path / "c.yaml"
    cfg.write_text(VRTHS.format(chirp="{type: chirp, f0_hz: 0.1, f1_hz: 10, duration_s: 5}"))
    study = load_studies(cfg)[0]
    assert [(r["signal"], r["controller"]) for r in study.runs] == [("chirp@0.4x", "none"), ("chirp@0.4x", "proposed")]
    run = study.runs[0]
    assert run["columns"]["record"] == "chirp" and run["ticks"] == round(5.5 * 1024)
    assert run["params"]["vrths"]["record"] == {"type": "chirp", "f0_hz": 0.1, "f1_hz": 10.0, "duration_s": 5.0,
                                                "target_time_s": None, "amplitude_m_s2": 1.0, "name": None}
    rows = [execute_run(r, str(tmp_path), None) for r in study.runs]
    for row in rows:
        assert row["status"] == "ok", row["message"]
        assert row["record"] == "chirp"
        assert 0 < row["j2_nrms_pct"] < 100 and 0 < row["j4_nrms_floor1_pct"] < 100
        assert row["pga_g"] == pytest.approx(0.4 / G, rel=1e-3)  # factor 0.4 on a 1 m/s^2 chirp
    assert rows[1]["j2_nrms_pct"] < rows[0]["j2_nrms_pct"]  # the proposed controller tracks better than none
    # a changed f1_hz: the same configured runs (ids), other parameters, so a stored run is stale
    other = load_studies(cfg, ["vrths.records.chirp.f1_hz=8"])[0]
    assert [r["run_id"] for r in other.runs] == [r["run_id"] for r in study.runs]
    for old, new in zip(study.runs, other.runs):
        assert new["params"]["vrths"]["record"]["f1_hz"] == 8.0 and new["params"] != old["params"]
        code = {"sources": "x"}
        path = tmp_path / f"{old['run_id']}.json"
        path.write_bytes(encode_run(old, {"status": "ok"}, code))
        assert reuse_verdict(read_run(path), old, code, True) is None
        assert reuse_verdict(read_run(path), new, code, True) == STALE_PARAMS
    # the same with the target time, the amplitude and the form
    for override in ("vrths.records.chirp.target_time_s=4", "vrths.records.chirp.amplitude_m_s2=2"):
        changed = load_studies(cfg, [override])[0]
        assert all(a["params"] != b["params"] for a, b in zip(changed.runs, study.runs))


def test_benchmark_chirp_and_reference_response_signal(tmp_path):
    # the README's example: the benchmark's input-file chirp with its eq_intensity
    cfg = tmp_path / "b.yaml"
    cfg.write_text(VRTHS.format(chirp="{type: chirp, f0_hz: 0.1, f1_hz: 40, duration_s: 90}"))
    study = load_studies(cfg)[0]
    assert study.runs[0]["params"]["vrths"]["factor"] == 0.4 and study.runs[0]["ticks"] == round(90.5 * 1024)
    # a Dis.1-3 signal from a sine record: scaled to its pga_g, evaluated at the study's rate
    cfg.write_text("study: dis\nsample_rate_hz: 512\ncontrollers: {none: {}}\nsignals:\n"
                   "  dis: {type: reference_response, pga_g: 0.2, pad_s: 1,\n"
                   "        record: {type: sine, frequency_hz: 1.5, amplitude_m_s2: 3, duration_s: 4}}\n")
    study = load_studies(cfg)[0]
    (run,) = study.runs
    assert run["params"]["signal"]["record"]["type"] == "sine" and run["ticks"] == 5 * 512
    from rths.signals import ReferenceResponseSignal

    sig = ReferenceResponseSignal.model_validate(run["params"]["signal"])
    d = sig.generate(512.0, tmp_path)
    assert len(d) == 4 * 512 + 1 + 512 and np.all(np.isfinite(d)) and np.max(np.abs(d)) > 1e-4


# ----------------------------------------------------------------------------------------------
# any input (hypothesis)

JUNK = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True, allow_infinity=True),
                 st.text(max_size=6), st.lists(st.integers(), max_size=2), st.dictionaries(st.text(max_size=3),
                                                                                           st.integers(), max_size=2))


def _mostly(good, *rare):
    """``good`` 19 times in 20, else one of ``rare`` (default: anything)."""
    rare = rare or (JUNK,)
    return st.integers(0, 19).flatmap(lambda i: good if i else st.one_of(*rare))


def _number(low, high):
    """Mostly plausible numbers (in or near the valid range), now and then an edge or anything."""
    edge = st.sampled_from([0, -1, 1e-300, 1e300, MAX_ANALYTIC_FREQUENCY_HZ, 1.01 * MAX_ANALYTIC_FREQUENCY_HZ,
                            MAX_ANALYTIC_DURATION_S, 1.01 * MAX_ANALYTIC_DURATION_S])
    return _mostly(st.one_of(st.floats(low, high), st.integers(int(low), int(high))), edge, JUNK)


def _positive(high):
    return _number(0.01, high)  # plausible values above 0 (0 itself is one of the edges)


FIELDS = {
    "chirp": {"f0_hz": _number(0, 100), "f1_hz": _positive(100), "duration_s": _positive(200),
              "target_time_s": _positive(200), "amplitude_m_s2": _positive(10),
              "name": _mostly(st.none() | st.text(max_size=8))},
    "sine": {"frequency_hz": _positive(100), "amplitude_m_s2": _positive(10), "duration_s": _positive(200),
             "name": _mostly(st.none() | st.text(max_size=8))},
}


@st.composite
def analytic_input(draw):
    kind = draw(st.sampled_from(["chirp", "sine"]))
    raw = {"type": draw(_mostly(st.just(kind), st.sampled_from(["file", "synthetic", "chirp", "sine", None, 3])))}
    for key, values in FIELDS[kind].items():
        if draw(st.integers(0, 19)):  # each key present most of the time
            raw[key] = draw(values)
    if not draw(st.integers(0, 9)):
        raw[draw(st.sampled_from(["seed", "path", "builtin", "f2_hz", "x"]))] = draw(JUNK)
    return raw


@PROPS
@given(raw=analytic_input(), fs=st.one_of(st.floats(0.01, 5000.0), st.sampled_from([1024.0, 4096.0])),
       scaling=st.one_of(st.floats(0.01, 2.0).map(lambda v: {"pga_g": v}),
                         st.floats(-3, 3).map(lambda v: {"factor": v})))
def test_any_input_validates_or_is_refused_by_our_errors(raw, fs, scaling):
    try:
        spec = RECORD.validate_python(raw)
    except ValidationError as exc:
        for err in exc.errors():
            assert err["msg"] and (err["loc"] or err["type"] == "record_form"), err  # () only for the form itself
            if err["type"] == "value_error":  # our own checks name the field they are about
                assert err["msg"].split(", ", 1)[1].split(":")[0] in ("target_time_s",), err
        event("refused")
        return
    assert isinstance(spec, (ChirpRecordSpec, SineRecordSpec))
    if isinstance(spec, ChirpRecordSpec):  # the frequency is bounded over the whole record, past T too
        assert np.max(np.abs(spec.instantaneous_frequency_hz([0.0, spec.duration_s]))) <= MAX_ANALYTIC_FREQUENCY_HZ
    # sampled at a rate: finite samples, or our ValueError (too few / too many samples) naming duration_s
    with mock.patch.object(analytic, "MAX_ANALYTIC_SAMPLES", 200_000):
        try:
            ag, gm = prepare_ground_motion(spec, ".", fs, "r", **scaling, pad_s=0.25)
        except RthsError as exc:  # a record of zeros scaled to a PGA
            assert "pga_g" in scaling and "all zeros" in str(exc)
            event("valid: all zeros")
            return
        except ValueError as exc:
            # too few / too many samples; or a PGA that a peak of 1e-308 m/s^2 cannot be scaled to
            assert str(exc).startswith("duration_s: ") or (
                "pga_g" in scaling and str(exc) == "scale factor: expected a finite number, found inf"), exc
            event("valid: refused at its rate")
            return
    event("valid: sampled")
    assert len(ag) == grid_count(spec.duration_s, fs) + round(0.25 * fs) and np.all(np.isfinite(ag))
    assert np.max(np.abs(gm.accel)) <= (1 + 1e-12) * spec.amplitude_m_s2 * abs(scaling.get("factor", 1.0)) or \
        "pga_g" in scaling


CONFIG = """\
study: fuzz
sample_rate_hz: 1024
controllers: {{none: {{}}}}
signals:
  dis: {{type: reference_response, record: {record}}}
vrths:
  records: {{r: {record}}}
  scaling: {{factor: [0.4]}}
"""


@settings(PROPS, max_examples=int(os.environ.get("RTHS_FUZZ_EXAMPLES", "100")))
@given(raw=analytic_input())
def test_any_input_in_a_config_loads_or_raises_config_error(tmp_path_factory, raw):
    folder = tmp_path_factory.mktemp("cfg")
    cfg = folder / "c.yaml"
    cfg.write_text(CONFIG.format(record=json.dumps(raw, allow_nan=True, ensure_ascii=False).replace("NaN", ".nan")
                                 .replace("-Infinity", "-.inf").replace("Infinity", ".inf")))
    try:
        (study,) = load_studies(cfg)
    except ConfigError as exc:
        for loc, msg in exc.issues:
            assert str(cfg) in loc and INTERNAL_ERROR not in msg, (loc, msg)
        event("refused")
        return
    event("loaded")
    assert {r["signal"] for r in study.runs} == {"dis", "r@0.4x"}
    for r in study.runs:
        rec = r["params"]["vrths"]["record"] if "vrths" in r["params"] else r["params"]["signal"]["record"]
        # every field of the input in the run's parameters (the name as YAML reads it: it folds line breaks)
        expected = RECORD.validate_python(raw).model_dump(mode="json")
        assert {k: v for k, v in rec.items() if k != "name"} == {k: v for k, v in expected.items() if k != "name"}
        assert (rec["name"] is None) == (expected["name"] is None)
