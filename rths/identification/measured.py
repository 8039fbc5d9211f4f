"""Identification from a measured input-output file (``identification: {data: ...}``).

The file gives the command (in) and the measured displacement (out) of an open-loop test at
any rate (resampled first where ``data.resample_hz`` says). The same fits as the simulated
identification (:func:`rths.identification.fit_nominal_models`: OE all-pole models of order 1-4,
their frequency-response check) run on it; the delay comes from the data, not from a 2 Hz sine
simulation: ``delay_2hz_refined_ms`` is the phase delay of the measured frequency response at
``delay_test.frequency_hz`` (what J1 measures on a sine through a linear plant),
``delay_2hz_ms`` and ``pe_delay_ms`` that delay rounded to samples; ``delay_xcorr_ms`` is J1 of
the record itself. With ``data.input_delay`` (a number of samples, or ``auto``) a pure input
delay is removed before the fits (the command shifted by it; the stored frequency response is
then the shifted one's); ``auto`` takes the delay that makes the measured frequency response
closest to an all-pole one of the nominal order (:func:`frf_delay`) and refines it by the OE fit
of that order among its neighbours (+/- 1 sample). The outputs are those of the simulated
identification, so ``{from: ...}`` works the same.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputFileError
from ..measured.files import read_measured
from ..measured.frf import coherent_band, excited_coherence, phase_delay_ms, segment_length, xcorr_delay

MAX_INPUT_DELAY_MS = 50.0


def shift(u, nk):
    """``u`` delayed by ``nk`` samples (zeros first)."""
    if nk <= 0:
        return np.asarray(u, float)
    return np.concatenate([np.zeros(nk), np.asarray(u, float)[: len(u) - nk]])


def frf_delay(f, H, coh, band, fs, order, max_nk):
    """The input delay nk (samples) that best turns the measured frequency response into an
    all-pole one of ``order``: argmin over nk of the relative residual of the linear all-pole fit
    (:func:`rths.identification.fit_frf_allpole`) to H(f) e^{j 2 pi f nk / fs} over the coherent band.
    A pure delay adds a phase linear in f that no all-pole model follows."""
    from ..measured.frf import coherent
    from .fit import fit_frf_allpole

    sel = coherent(f, coh, band) & np.isfinite(H) & (np.abs(H) > 0)
    fk, Hk = f[sel], H[sel]
    s = 2j * np.pi * fk
    best, best_nk = np.inf, 0
    for nk in range(max_nk + 1):
        Hs = Hk * np.exp(s * nk / fs)
        model = fit_frf_allpole(fk, Hs, order, band)
        if model is None:
            continue
        G = model[0][0] / np.polyval(model[1], s)
        r = float(np.mean(np.abs(G - Hs) ** 2 / np.abs(Hs) ** 2))
        if r < best:
            best, best_nk = r, nk
    return best_nk


def identify_measured(settings, base_dir=None):
    """(data, fits, frf, summary) from ``settings.data``, as :func:`rths.identification.identify`."""
    from ..signals import resolve
    from . import (
        USABLE,
        IdentificationData,
        error_model_x0,
        fit_nominal_models,
        frequency_response,
        kfadc_theta0,
    )

    spec = settings.data
    path = resolve(spec.path, Path(base_dir) if base_dir is not None else Path("."))
    rec = read_measured(path, spec, need=("command", "measured"), optional=("force",))
    fs = rec.fs
    u, y = rec.signals["command"], rec.signals["measured"]
    force = rec.signals.get("force", np.full(len(y), np.nan))
    if np.ptp(u) == 0:
        raise InputFileError(path, f"column {rec.info['columns']['command']!r} (command): constant; "
                                   "nothing to identify")
    nperseg = segment_length(len(u), settings.nperseg)
    f_m, H_m, coh_m = frequency_response(u, y, fs, nperseg)
    coh_m = excited_coherence(u, f_m, coh_m, fs, nperseg)
    band = settings.frf_band_hz or coherent_band(f_m, coh_m)
    if band is None or band[1] <= band[0]:
        raise InputFileError(path, f"no frequency where command and response are coherent (>= 0.9); is "
                                   f"{rec.info['columns']['measured']!r} the response to "
                                   f"{rec.info['columns']['command']!r}?")
    orders = settings.orders
    fit_args = (nperseg, settings.max_rel_std_err, settings.min_residual_gain)
    nominal_order = settings.error_model.nominal_order
    if spec.input_delay == "auto":
        max_nk = max(1, int(round(MAX_INPUT_DELAY_MS * 1e-3 * fs)))
        guess = frf_delay(f_m, H_m, coh_m, band, fs, nominal_order, max_nk)
        costs = {}
        for nk in range(max(0, guess - 1), guess + 2):
            fits_nk, _ = fit_nominal_models(shift(u, nk), y, fs, [nominal_order], band, *fit_args)
            fit = fits_nk[0]
            costs[nk] = -fit.fit_pct if fit.numerator else np.inf
        nk = min(costs, key=lambda k: (costs[k], k))
        delay_how = f"auto: frequency response {guess}, OE order {nominal_order} among {sorted(costs)}"
    elif spec.input_delay == "none":
        nk, delay_how = 0, "none"
    else:
        nk, delay_how = int(spec.input_delay), "given"
    u_fit = shift(u, nk)
    fits, frf = fit_nominal_models(u_fit, y, fs, orders, band, *fit_args)
    by_order = {f.order: f for f in fits}
    em = settings.error_model
    nominal = by_order[em.nominal_order]
    if nominal.status in USABLE:
        # the additive error of G0 against the rig as the controllers see it: with the input delay
        x0_ls, x0_kf = error_model_x0(u, y, fs, (nominal.numerator, nominal.denominator), em)
    else:
        x0_ls = x0_kf = None
    f_d = settings.delay_test.frequency_hz
    tau = phase_delay_ms(f_m, H_m, coh_m, f_d)
    j1, j1_refined = xcorr_delay(u, y, fs)
    delay = float(1e3 * round(tau * 1e-3 * fs) / fs) if tau == tau else float("nan")
    summary = {
        "delay_2hz_ms": delay,
        "delay_2hz_refined_ms": tau,
        "pe_delay_ms": delay,
        "delay_frequency_hz": f_d,
        "delay_xcorr_ms": j1,
        "delay_xcorr_refined_ms": j1_refined,
        "input_delay_samples": nk,
        "input_delay_ms": 1e3 * nk / fs,
        "input_delay_estimate": delay_how,
        "x0_ls": x0_ls,
        "x0_kf": x0_kf,
        "x0_nominal_order": em.nominal_order,
        "kfadc_theta0": kfadc_theta0(u, y, settings.kfadc.q, settings.kfadc.spacing),
        "fit_sample_rate_hz": fs,
        "nperseg": nperseg,
        "frf_band_hz": list(band),
        "data": {**dict(rec.info.items()), "sha256": rec.digest},
        "fits": {str(f.order): {"fit_pct": f.fit_pct, "frf_error_pct": f.frf_error_pct, "status": f.status}
                 for f in fits},
    }
    data = IdentificationData(fs, u, y, force)
    return data, fits, frf, summary
