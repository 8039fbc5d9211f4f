"""Tracking indicators J1-J3 (rths.indicators, spec 4.1) on hand-computed cases and against the
naive loop-over-lags twin."""

import math

import numpy as np
import pytest
from naive import naive_indicators
from pydantic import ValidationError

from rths.indicators import IndicatorSettings, Window, delay_samples, tracking_indicators

FS = 1024.0
SEED = IndicatorSettings()
SILVA = IndicatorSettings(profile="silva2020")


def burst(n=1024, fs=FS, f=6.0, seed=None):
    """A Hann-windowed 6 Hz burst in the middle of an n-sample record, zero at both ends.

    Its whole energy lies inside the record for any shift up to n/4, so sum_k d_k d_{k+s} is the
    full autocorrelation, which is < its value at s = 0 for every s != 0 (Cauchy-Schwarz, strict
    for a finite burst): a pure delay is recovered exactly.
    """
    t = np.arange(n) / fs
    w = np.zeros(n)
    i0, i1 = n // 4, 3 * n // 4
    w[i0:i1] = np.hanning(i1 - i0)
    return 5e-3 * w * np.sin(2 * np.pi * f * t)


def shift(d, n):
    """d delayed by n samples (n > 0: lag, n < 0: lead), zero-filled."""
    out = np.zeros_like(d)
    if n >= 0:
        out[n:] = d[: len(d) - n]
    else:
        out[:n] = d[-n:]
    return out


# ----------------------------------------------------------------------------------------------
# J1
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [0, 1, 7, 22, 51])
@pytest.mark.parametrize("settings", [SEED, SILVA], ids=["seed", "silva2020"])
def test_pure_delay_gives_exact_j1(n, settings):
    """d^m_k = d_{k-n}: J1 = n / fs exactly (in ms), both profiles, up to the 50 ms (51-sample) range."""
    d = burst()
    j = tracking_indicators(d, shift(d, n), FS, settings)
    assert j["j1_delay_ms"] == 1e3 * n / FS


@pytest.mark.parametrize("n", [3, 12])
def test_delay_with_gain_and_white_noise_signal(n, rng):
    """A random (white) desired signal, d^m = 0.7 d_{k-n}: still exactly n (both profiles)."""
    d = rng.normal(size=2000)
    dm = 0.7 * shift(d, n)
    assert tracking_indicators(d, dm, FS)["j1_delay_ms"] == 1e3 * n / FS
    assert tracking_indicators(d, dm, FS, SILVA)["j1_delay_ms"] == 1e3 * n / FS


def test_lead_gives_negative_j1_in_seed_profile_only():
    """d^m_k = d_{k+5} (a lead): seed J1 = -5/fs; silva2020 searches lags 0.. only and reports 0
    (a smooth pulse: its correlation coefficient falls off monotonically away from the lead)."""
    t = np.arange(1024) / FS
    d = np.exp(-0.5 * ((t - 0.5) / 0.05) ** 2)  # Gaussian pulse, no oscillation
    dm = shift(d, -5)
    assert tracking_indicators(d, dm, FS)["j1_delay_ms"] == -1e3 * 5 / FS
    assert tracking_indicators(d, dm, FS, SILVA)["j1_delay_ms"] == 0.0
    d6 = burst()
    assert tracking_indicators(d6, shift(d6, -9), FS)["j1_delay_ms"] == -1e3 * 9 / FS


def test_j1_hand_computed_small_case():
    """fs = 1000 Hz, max lag 3 ms = 3 samples, d^m = d delayed by one sample:

    d  = [0, 1, 0, -1, 0, 1, 0, -1]
    dm = [0, 0, 1, 0, -1, 0, 1, 0]
    sum_k d_k dm_{k+h}:  h=-3: 2, h=-2: 0, h=-1: -3, h=0: 0, h=1: 3, h=2: 0, h=3: -2
    -> argmax h = 1: J1 = 1.0 ms.
    """
    d = np.array([0, 1, 0, -1, 0, 1, 0, -1], float)
    dm = np.array([0, 0, 1, 0, -1, 0, 1, 0], float)
    sums = {h: sum(d[k] * dm[k + h] for k in range(8) if 0 <= k + h < 8) for h in range(-3, 4)}
    assert sums == {-3: 2.0, -2: 0.0, -1: -3.0, 0: 0.0, 1: 3.0, 2: 0.0, 3: -2.0}
    j = tracking_indicators(d, dm, 1000.0, IndicatorSettings(max_lag_ms=3.0))
    assert j["j1_delay_ms"] == 1.0
    # e = [0, 1, -1, -1, 1, 1, -1, -1]: sum e^2 = 7, sum d^2 = 4
    assert j["j2_nrms_pct"] == pytest.approx(100 * math.sqrt(7 / 4), rel=1e-14)
    assert j["j2_nrms_pct"] == pytest.approx(132.28757, abs=1e-5)
    assert j["j3_peak_pct"] == 100.0


def test_j1_unnormalised_sum_prefers_zero_lag_on_a_ramp():
    """d = [1, 2, 3, 4], dm = [0, 1, 2, 3] (a one-sample delay of a ramp):

    sum_k d_k dm_{k+h}: h=-1: 2*0+3*1+4*2 = 11; h=0: 0+2+6+12 = 20; h=1: 1+4+9 = 14; h=2: 2+6 = 8.
    The seed profile's raw sum peaks at h = 0, so J1 = 0 (what eq. 21 literally gives).
    """
    d = np.array([1, 2, 3, 4], float)
    dm = np.array([0, 1, 2, 3], float)
    assert delay_samples(d, dm, 2) == 0
    j = tracking_indicators(d, dm, 1000.0, IndicatorSettings(max_lag_ms=2.0))
    assert j["j1_delay_ms"] == 0.0
    # e = [1, 1, 1, 1]: J2 = sqrt(4 / 30), J3 = 1 / 4
    assert j["j2_nrms_pct"] == pytest.approx(100 * math.sqrt(4 / 30), rel=1e-14)
    assert j["j3_peak_pct"] == pytest.approx(25.0, rel=1e-14)


def test_j1_search_range_is_bounded():
    """A 60-sample delay is outside the default 50 ms (51-sample) search: |J1| <= 51/fs."""
    d = burst()
    j = tracking_indicators(d, shift(d, 60), FS)["j1_delay_ms"]
    assert abs(j) <= 1e3 * 51 / FS
    # with a wider range it is found
    assert tracking_indicators(d, shift(d, 60), FS, IndicatorSettings(max_lag_ms=70))["j1_delay_ms"] == 1e3 * 60 / FS


# ----------------------------------------------------------------------------------------------
# J2, J3
# ----------------------------------------------------------------------------------------------


def test_j2_j3_hand_computed():
    """d = [1, -2, 3, -4, 2], dm = [0.5, -2, 2, -4.5, 2] -> e = [0.5, 0, 1, 0.5, 0].

    seed:  J2 = 100 sqrt(1.5 / 34) = 21.004201 %,  J3 = 100 * 1 / 4 = 25 %.
    silva2020: mean(e) = 0.4, var(e) = 0.7/5 = 0.14; mean(d) = 0, var(d) = 34/5 = 6.8;
           J2 = 100 sqrt(0.14 / 6.8) = 14.348601 %;  J3 the same 25 %.
    """
    d = np.array([1, -2, 3, -4, 2], float)
    dm = np.array([0.5, -2, 2, -4.5, 2], float)
    j = tracking_indicators(d, dm, 1000.0, IndicatorSettings(max_lag_ms=1.0))
    assert j["j2_nrms_pct"] == pytest.approx(21.004201, abs=1e-6)
    assert j["j3_peak_pct"] == pytest.approx(25.0, rel=1e-14)
    js = tracking_indicators(d, dm, 1000.0, IndicatorSettings(profile="silva2020", max_lag_ms=1.0))
    assert js["j2_nrms_pct"] == pytest.approx(14.348601, abs=1e-6)
    assert js["j3_peak_pct"] == pytest.approx(25.0, rel=1e-14)


def test_silva2020_j2_uses_std_seed_uses_rms():
    """A constant offset c: silva2020 J2 (std, mean removed) = 0; seed J2 = 100 |c| sqrt(N / sum d^2)."""
    d = np.sin(2 * np.pi * 2.0 * np.arange(1024) / FS)
    dm = d + 0.1
    assert tracking_indicators(d, dm, FS, SILVA)["j2_nrms_pct"] == pytest.approx(0.0, abs=1e-10)
    seed = tracking_indicators(d, dm, FS)["j2_nrms_pct"]
    assert seed == pytest.approx(100 * 0.1 * math.sqrt(len(d) / np.sum(d * d)), rel=1e-12)
    assert seed == pytest.approx(100 * 0.1 * math.sqrt(2), rel=1e-3)  # sum d^2 = N/2 for whole cycles


def test_perfect_tracking_is_zero():
    d = burst()
    j = tracking_indicators(d, d.copy(), FS)
    assert j == {"j1_delay_ms": 0.0, "j2_nrms_pct": 0.0, "j3_peak_pct": 0.0, "ate_max_mm": 0.0, "ate_mean_mm": 0.0}


@pytest.mark.parametrize("settings", [SEED, SILVA], ids=["seed", "silva2020"])
def test_zero_desired_signal_gives_nan(settings):
    d = np.zeros(100)
    dm = np.linspace(0, 1e-3, 100)
    j = tracking_indicators(d, dm, FS, settings)
    assert math.isnan(j["j2_nrms_pct"]) and math.isnan(j["j3_peak_pct"])
    assert j["j1_delay_ms"] == 0.0  # a flat correlation reports no delay


# ----------------------------------------------------------------------------------------------
# window
# ----------------------------------------------------------------------------------------------


def test_window_excludes_a_transient():
    """d^m = d except a 20 mm spike in the first 0.5 s: with the window from 0.5 s all J are 0."""
    t = np.arange(2048) / FS
    d = 5e-3 * np.sin(2 * np.pi * 2.0 * t)
    dm = d.copy()
    dm[100:120] += 0.02
    whole = tracking_indicators(d, dm, FS)
    assert whole["j3_peak_pct"] == pytest.approx(100 * 0.02 / np.max(np.abs(d)), rel=1e-3)
    after = tracking_indicators(d, dm, FS, IndicatorSettings(window=Window(start_s=0.5)))
    assert after == {"j1_delay_ms": 0.0, "j2_nrms_pct": 0.0, "j3_peak_pct": 0.0, "ate_max_mm": 0.0, "ate_mean_mm": 0.0}
    # the absolute tracking error |d - d^m| [mm]: 20 mm peak, 20 of 2048 samples off
    assert whole["ate_max_mm"] == pytest.approx(20.0)
    assert whole["ate_mean_mm"] == pytest.approx(20.0 * 20 / 2048)
    # a window [0.05, 0.5) s is exactly samples round(0.05 fs) .. round(0.5 fs) - 1
    w = IndicatorSettings(window=Window(start_s=0.05, end_s=0.5))
    i0, i1 = round(0.05 * FS), round(0.5 * FS)
    assert tracking_indicators(d, dm, FS, w) == tracking_indicators(d[i0:i1], dm[i0:i1], FS)


def test_window_validation():
    with pytest.raises(ValidationError):
        Window(start_s=1.0, end_s=0.5)
    with pytest.raises(ValidationError):
        Window(start_s=-0.1)
    with pytest.raises(ValueError, match="fewer than 2 samples"):
        tracking_indicators(np.ones(100), np.ones(100), FS, IndicatorSettings(window=Window(start_s=10.0)))


# ----------------------------------------------------------------------------------------------
# against the naive twin
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("profile", ["seed", "silva2020"])
def test_matches_naive_indicators(profile, rng):
    """Delayed, scaled, noisy copies of a chirp-like signal: J1 identical, J2/J3 to 1e-12."""
    t = np.arange(600) / FS
    d = 5e-3 * np.sin(2 * np.pi * (1.0 * t + 4.0 * t**2))
    for n in (0, 4, 15):
        dm = 0.95 * shift(d, n) + 2e-4 * rng.normal(size=len(d))
        got = tracking_indicators(d, dm, FS, IndicatorSettings(profile=profile, max_lag_ms=20.0))
        j1, j2, j3 = naive_indicators(d, dm, FS, round(20e-3 * FS), profile)
        assert got["j1_delay_ms"] == j1
        assert got["j2_nrms_pct"] == pytest.approx(j2, rel=1e-12)
        assert got["j3_peak_pct"] == pytest.approx(j3, rel=1e-12)
