"""Global sensitivity (``kind: sensitivity``): Sobol indices of an indicator to uncertain
parameters, with SALib.

The parameters are sampled by SALib's Sobol-sequence Saltelli scheme (``SALib.sample.sobol``,
scrambled, seeded from the study seed): N base samples give N (D + 2) points (D parameters, no
second-order indices). The points are one zip group of the study's sweep, so every point is a
run of each case and controller, stored and resumed by provenance like any sweep's, with the
sampled keys as columns of ``indicators.parquet``. ``sensitivity.parquet`` then holds, per
controller and case (and point of any other sweep axis): for each parameter the first-order
index S1 and the total index ST with their bootstrap confidence half-widths
(``SALib.analyze.sobol``, seeded). A failed run (diverged, error) counts as
``sensitivity.failure``: ``{penalty: VALUE}``, or ``inf`` (the default), which leaves the
indices of that controller and case undefined (NaN, with the failure count), because a Sobol
decomposition of an infinite output does not exist.
"""

import numpy as np

from ..results.layout import SENSITIVITY_FILE
from ..status import RunStatus
from .sampling import _problem, _require_salib, saltelli_group, sample_seed  # noqa: F401 - saltelli_group re-exported


def sobol_indices(problem: dict, y, resamples: int = 100, level: float = 0.95, seed: int = 0) -> dict:
    """``{S1, S1_conf, ST, ST_conf}`` (arrays, one value per parameter) of the outputs ``y`` in
    the sample's order (SALib's estimators: Saltelli 2010 first order, Jansen total)."""
    _require_salib()
    from SALib.analyze import sobol

    res = sobol.analyze(problem, np.asarray(y, dtype=float), calc_second_order=False, num_resamples=resamples,
                        conf_level=level, seed=seed, print_to_console=False)
    return {k: np.asarray(res[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


def sensitivity_table(df, config):
    """The Sobol indices of ``config.sensitivity.indicator`` per controller, case and point of
    the other sweep axes (a pandas frame, one row per parameter)."""
    import pandas as pd

    from ..dotted import dotted_value

    spec = config.sensitivity
    keys = list(spec.params)
    problem = _problem(spec, {k: dotted_value(config, k) for k in keys})
    other = [a for a in config.axes if a not in keys and a in df.columns]
    frame = df.reset_index(drop=True)
    by = ["controller", "signal", *other]
    rows = []
    penalty = np.inf if spec.failure == "inf" else float(spec.failure.penalty)
    for gkey, part in frame.groupby(by, sort=False, dropna=False):
        gkey = gkey if isinstance(gkey, tuple) else (gkey,)
        y = part[spec.indicator].to_numpy(dtype=float).copy()
        failed = (part["status"] != RunStatus.OK).to_numpy()
        y[failed] = penalty
        head = dict(zip(by, gkey))
        expected = spec.samples * (len(keys) + 2)
        if len(y) != expected:
            raise ValueError(f"sensitivity: {head}: expected {expected} runs in the sample's order, found {len(y)}")
        if np.isfinite(y).all():
            s = sobol_indices(problem, y, spec.resamples, spec.level, sample_seed(config.seed) + 1)
        else:
            s = {k: np.full(len(keys), np.nan) for k in ("S1", "S1_conf", "ST", "ST_conf")}
        for i, k in enumerate(keys):
            rows.append({**head, "indicator": spec.indicator, "parameter": k, "low": problem["bounds"][i][0],
                         "high": problem["bounds"][i][1], "S1": s["S1"][i], "S1_conf": s["S1_conf"][i],
                         "ST": s["ST"][i], "ST_conf": s["ST_conf"][i], "n_runs": len(y),
                         "n_failed": int(failed.sum()), "output_mean": _mean_std(y)[0], "output_std": _mean_std(y)[1]})
    return pd.DataFrame(rows)


def _mean_std(y):
    """Mean and standard deviation of the finite outputs (the ok runs, or all with a penalty)."""
    f = y[np.isfinite(y)]
    return (float(f.mean()) if len(f) else np.nan), (float(f.std(ddof=1)) if len(f) > 1 else np.nan)


def write_sensitivity(root, df, config, metadata=None):
    """``root/sensitivity.parquet`` of a sensitivity study; returns the frame."""
    import pyarrow as pa

    from ..results.io import atomic_write_parquet

    table = sensitivity_table(df, config)
    atomic_write_parquet(root / SENSITIVITY_FILE, pa.Table.from_pandas(table, preserve_index=False), metadata)
    return table
