"""Analytic ground accelerations: the RTHS benchmark's chirp and a sine, evaluated at the loop's
own sample times t_k = k / f_s (no record to interpolate from).

The benchmark of Silva et al. (2020) offers a chirp as its fourth ground motion: Simulink's
"Chirp Signal" block,

    a(t) = A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T))),

f0 the frequency at t = 0 and f1 the frequency at the target time T; the instantaneous frequency
f0 + (f1 - f0) t / T keeps changing at the same rate after T. The benchmark multiplies it by the
record scale factor (``eq_intensity``), as a study's ``scaling`` does.

A run at f_s evaluates the formula at t_k = k / f_s for k = 0 .. floor(D f_s) (D the spec's
``duration_s``; :func:`rths.ground_motions.motion.grid_count`), the count a resampled record of
length D has; ``vrths.duration_s`` then cuts it (or extends it with rest) and ``pad_s`` appends
zeros, as for a record (:func:`on_grid`).
"""

import math

import numpy as np

from ..model_base import DEFAULT_SAMPLE_RATE_HZ
from .motion import GroundMotion, grid_count, rate_and_padding
from .synthetic import MAX_SYNTHETIC_SAMPLES

MAX_ANALYTIC_DURATION_S = MAX_SYNTHETIC_SAMPLES * 0.005
"""A chirp or sine lasts at most this long [s]: the longest synthetic record at its default step
(:data:`rths.ground_motions.synthetic.MAX_SYNTHETIC_SAMPLES` x 0.005 s); the benchmark's is 90 s."""

MAX_ANALYTIC_FREQUENCY_HZ = 1.0e5
"""The frequencies of a chirp or sine (a chirp's at every time of its duration) are at most this
[Hz]: far above any loop rate, and the phase stays below 2 pi 10^5 x 5000 rad, where float64 still
resolves it to 1e-6 rad."""

MAX_ANALYTIC_SAMPLES = 20_000_000
"""An analytic record sampled at f_s has at most this many samples (a study's run has at most
``rths.study.expand.MAX_TICKS``, the same number, and says so with the record's name first)."""

DEFAULT_RATE_HZ = DEFAULT_SAMPLE_RATE_HZ  # an analytic record's f_s when none is given
"""The rate :func:`rths.ground_motions.load_record` samples an analytic record at when it is not
given one: the default ``sample_rate_hz`` of a study (what ``duration``/PGA listings show)."""


def chirp_acceleration(t, f0_hz: float, f1_hz: float, target_time_s: float, amplitude: float = 1.0) -> np.ndarray:
    """``amplitude sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))`` at the times ``t`` [s], T = target_time_s."""
    t = np.asarray(t, dtype=np.float64)
    return amplitude * np.sin(2.0 * np.pi * (f0_hz * t + (f1_hz - f0_hz) * t * t / (2.0 * target_time_s)))


def sine_acceleration(t, frequency_hz: float, amplitude: float = 1.0) -> np.ndarray:
    """``amplitude sin(2 pi f t)`` at the times ``t`` [s]."""
    t = np.asarray(t, dtype=np.float64)
    return amplitude * np.sin(2.0 * np.pi * frequency_hz * t)


def grid_times(duration_s: float, fs: float) -> np.ndarray:
    """t_k = k / fs for k = 0 .. floor(duration_s fs): the loop's own sample times over the record.

    Raises
    ------
    ValueError
        ``fs`` not positive and finite, fewer than 2 samples, or more than
        :data:`MAX_ANALYTIC_SAMPLES`; the message names ``duration_s`` and ``fs``.
    """
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs: expected a positive sample rate [Hz], found {fs!r}")
    n = grid_count(duration_s, fs)
    if n < 2:
        raise ValueError(f"duration_s: {duration_s:g} s at {fs:g} Hz is fewer than 2 samples")
    if n > MAX_ANALYTIC_SAMPLES:
        raise ValueError(f"duration_s: {duration_s:g} s at {fs:g} Hz is {n} samples; expected at most "
                         f"{MAX_ANALYTIC_SAMPLES} (a shorter record or a lower rate)")
    return np.arange(n, dtype=np.float64) / fs


def on_grid(gm: GroundMotion, fs: float, duration_s=None, pad_s: float = 0.0) -> np.ndarray:
    """An analytic record already sampled at t_k = k / fs, cut to ``duration_s`` (or extended with
    rest beyond its end) and ``pad_s`` of zeros appended: :func:`rths.ground_motions.resample`'s
    length and padding, with the samples taken as they are (no interpolation).

    Raises
    ------
    ValueError
        ``gm`` is not on the grid k / fs, or ``duration_s``/``pad_s`` out of range.
    """
    fs, pad_s = rate_and_padding(fs, pad_s)
    if not np.array_equal(gm.t, np.arange(len(gm), dtype=np.float64) / fs):
        raise ValueError(f"record {gm.name!r}: expected samples at t_k = k / {fs:g} Hz (an analytic record "
                         f"sampled at the loop's rate)")
    n = len(gm)
    if duration_s is not None:
        T = float(duration_s)
        if not (math.isfinite(T) and T > 0):
            raise ValueError(f"duration_s: expected a positive duration [s], found {duration_s!r}")
        n = grid_count(T, fs)
    out = np.zeros(n + int(round(pad_s * fs)), dtype=np.float64)
    m = min(n, len(gm))
    out[:m] = gm.accel[:m]
    return out
