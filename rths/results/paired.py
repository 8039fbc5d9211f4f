"""Paired comparisons of controllers over a perturbed study (``paired.parquet``).

Every controller of a perturbed study runs on the same plant samples, records and noise seeds:
the perturbation draws depend on the study seed and the sample only, and the sensor-noise seed
on the study seed and the sample's seed (:func:`rths.study.expand.noise_seed`). A *unit* is one
sample (its ``seed``); a controller's values on a unit are its indicator on each case (signal or
vRTHS case) of that sample. Two runs are paired when they share the sample, the case and the
point of every sweep axis that is not a controller's: the columns of the perturbation (its
perturbed keys, ``seed`` and ``trial``) name the sample and never split a comparison group.

With ``perturb.include_nominal`` the nominal trial (``trial`` 0: the configured plant) is paired
like any sample but reported apart (``trials`` = ``nominal``): it is not a random draw, so it does
not enter the bootstrap over the drawn samples (``trials`` = ``draws``), whose rows are the same
with or without it. A group of fewer than two samples (the nominal, or ``samples: 1``) has no
bootstrap interval (NaN): resampling one plant says nothing about the spread over plants.

Per controller (and per point of the sweep axes that are neither perturbed nor a controller's),
for each indicator:

* ``n_samples`` (the units), ``n_runs``, ``n_failed`` and ``failure_rate`` (status ``diverged`` or
  ``error``, over all runs);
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

import re
import warnings

import numpy as np
import pandas as pd

from ..status import RunStatus
from ..sweep import NOT_CONFIG_KEYS, SEED_KEY, TRIAL_KEY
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
                                                         and (df["status"] == RunStatus.OK).any())]


def _arm_labels(df, ctrl_axes):
    """A controller and the values of its own sweep axes: ``proposed`` or ``proposed[kp=1]``."""
    labels = []
    for _, r in df.iterrows() if ctrl_axes else []:
        parts = [f"{k.split('.', 2)[-1]}={r[k]:g}" if isinstance(r[k], (int, float))
                 else f"{k.split('.', 2)[-1]}={r[k]}"
                 for k in ctrl_axes if r[k] is not None and r[k] == r[k]]
        labels.append(r["controller"] + (f"[{','.join(parts)}]" if parts else ""))
    return labels if ctrl_axes else list(df["controller"])


NOMINAL_TRIAL = 0  # perturb.include_nominal: trial 0 is the configured plant (rths.sweep)
TRIALS_COLUMN = "trials"  # which samples a row summarises: "draws" (the random draws) or "nominal"


def sample_columns(config) -> list[str]:
    """The columns that name a run's plant sample in a perturbed study: the perturbed keys, the
    sample ``seed`` and, with ``include_nominal``, the ``trial``. A summary over the samples
    groups by none of them."""
    return [*config.perturb.params, *NOT_CONFIG_KEYS] if getattr(config, "perturb", None) is not None else []


def trials_of(df: pd.DataFrame, trial_key: str = TRIAL_KEY):
    """Per row, which samples it belongs to: ``nominal`` (``trial`` 0, the configured plant of
    ``perturb.include_nominal``) or ``draws`` (the random draws; every row when there is no
    ``trial`` column)."""
    if trial_key not in df.columns:
        return np.full(len(df), "draws", dtype=object)
    return np.where(df[trial_key].to_numpy() == NOMINAL_TRIAL, "nominal", "draws").astype(object)


def paired_table(df: pd.DataFrame, axes, perturbed=(), seed_key: str = SEED_KEY, indicators=None,
                 quantiles=DEFAULT_QUANTILES, n_boot: int = DEFAULT_BOOTSTRAP, level: float = DEFAULT_LEVEL,
                 seed: int = 0, trial_key: str = TRIAL_KEY) -> pd.DataFrame:
    """The paired summary of an indicator table (see the module docstring): one row per
    comparison group (point of the sweep axes that are neither the perturbation's columns --
    ``perturbed`` keys, ``seed_key``, ``trial_key`` -- nor a controller's), set of samples
    (``trials``: ``draws``, and ``nominal`` when ``trial_key`` holds the nominal trial 0),
    controller arm and indicator. Units are the values of ``seed_key``.

    Raises ValueError when the runs do not pair: a run without a sample seed, a seed in two
    trials, or two runs of one arm on the same sample and case (a column that is not accounted
    for splits them)."""
    indicators = list(indicators) if indicators else default_indicators(df)
    sample_cols = {*perturbed, seed_key, trial_key}  # what names the plant sample: never a group axis
    ctrl_axes = [a for a in axes if a.startswith("controllers.")]
    group_axes = [a for a in axes if a not in ctrl_axes and a not in sample_cols and a in df.columns]
    frame = df.reset_index(drop=True).copy()
    _check_samples(frame, seed_key, trial_key)
    frame["_arm"] = _arm_labels(frame, ctrl_axes)
    frame["_trials"] = trials_of(frame, trial_key)
    out = []
    groups = frame.groupby(group_axes, sort=False, dropna=False) if group_axes else [((), frame)]
    for g_i, (gkey, gpart) in enumerate(groups):
        gkey = gkey if isinstance(gkey, tuple) else (gkey,)
        for trials in ("draws", "nominal"):  # the draws' rows do not depend on the nominal's presence
            part = gpart[gpart["_trials"] == trials]
            if len(part):
                head = {**dict(zip(group_axes, gkey)), TRIALS_COLUMN: trials}
                out += _group_rows(part, head, seed_key, indicators, quantiles, n_boot, level, seed, g_i)
    return pd.DataFrame(out)


_OUTPUT = re.compile(r"^(j\d+_|ate_|run_id$|status$|message$|wall_s$|kernel_s$|indicators_s$|capacity_)")


def _check_samples(frame, seed_key, trial_key):
    if seed_key not in frame.columns:
        raise ValueError(f"paired_table: no {seed_key!r} column (the plant sample of each run)")
    if frame[seed_key].isna().any():
        raise ValueError(f"paired_table: {int(frame[seed_key].isna().sum())} run(s) without a sample "
                         f"{seed_key!r}: they pair with nothing")
    if trial_key in frame.columns:
        if frame[trial_key].isna().any():
            raise ValueError(f"paired_table: run(s) without a {trial_key!r} next to runs with one")
        mixed = frame.groupby(seed_key)[trial_key].nunique()
        if (mixed > 1).any():
            raise ValueError(f"paired_table: sample {seed_key} {mixed[mixed > 1].index[0]} appears in several "
                             f"{trial_key}s; expected one sample per trial")


def _group_rows(part, head, seed_key, indicators, quantiles, n_boot, level, seed, g_i):
    """The rows of one comparison group and set of samples: every arm, every indicator."""
    units = {u: i for i, u in enumerate(dict.fromkeys(part[seed_key]))}
    cases = {c: i for i, c in enumerate(dict.fromkeys(part["signal"]))}
    arms = list(dict.fromkeys(part["_arm"]))
    dup = part.duplicated(["_arm", seed_key, "signal"], keep=False)
    if dup.any():
        d = part[dup]
        first = d[(d["_arm"] == d["_arm"].iloc[0]) & (d[seed_key] == d[seed_key].iloc[0])
                  & (d["signal"] == d["signal"].iloc[0])]
        differ = [c for c in first.columns if not c.startswith("_") and not _OUTPUT.match(c)
                  and first[c].astype(str).nunique() > 1]
        raise ValueError(f"paired_table: {len(first)} runs of {d['_arm'].iloc[0]} on sample {seed_key} "
                         f"{d[seed_key].iloc[0]}, case {d['signal'].iloc[0]!r} in one comparison group "
                         f"{head}; they differ in {', '.join(differ) or 'nothing'} (expected one run: "
                         f"pass that column in axes)")
    idx = resample_indices(len(units), n_boot, bootstrap_rng(seed, g_i))
    one_unit = len(units) < 2  # a bootstrap over one sample: no interval
    out = []
    for ind in indicators:
        mats = {}
        for arm in arms:
            sub = part[part["_arm"] == arm]
            vals = sub[ind].to_numpy(dtype=float).copy()
            vals[(sub["status"] != RunStatus.OK).to_numpy()] = np.inf  # a failure: worse than any value
            mat = np.full((len(units), len(cases)), np.nan)  # NaN: no run of this arm there
            mat[sub[seed_key].map(units).to_numpy(), sub["signal"].map(cases).to_numpy()] = vals
            mats[arm] = mat
        for arm in arms:
            mat = mats[arm]
            row = {**head, "controller": arm, "indicator": ind}
            present = ~np.isnan(mat)
            row["n_samples"] = int(present.any(axis=1).sum())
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
            if one_unit:
                row.update({k: np.nan for k in row if k.endswith(("_lo", "_hi"))})
            out.append(row)
    return out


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
    table = paired_table(df, config.axes, sample_columns(config), indicators=getattr(cmp, "indicators", None),
                         quantiles=getattr(cmp, "quantiles", DEFAULT_QUANTILES),
                         n_boot=getattr(cmp, "bootstrap", DEFAULT_BOOTSTRAP),
                         level=getattr(cmp, "level", DEFAULT_LEVEL), seed=config.seed)
    atomic_write_parquet(root / PAIRED_FILE, pa.Table.from_pandas(table, preserve_index=False), metadata)
    return table
