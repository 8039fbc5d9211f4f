"""Paired comparisons of controllers over a perturbed study (``paired.parquet``).

Every controller of a perturbed study runs on the same plant samples, records and noise seeds:
the perturbation draws depend on the study seed and the sample only, and the sensor-noise seed
on the study seed and the sample's seed (:func:`rths.study.expand.noise_seed`). A *unit* is one
sample (its ``seed``); a controller's values on a unit are its indicator on each case (signal or
vRTHS case) of that sample. Per controller (and per point of the sweep axes that are neither
perturbed nor a controller's), for each indicator:

* ``n_runs``, ``n_failed`` and ``failure_rate`` (status ``diverged`` or ``error``, over all runs);
* ``mean`` over the ok runs (the only statistic that leaves failures out; ``failure_rate`` says
  how many);
* quantiles (``q50``, ``q90``, ``q95`` by default) with every failure counted as +inf: a
  controller that fails on more than 10 % of the plants has ``q90 = inf``;
* ``win_vs_<B>``: the fraction of paired runs (same sample, same case) where this controller's
  indicator is smaller than B's, ties counted half, a failure losing to any finite value (two
  failures tie);

each with a percentile bootstrap confidence interval (``_lo``, ``_hi``): B resamples of the units
(seeded from the study seed), the same resamples for every controller, so that the intervals of
a pair are paired too.
"""

import warnings

import numpy as np
import pandas as pd

from .layout import PAIRED_FILE
DEFAULT_QUANTILES = (0.5, 0.9, 0.95)
DEFAULT_BOOTSTRAP = 1000
DEFAULT_LEVEL = 0.95
_CHUNK = 128  # bootstrap resamples evaluated at once (memory: CHUNK x units x cases floats)


# ----------------------------------------------------------------------------------------------
# statistics with infinities (failures)

def quantile_inf(values, q, axis=-1):
    """The ``q`` quantile along ``axis`` (numpy's default linear interpolation, H&F type 7) of
    values that may hold +inf (failures): where the upper neighbour is inf the quantile is inf
    unless it falls exactly on a finite value. For finite data it equals ``np.quantile``."""
    a = np.sort(np.asarray(values, dtype=float), axis=axis)
    n = a.shape[axis]
    h = (n - 1) * float(q)
    lo, hi = int(np.floor(h)), int(np.ceil(h))
    g = h - lo
    a_lo = np.take(a, lo, axis=axis)
    a_hi = np.take(a, hi, axis=axis)
    with np.errstate(invalid="ignore"):
        out = a_lo + (a_hi - a_lo) * g
    return np.where(np.isinf(a_hi), np.where(g > 0, np.inf, a_lo), out)


def statistic(values, kind: str, q: float | None = None, axis=-1):
    """``mean``, ``quantile`` (``q``) or ``max`` along ``axis``; +inf values stay +inf."""
    values = np.asarray(values, dtype=float)
    if kind == "mean":
        return values.mean(axis=axis)
    if kind == "max":
        return values.max(axis=axis)
    if kind == "quantile":
        return quantile_inf(values, q, axis=axis)
    raise ValueError(f"statistic: expected mean, quantile or max, found {kind!r}")


def bootstrap_rng(seed: int, *salt: int):
    """The generator of a study's bootstrap: from its seed, apart from every other draw."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), 0x626F6F74, *map(int, salt)]))


def resample_indices(n_units: int, n_boot: int, rng):
    """(n_boot, n_units) unit indices drawn with replacement."""
    return rng.integers(0, n_units, size=(n_boot, n_units))


def percentile_interval(estimates, level: float = DEFAULT_LEVEL):
    """(lo, hi): the percentile bootstrap interval of the resampled estimates (NaN ignored).

    Infinite estimates are kept (an interval may reach inf)."""
    est = np.asarray(estimates, dtype=float)
    est = est[~np.isnan(est)]
    if est.size == 0:
        return np.nan, np.nan
    a = (1.0 - level) / 2.0
    return float(quantile_inf(est, a)), float(quantile_inf(est, 1.0 - a))


def bootstrap_ci(values, func, n_boot: int = DEFAULT_BOOTSTRAP, seed: int = 0, level: float = DEFAULT_LEVEL,
                 indices=None):
    """(estimate, lo, hi) of ``func`` over ``values`` with a percentile bootstrap interval.

    ``values`` is (units,) or (units, cases): units are resampled whole (a cluster bootstrap when
    a unit holds several cases); ``func`` maps an array (B, units * cases) to (B,). ``indices``
    (B, units) gives the resamples (shared between paired quantities); else they are drawn from
    :func:`bootstrap_rng` (``seed``).
    """
    v = np.asarray(values, dtype=float)
    v2 = v.reshape(v.shape[0], -1)
    est = float(func(v2.reshape(1, -1))[0])
    if indices is None:
        indices = resample_indices(v2.shape[0], n_boot, bootstrap_rng(seed))
    boots = np.concatenate([func(v2[indices[i:i + _CHUNK]].reshape(len(indices[i:i + _CHUNK]), -1))
                            for i in range(0, len(indices), _CHUNK)])
    lo, hi = percentile_interval(boots, level)
    return est, lo, hi


# ----------------------------------------------------------------------------------------------
# the paired table of a study

def default_indicators(df: pd.DataFrame):
    # the floor-1 criteria: J4 and J7 (seed profile) or J5 (the benchmark's silva2020 profile)
    wanted = ["j2_nrms_pct", "j3_peak_pct", "j4_nrms_floor1_pct", "j5_peak_floor1_pct", "j7_peak_floor1_pct"]
    return [c for c in wanted if c in df.columns and not (c.startswith(("j4", "j5", "j7")) and df[c].isna().all()
                                                         and (df["status"] == "ok").any())]


def _arm_labels(df, ctrl_axes):
    """A controller and the values of its own sweep axes: ``proposed`` or ``proposed[kp=1]``."""
    labels = []
    for _, r in df.iterrows() if ctrl_axes else []:
        parts = [f"{k.split('.', 2)[-1]}={r[k]:g}" if isinstance(r[k], (int, float)) else f"{k.split('.', 2)[-1]}={r[k]}"
                 for k in ctrl_axes if r[k] is not None and r[k] == r[k]]
        labels.append(r["controller"] + (f"[{','.join(parts)}]" if parts else ""))
    return labels if ctrl_axes else list(df["controller"])


def paired_table(df: pd.DataFrame, axes, perturbed=(), seed_key: str = "seed", indicators=None,
                 quantiles=DEFAULT_QUANTILES, n_boot: int = DEFAULT_BOOTSTRAP, level: float = DEFAULT_LEVEL,
                 seed: int = 0) -> pd.DataFrame:
    """The paired summary of an indicator table (see the module docstring): one row per
    comparison group (point of the sweep axes that are neither ``perturbed`` keys nor a
    controller's), controller arm and indicator. Units are the values of ``seed_key``."""
    indicators = list(indicators) if indicators else default_indicators(df)
    ctrl_axes = [a for a in axes if a.startswith("controllers.")]
    group_axes = [a for a in axes if a not in ctrl_axes and a != seed_key and a not in perturbed and a in df.columns]
    frame = df.reset_index(drop=True).copy()
    frame["_arm"] = _arm_labels(frame, ctrl_axes)
    out = []
    groups = frame.groupby(group_axes, sort=False, dropna=False) if group_axes else [((), frame)]
    for g_i, (gkey, part) in enumerate(groups):
        gkey = gkey if isinstance(gkey, tuple) else (gkey,)
        units = {u: i for i, u in enumerate(dict.fromkeys(part[seed_key]))}
        cases = {c: i for i, c in enumerate(dict.fromkeys(part["signal"]))}
        arms = list(dict.fromkeys(part["_arm"]))
        idx = resample_indices(len(units), n_boot, bootstrap_rng(seed, g_i))
        for ind in indicators:
            mats = {}
            for arm in arms:
                sub = part[part["_arm"] == arm]
                vals = sub[ind].to_numpy(dtype=float).copy()
                vals[(sub["status"] != "ok").to_numpy()] = np.inf  # a failure: worse than any value
                mat = np.full((len(units), len(cases)), np.nan)  # NaN: no run of this arm there
                mat[sub[seed_key].map(units).to_numpy(), sub["signal"].map(cases).to_numpy()] = vals
                mats[arm] = mat
            for arm in arms:
                mat = mats[arm]
                row = {**dict(zip(group_axes, gkey)), "controller": arm, "indicator": ind}
                present = ~np.isnan(mat)
                row["n_runs"] = int(present.sum())
                row["n_failed"] = int(np.isinf(mat).sum())
                row["failure_rate"], row["failure_rate_lo"], row["failure_rate_hi"] = bootstrap_ci(
                    np.where(present, np.isinf(mat), np.nan), _nanmean, indices=idx, level=level)
                finite = np.where(np.isinf(mat), np.nan, mat)
                row["mean"], row["mean_lo"], row["mean_hi"] = bootstrap_ci(finite, _nanmean, indices=idx, level=level)
                for q in quantiles:
                    name = _qname(q)
                    row[name], row[f"{name}_lo"], row[f"{name}_hi"] = bootstrap_ci(
                        mat, lambda x, q=q: _nanquantile_inf(x, q), indices=idx, level=level)
                for other in arms:
                    if other != arm:
                        est, lo, hi = _win_ci(mat, mats[other], idx, level)
                        row[f"win_vs_{other}"], row[f"win_vs_{other}_lo"], row[f"win_vs_{other}_hi"] = est, lo, hi
                out.append(row)
    return pd.DataFrame(out)


def _qname(q):
    return "q" + f"{100 * q:g}".replace(".", "_")


def _nanmean(x):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a resample of units with no ok run
        return np.nanmean(x, axis=-1)


def _nanquantile_inf(x, q):
    """Row-wise :func:`quantile_inf` ignoring NaN (cases an arm has no run on)."""
    if not np.isnan(x).any():
        return quantile_inf(x, q)
    return np.array([quantile_inf(r[~np.isnan(r)], q) if (~np.isnan(r)).any() else np.nan for r in x])


def _win_ci(a, b, idx, level):
    """Win fraction of arm ``a`` over ``b`` ((units, cases) each) and its bootstrap interval."""
    both = ~(np.isnan(a) | np.isnan(b))

    def frac(ia, ib, ok):
        n = ok.sum(axis=-1)
        wins = ((ia < ib) & ok).sum(axis=-1) + 0.5 * ((ia == ib) & ok).sum(axis=-1)
        return np.where(n > 0, wins / np.maximum(n, 1), np.nan)

    est = float(frac(a.reshape(1, -1), b.reshape(1, -1), both.reshape(1, -1))[0])
    boots = [frac(a[j].reshape(len(j), -1), b[j].reshape(len(j), -1), both[j].reshape(len(j), -1))
             for j in (idx[i:i + _CHUNK] for i in range(0, len(idx), _CHUNK))]
    lo, hi = percentile_interval(np.concatenate(boots), level)
    return est, lo, hi


def write_paired(root, df, config, metadata=None):
    """``root/paired.parquet`` of a perturbed study (``config.comparison`` settings)."""
    import pyarrow as pa

    from .io import atomic_write_parquet

    cmp = getattr(config, "comparison", None)
    perturbed = list(config.perturb.params) if config.perturb is not None else []
    table = paired_table(df, config.axes, perturbed, indicators=getattr(cmp, "indicators", None),
                         quantiles=getattr(cmp, "quantiles", DEFAULT_QUANTILES),
                         n_boot=getattr(cmp, "bootstrap", DEFAULT_BOOTSTRAP),
                         level=getattr(cmp, "level", DEFAULT_LEVEL), seed=config.seed)
    atomic_write_parquet(root / PAIRED_FILE, pa.Table.from_pandas(table, preserve_index=False), metadata)
    return table
