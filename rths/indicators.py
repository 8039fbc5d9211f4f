"""Tracking indicators J1-J3 (paper eq. 21, model-spec 4.1), as named floats.

Profiles:

* ``seed`` (default): the paper's definitions. J1 = argmax_h sum_k d_k d^m_{k+h} over
  |h| <= max lag (h > 0 is a lag of d^m behind d); J2 = RMS ratio; J3 = peak ratio.
* ``silva2020``: the RTHS benchmark's evaluation script (Silva et al. 2020): J1 maximises the
  correlation coefficient over lags 0..max lag only; J2 uses mean-removed standard deviations.

The global criteria (:func:`global_indicators`) follow each profile's numbering: ``seed`` J4-J6
the RMS error of floors 1-3, J7-J9 their peak error, all on the numerical substructure's floors;
``silva2020`` J4, J5 the standard-deviation and peak error of floor 1 computed on the measured
displacement (x_m against the reference's floor 1), J6, J7 the standard-deviation error of floors 2
and 3, J8, J9 their peak error. ``indicators.floor1`` takes floor 1 from the other source.
"""

from functools import lru_cache
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from .model_base import STRICT_MODEL

PROFILES = ("seed", "silva2020")


class Window(BaseModel):
    """Evaluation window [start_s, end_s) in seconds; ``end_s: null`` is the end of the record."""

    model_config = STRICT_MODEL
    start_s: float = Field(0.0, ge=0)
    end_s: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _ordered(self):
        if self.end_s is not None and self.end_s <= self.start_s:
            raise ValueError(f"end_s: expected > start_s ({self.start_s}), found {self.end_s}")
        return self


FLOOR1_SOURCES = ("measured", "substructure")


class IndicatorSettings(BaseModel):
    model_config = STRICT_MODEL
    profile: Literal["seed", "silva2020"] = "seed"
    window: Window = Window()
    max_lag_ms: float = Field(50.0, gt=0, description="J1 lag search range [ms]")
    floor1: Literal["measured", "substructure"] | None = Field(
        None, description="floor 1 of the global criteria (vRTHS): measured, the measured displacement x_m "
                          "against the reference's floor 1 (the RTHS benchmark's evaluation), or substructure, "
                          "the numerical substructure's floor 1; default: the profile's (silva2020 measured, "
                          "seed substructure)")

    @property
    def floor1_source(self) -> str:
        """Where floor 1 of the global criteria comes from: ``measured`` or ``substructure``."""
        if self.floor1 is not None:
            return self.floor1
        return "measured" if self.profile == "silva2020" else "substructure"


def window_slice(n, fs, window: Window):
    i0 = int(round(window.start_s * fs))
    i1 = n if window.end_s is None else min(n, int(round(window.end_s * fs)))
    if i1 - i0 < 2:
        raise ValueError(f"evaluation window [{window.start_s}, {window.end_s}) s holds fewer than 2 samples")
    return slice(i0, i1)


@lru_cache(maxsize=64)
def _lag_order(max_lag, nonnegative):
    # the tie-break order: smallest |h| first, then the negative lag
    return tuple(sorted(range(0 if nonnegative else -max_lag, max_lag + 1), key=lambda h: (abs(h), h)))


def delay_samples(d, dm, max_lag, nonnegative=False, coefficient=False):
    """Lag h (samples) maximising sum_k d_k dm_{k+h} (or the correlation coefficient).

    Ties go to the smallest |h| (then the negative one): a flat correlation reports 0.
    """
    d = np.ascontiguousarray(d, dtype=np.float64)
    dm = np.ascontiguousarray(dm, dtype=np.float64)
    n = len(d)
    max_lag = min(int(max_lag), n - 2)
    if not coefficient:
        # the seed profile: every lagged product sum in one kernel call
        sums = np.empty(2 * max_lag + 1)
        from .blocks.kernels.correlation import lag_products  # numba, only when indicators are computed

        lag_products(d, dm, max_lag, sums)
        order = _lag_order(max_lag, nonnegative)
        best_h, best = 0, -np.inf
        for h in order:
            if sums[h + max_lag] > best:
                best, best_h = sums[h + max_lag], h
        return best_h
    if coefficient and nonnegative:
        # the silva2020 profile: every lag's correlation coefficient in one kernel call
        from .blocks.kernels.correlation import lag_correlations

        coeffs = np.empty(max_lag + 1)
        lag_correlations(d, dm, max_lag, coeffs)
        best_h, best = 0, -np.inf
        for h in range(max_lag + 1):  # ties: the smallest lag
            if coeffs[h] > best:
                best, best_h = coeffs[h], h
        return best_h
    lags = range(0 if nonnegative else -max_lag, max_lag + 1)
    best_h, best = 0, -np.inf
    for h in sorted(lags, key=lambda h: (abs(h), h)):
        if h >= 0:
            a, b = d[: n - h], dm[h:]
        else:
            a, b = d[-h:], dm[: n + h]
        if coefficient:
            sa, sb = np.std(a), np.std(b)
            val = np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb) if sa > 0 and sb > 0 else -np.inf
        else:
            val = float(np.dot(a, b))
        if val > best:
            best, best_h = val, h
    return best_h


def tracking_indicators(d, dm, fs, settings: IndicatorSettings = IndicatorSettings()):
    """J1-J3 of measured ``dm`` against desired ``d`` (metres), over the settings' window.

    Returns
    -------
    dict with ``j1_delay_ms`` (lag of d^m behind d, ms), ``j2_nrms_pct``, ``j3_peak_pct``,
    and the absolute tracking error |d - d^m| as ``ate_max_mm`` and ``ate_mean_mm``.
    NaN where undefined (a zero desired signal).
    """
    d = np.asarray(d, float)
    dm = np.asarray(dm, float)
    sl = window_slice(len(d), fs, settings.window)
    d, dm = d[sl], dm[sl]
    e = d - dm
    max_lag = int(round(settings.max_lag_ms * 1e-3 * fs))
    if settings.profile == "seed":
        h = delay_samples(d, dm, max_lag)
        den = np.sqrt(np.sum(d * d))
        j2 = 100.0 * np.sqrt(np.sum(e * e)) / den if den > 0 else np.nan
    else:
        h = delay_samples(d, dm, max_lag, nonnegative=True, coefficient=True)
        den = np.std(d)
        j2 = 100.0 * np.std(e) / den if den > 0 else np.nan
    peak = np.max(np.abs(d))
    j3 = 100.0 * np.max(np.abs(e)) / peak if peak > 0 else np.nan
    ae = np.abs(e)  # the absolute tracking error of the paper's Fig. 20
    return {"j1_delay_ms": 1e3 * h / fs, "j2_nrms_pct": float(j2), "j3_peak_pct": float(j3),
            "ate_max_mm": float(1e3 * ae.max()), "ate_mean_mm": float(1e3 * ae.mean())}


def global_indicator_names(n_floors, profile: str = "seed"):
    """Column names of :func:`global_indicators` for a frame of ``n_floors``, in the profile's numbering.

    ``seed`` (the paper's eq. 22): ``j{3+l}_nrms_floor{l}_pct`` and ``j{6+l}_peak_floor{l}_pct`` for
    floors 1-3, and a fourth floor and above ``j{2l+2}_nrms_floor{l}_pct``, ``j{2l+3}_peak_floor{l}_pct``.
    ``silva2020`` (the benchmark's evaluation script): ``j4_nrms_floor1_pct``, ``j5_peak_floor1_pct``,
    then the standard-deviation errors of floors 2..n (J6, J7 for three floors), then their peak errors
    (J8, J9).
    """
    names = []
    if profile == "silva2020":
        names = ["j4_nrms_floor1_pct", "j5_peak_floor1_pct"]
        names += [f"j{4 + fl}_nrms_floor{fl}_pct" for fl in range(2, n_floors + 1)]
        names += [f"j{3 + n_floors + fl}_peak_floor{fl}_pct" for fl in range(2, n_floors + 1)]
        return names
    for fl in range(1, n_floors + 1):
        jn, jp = (3 + fl, 6 + fl) if fl <= 3 else (2 * fl + 2, 2 * fl + 3)
        names += [f"j{jn}_nrms_floor{fl}_pct", f"j{jp}_peak_floor{fl}_pct"]
    return names


def all_global_indicator_names(n_floors) -> list:
    """Every global criterion column of a frame of ``n_floors``, over both profiles (a table that holds
    both has each of them, NaN in the other profile's rows)."""
    return list(dict.fromkeys(global_indicator_names(n_floors, "seed") + global_indicator_names(n_floors, "silva2020")))


def _nrms(e, r, profile):
    if profile == "seed":
        den = np.sqrt(np.sum(r * r))
        return 100 * np.sqrt(np.sum(e * e)) / den if den > 0 else np.nan
    den = np.std(r)  # the ratio of standard deviations does not depend on ddof
    return 100 * np.std(e) / den if den > 0 else np.nan


def _peak(e, r):
    den = np.max(np.abs(r))
    return 100 * np.max(np.abs(e)) / den if den > 0 else np.nan


def global_indicators(ref_floors, ns_floors, fs, settings, dm=None):
    """J4.. of a vRTHS: the numerical substructure's floors against the reference structure's.

    Per floor l the RMS (profile ``seed``: paper eq. 22) or standard-deviation (``silva2020``) ratio
    and the peak ratio of the error, in %, numbered as :func:`global_indicator_names` says. Floor 1 is
    the measured displacement ``dm`` against the reference's floor 1 where ``settings.floor1_source``
    is ``measured`` (the benchmark's J4, J5), else the substructure's floor 1.
    """
    sl = window_slice(len(ref_floors), fs, settings.window)
    R, Nn = ref_floors[sl], ns_floors[sl]
    n = R.shape[1]
    measured = settings.floor1_source == "measured"
    if measured and dm is None:
        raise ValueError("indicators.floor1: measured needs the measured displacement (dm), found none")
    values = {}
    for fl in range(1, n + 1):
        r = R[:, fl - 1]
        x = np.asarray(dm, float)[sl] if (fl == 1 and measured) else Nn[:, fl - 1]
        e = r - x
        values[fl] = (float(_nrms(e, r, settings.profile)), float(_peak(e, r)))
    names = global_indicator_names(n, settings.profile)
    out = {}
    for name in names:
        floor = int(name.split("floor")[1].split("_")[0])
        out[name] = values[floor][0 if "_nrms_" in name else 1]
    return out
