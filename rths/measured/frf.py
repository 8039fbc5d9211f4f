"""Delays and frequency responses of measured input-output records (identification, replay)."""

from __future__ import annotations

import numpy as np

MIN_COHERENCE = 0.9
MIN_SEGMENTS = 8  # Welch segments (15 with the 50 % overlap): fewer make the coherence unreliable


def segment_length(n, nperseg):
    """``nperseg``, or the largest power of two that gives :data:`MIN_SEGMENTS` segments of a
    record of ``n`` samples (a coherence from 2-3 segments is near 1 even for noise)."""
    limit = max(64, n // MIN_SEGMENTS)
    if nperseg <= limit:
        return int(nperseg)
    return int(2 ** int(np.log2(limit)))


def xcorr_delay(u, y, fs, max_lag_ms=50.0):
    """(J1 ms, refined ms): the lag of ``y`` behind ``u`` maximising sum_k u_k y_{k+h} (paper
    eq. 21, as J1), and its parabolic refinement through the lagged products at h-1, h, h+1."""
    from ..blocks.kernels.correlation import lag_products
    from ..indicators import delay_samples

    u = np.ascontiguousarray(u, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    max_lag = max(1, min(int(round(max_lag_ms * 1e-3 * fs)), len(u) - 3))
    h = delay_samples(u, y, max_lag)
    L = abs(h) + 1
    sums = np.empty(2 * L + 1)
    lag_products(u, y, L, sums)
    c_m, c_0, c_p = sums[h - 1 + L], sums[h + L], sums[h + 1 + L]
    den = c_m - 2 * c_0 + c_p
    frac = 0.5 * (c_m - c_p) / den if den != 0 else 0.0
    return 1e3 * h / fs, float(1e3 * (h + frac) / fs)


MIN_INPUT_POWER = 1e-4  # of the command's peak power density (-40 dB)


def excited_coherence(u, f, coh, fs, nperseg, min_power=MIN_INPUT_POWER):
    """The coherence where the command has power (P_uu >= ``min_power`` times its peak), 0 elsewhere.

    In a closed-loop record the sensor noise fed back through the controller makes command and
    response coherent far above the test's band, at powers 60-80 dB below its peak; there the ratio
    P_uy / P_uu measures the loop's noise path, not the plant.
    """
    from scipy import signal as sps

    _, Puu = sps.welch(u, fs, nperseg=min(nperseg, len(u)))
    return np.where(Puu >= min_power * np.max(Puu), coh, 0.0)


def coherent(f, coh, band=None, min_coherence=MIN_COHERENCE):
    """Mask of the frequencies (> 0, inside ``band`` when given) with coherence >= the minimum."""
    sel = (f > 0) & (coh >= min_coherence)
    if band is not None:
        sel &= (f >= band[0]) & (f <= band[1])
    return sel


def coherent_band(f, coh, min_coherence=MIN_COHERENCE):
    """(lowest, highest) frequency with coherence >= the minimum, or None."""
    sel = coherent(f, coh, None, min_coherence)
    if not sel.any():
        return None
    return float(f[sel].min()), float(f[sel].max())


def phase_delay_ms(f, H, coh, freq_hz, min_coherence=MIN_COHERENCE):
    """-phase(H(f)) / (2 pi f) at ``freq_hz`` [ms]: what J1 measures on a sine of that frequency
    through a linear plant. The phase is unwrapped from the lowest coherent frequency up, and the
    phase delay is fitted by a quadratic in f over the coherent bins in [f/1.5, 1.5 f] (a Welch
    estimate of a chirp test scatters from bin to bin by leakage). NaN where ``freq_hz`` is
    outside the coherent band."""
    sel = coherent(f, coh, None, min_coherence) & np.isfinite(H)
    if not sel.any() or freq_hz < f[sel].min() or freq_hz > f[sel].max():
        return float("nan")
    first = int(np.flatnonzero(sel)[0])
    last = int(np.searchsorted(f, 1.5 * freq_hz, side="right"))
    fr, Hr, sr = f[first:last], H[first:last], sel[first:last]
    ph = np.unwrap(np.angle(Hr))
    if ph[0] > 0:  # a phase delay is positive and below a period at the lowest frequency
        ph -= 2 * np.pi * np.ceil(ph[0] / (2 * np.pi))
    tau = -1e3 * ph / (2 * np.pi * fr)
    near = sr & (fr >= freq_hz / 1.5)
    if near.sum() >= 4:
        return float(np.polyval(np.polyfit(fr[near], tau[near], 2), freq_hz))
    return float(np.interp(freq_hz, fr, tau))


def frf_relative_error_pct(H_model, H, f, coh, band=None, min_coherence=MIN_COHERENCE):
    """RMS of |H_model - H| / |H| over the coherent band, in percent (NaN where none)."""
    sel = coherent(f, coh, band, min_coherence) & np.isfinite(H) & np.isfinite(H_model) & (np.abs(H) > 0)
    if not sel.any():
        return float("nan")
    return float(100.0 * np.sqrt(np.mean(np.abs(H_model[sel] - H[sel]) ** 2 / np.abs(H[sel]) ** 2)))


def fit_pct(y, y_hat):
    """100 (1 - ||y - y_hat|| / ||y - mean(y)||), the NRMSE fit of MATLAB's compare/tfest."""
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - np.mean(y))))


def frequency_response(u, y, fs, nperseg=8192):
    """H(f) = P_uy / P_uu (Welch cross/auto spectra) and the coherence."""
    from scipy import signal as sps

    nper = min(nperseg, len(u))
    f, Puu = sps.welch(u, fs, nperseg=nper)
    _, Puy = sps.csd(u, y, fs, nperseg=nper)
    _, coh = sps.coherence(u, y, fs, nperseg=nper)
    with np.errstate(divide="ignore", invalid="ignore"):
        H = Puy / Puu
    return f, H, coh
