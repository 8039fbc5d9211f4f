"""Desired-displacement signals (rths.signals): sine, chirp, cosine ramp, CSV files."""

import math

import numpy as np
import pytest
from helpers import write
from pydantic import TypeAdapter, ValidationError

from rths.errors import InputFileError
from rths.signals import ChirpSignal, CsvSignal, SignalSpec, SineSignal, read_displacement_csv

FS = 1024.0


# ----------------------------------------------------------------------------------------------
# sine and chirp
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("duration, fs, n", [(1.5, 1024.0, 1536), (0.1, 1000.0, 100), (2.0, 512.0, 1024),
                                             (1.0 / 3.0, 1000.0, 333)])
def test_sample_count(duration, fs, n):
    """round(T fs) samples at t_k = k / fs."""
    s = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=1e-3, duration_s=duration)
    c = ChirpSignal(type="chirp", f0_hz=1.0, f1_hz=5.0, amplitude_m=1e-3, duration_s=duration)
    assert len(s.generate(fs)) == n
    assert len(c.generate(fs)) == n


def test_sine_values():
    """2 Hz, 5 mm at 1024 Hz: d_0 = 0, d_128 = +A (quarter period), d_384 = -A, d_256 ~ 0."""
    d = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=5e-3, duration_s=1.0).generate(FS)
    assert d[0] == 0.0
    assert d[128] == pytest.approx(5e-3, rel=1e-15)
    assert d[384] == pytest.approx(-5e-3, rel=1e-15)
    assert abs(d[256]) < 1e-17
    k = np.arange(1024)
    np.testing.assert_allclose(d, 5e-3 * np.sin(2 * np.pi * 2.0 * k / 1024), rtol=0, atol=1e-18)


def test_chirp_values_and_instantaneous_frequency():
    """d = A sin(2 pi (f0 t + (f1 - f0) t^2 / (2T))); f_inst(t) = f0 + (f1 - f0) t / T.

    Checked three ways: the samples against the formula; the phase derivative; and the zero
    crossings of the generated samples (phase = m pi), whose spacing gives the local frequency.
    """
    f0, f1, T, A = 1.0, 9.0, 2.0, 5e-3
    sig = ChirpSignal(type="chirp", f0_hz=f0, f1_hz=f1, amplitude_m=A, duration_s=T)
    d = sig.generate(FS)
    t = np.arange(len(d)) / FS
    np.testing.assert_allclose(d, A * np.sin(2 * np.pi * (f0 * t + (f1 - f0) * t**2 / (2 * T))), rtol=0, atol=1e-17)
    # phase derivative
    tt = np.array([0.0, 0.5, 1.0, 1.5, 2.0])
    eps = 1e-6
    f_inst = (sig.phase(tt + eps) - sig.phase(tt - eps)) / (2 * eps) / (2 * np.pi)
    np.testing.assert_allclose(f_inst, f0 + (f1 - f0) * tt / T, rtol=1e-8)
    # zero crossings: total phase 2 pi (f0 T + (f1 - f0) T / 2) = 2 pi * 10 -> 20 half cycles
    sgn = np.sign(d[1:])  # d[0] = 0 exactly
    crossings = np.nonzero(np.diff(sgn) != 0)[0]
    assert len(crossings) == 19  # the 20th half cycle ends at t = T, outside the samples
    # linear interpolation of the crossing times; local frequency = 1 / (2 * half-period)
    k = crossings + 1
    tc = (k + d[k] / (d[k] - d[k + 1])) / FS
    mid = 0.5 * (tc[1:] + tc[:-1])
    f_local = 1.0 / (2.0 * np.diff(tc))
    np.testing.assert_allclose(f_local, f0 + (f1 - f0) * mid / T, rtol=2e-3)


def test_cosine_ramp():
    """Envelope 0.5 (1 - cos(pi t / ramp)) for t < ramp, then 1: starts at 0, 0.5 at ramp/2."""
    ramp = 0.25
    s = SineSignal(type="sine", frequency_hz=3.0, amplitude_m=2e-3, duration_s=1.0, ramp_s=ramp)
    plain = SineSignal(type="sine", frequency_hz=3.0, amplitude_m=2e-3, duration_s=1.0).generate(FS)
    d = s.generate(FS)
    t = np.arange(len(d)) / FS
    env = np.where(t < ramp, 0.5 * (1 - np.cos(np.pi * t / ramp)), 1.0)
    np.testing.assert_allclose(d, env * plain, rtol=0, atol=1e-18)
    np.testing.assert_array_equal(d[t >= ramp], plain[t >= ramp])
    i_half = int(ramp / 2 * FS)  # 128: t = 0.125 s exactly
    assert d[i_half] == pytest.approx(0.5 * plain[i_half], rel=1e-14)
    # slope of the envelope is continuous (zero) at both ends of the ramp: no kick
    assert abs(d[1]) < 1e-3 * abs(plain[1])
    c = ChirpSignal(type="chirp", f0_hz=0.5, f1_hz=5.0, amplitude_m=2e-3, duration_s=1.0, ramp_s=ramp)
    c_plain = ChirpSignal(type="chirp", f0_hz=0.5, f1_hz=5.0, amplitude_m=2e-3, duration_s=1.0).generate(FS)
    np.testing.assert_allclose(c.generate(FS), env * c_plain, rtol=0, atol=1e-18)


def test_signal_validation():
    ta = TypeAdapter(SignalSpec)
    with pytest.raises(ValidationError):
        ta.validate_python({"type": "sine", "frequency_hz": -1.0, "amplitude_m": 1e-3, "duration_s": 1.0})
    with pytest.raises(ValidationError):
        ta.validate_python({"type": "sine", "frequency_hz": 1.0, "amplitude_m": 1e-3, "duration_s": 1.0, "ramp_s": -1})
    with pytest.raises(ValidationError):
        ta.validate_python({"type": "square", "frequency_hz": 1.0})
    assert isinstance(ta.validate_python({"type": "csv", "path": "x.csv"}), CsvSignal)


# ----------------------------------------------------------------------------------------------
# CSV
# ----------------------------------------------------------------------------------------------


def test_csv_header_and_interpolation(tmp_path):
    """Header skipped; (0, 0), (0.3, 3), (1.0, 10) onto a 4 Hz grid: [0, 2.5, 5, 7.5, 10] (x 1e-3).

    The segment 0.3..1.0 s has slope 10/s: x(0.5) = 3 + 2 = 5, x(0.75) = 3 + 4.5 = 7.5.
    """
    p = write(tmp_path, "time_s,displacement_m\n0.0,0.0\n0.3,3.0\n1.0,10.0\n", "sig.csv")
    t, x = read_displacement_csv(p)
    np.testing.assert_array_equal(t, [0.0, 0.3, 1.0])
    np.testing.assert_array_equal(x, [0.0, 3.0, 10.0])
    d = CsvSignal(type="csv", path=str(p), scale=1e-3).generate(4.0)
    np.testing.assert_allclose(d, 1e-3 * np.array([0.0, 2.5, 5.0, 7.5, 10.0]), rtol=1e-14, atol=1e-18)


def test_csv_time_offset_duration_and_relative_path(tmp_path):
    """Times starting at 2 s are shifted to 0; duration_s cuts; a relative path uses base_dir."""
    write(tmp_path, "2.0,0.0\n2.5,1.0\n3.0,0.0\n", name="off.csv")
    d = CsvSignal(type="csv", path="off.csv").generate(4.0, base_dir=tmp_path)
    np.testing.assert_allclose(d, [0.0, 0.5, 1.0, 0.5, 0.0], rtol=1e-14)
    d = CsvSignal(type="csv", path="off.csv", duration_s=0.6).generate(4.0, base_dir=tmp_path)
    np.testing.assert_allclose(d, [0.0, 0.5, 1.0], rtol=1e-14)  # floor(0.6 * 4) + 1 = 3 samples


def test_csv_blank_lines_and_no_header(tmp_path):
    p = write(tmp_path, "0,1\n\n0.5,2\n1.0,3\n", "sig.csv")
    t, x = read_displacement_csv(p)
    np.testing.assert_array_equal(t, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(x, [1.0, 2.0, 3.0])


def test_csv_missing_file(tmp_path):
    p = tmp_path / "nope.csv"
    with pytest.raises(InputFileError) as ei:
        read_displacement_csv(p)
    assert str(p) in str(ei.value) and "not found" in str(ei.value)
    with pytest.raises(InputFileError):
        CsvSignal(type="csv", path="nope.csv").generate(FS, base_dir=tmp_path)


@pytest.mark.parametrize("text, line, words", [
    ("time,disp\n0.0,1.0\n0.5,abc\n", 3, "expected numbers"),  # non-numeric value
    ("time,disp\n\n0.0,1.0\nx,2.0\n", 4, "expected numbers"),  # line count includes the blank line
    ("0.0,1.0\n0.5,nan\n", 2, "finite"),  # NaN
    ("0.0,1.0\n0.5,2.0\ninf,3.0\n", 3, "finite"),
    ("0.0,1.0\n0.5,2.0\n0.5,3.0\n", 3, "increase"),  # repeated time
    ("0.0,1.0\n0.5,2.0\n0.4,3.0\n", 3, "increase"),  # decreasing time
    ("0.0,1.0\n0.5\n", 2, "2 columns"),
])
def test_csv_errors_name_file_and_line(tmp_path, text, line, words):
    p = write(tmp_path, text, "sig.csv")
    with pytest.raises(InputFileError) as ei:
        read_displacement_csv(p)
    msg = str(ei.value)
    assert msg.startswith(f"{p}:{line}:"), msg
    assert words in msg
    assert ei.value.line == line and ei.value.path == str(p)


def test_csv_too_few_samples(tmp_path):
    p = write(tmp_path, "time,disp\n0.0,1.0\n", "sig.csv")
    with pytest.raises(InputFileError, match="at least 2 samples"):
        read_displacement_csv(p)


def test_csv_header_only_on_the_first_line(tmp_path):
    """A second non-numeric line is an error, not another header."""
    p = write(tmp_path, "time,disp\nunits,m\n0.0,1.0\n0.5,2.0\n", "sig.csv")
    with pytest.raises(InputFileError) as ei:
        read_displacement_csv(p)
    assert ei.value.line == 2
    assert math.isclose(read_displacement_csv(write(tmp_path, "t,x\n0,0\n1,1\n", "ok.csv"))[0][-1], 1.0)
