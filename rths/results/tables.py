"""The indicator table of a study (one row per configured run, provenance in the Parquet
metadata), its grouped summary and the selection of a sweep point."""

import json
import platform
import re

import numpy as np
import pandas as pd
import pyarrow as pa

from .. import __version__
from ..columns import CAPACITY_COLUMNS, INDICATOR_COLUMNS, MEASUREMENT_COLUMNS
from ..status import RunStatus


def library_versions():
    from importlib.metadata import version  # numba's without importing it (an interpreted run)

    import pydantic
    import scipy

    return {
        "python": platform.python_version(), "numpy": np.__version__, "numba": version("numba"),
        "scipy": scipy.__version__, "pandas": pd.__version__, "pyarrow": pa.__version__,
        "pydantic": pydantic.__version__,
    }


def _axis_array(values):
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else json.dumps(v) for v in values])


def _j_number(column: str) -> int:
    """N of an indicator column ``jN_...`` (-1 for another)."""
    m = re.match(r"^j(\d+)_", column)
    return int(m.group(1)) if m else -1


def results_table(study, rows: list[dict], code: dict | None = None) -> pa.Table:
    """The indicator table in expansion order, with provenance in the schema metadata."""
    extra = sorted({c for r in rows for c in r if re.match(r"^j\d+_", c) and c not in INDICATOR_COLUMNS},
                   key=_j_number)
    floats = set(INDICATOR_COLUMNS) | set(extra) | {"pga_g"}
    vrths = getattr(study.config, "vrths", None)
    case = ["record", "pga_g"] if vrths is not None else []
    if vrths is not None and vrths.structure.benchmark_case is not None:
        case.append("benchmark_case")  # the benchmark's building case (1-4), as its tables number it
    if vrths is not None and getattr(vrths, "partition", None) is not None:
        case.append("protocol")  # the benchmark's: which protocol its numbers came from
    base = ["run_id", "study", "signal", *case, "controller", "status", *INDICATOR_COLUMNS, *extra]
    axes = study.config.axes
    # a run that reached the actuator's capacity: the limit and the value, beside the time
    capacity = [c for c in CAPACITY_COLUMNS if any(c in r for r in rows)]
    floats |= set(capacity)
    tail = ["fail_time_s", *capacity, "message", *MEASUREMENT_COLUMNS]
    cols = {}
    for c in base:
        vals = [r.get(c) for r in rows]
        cols[c] = pa.array([np.nan if (v is None and c in floats) else v for v in vals],
                           type=pa.float64() if c in floats else pa.int64() if c == "benchmark_case" else pa.string())
    for a in axes:
        cols[a] = _axis_array([r["axes"].get(a) for r in rows])
    for c in tail:
        vals = [r.get(c, np.nan if c != "message" else "") for r in rows]
        vals = [np.nan if v is None and c != "message" else v for v in vals]
        cols[c] = pa.array(vals, type=pa.string() if c == "message" else pa.float64())
    meta = {
        "rths.config": json.dumps(study.config.model_dump(mode="json"), sort_keys=True),
        "rths.source": study.source,
        "rths.version": __version__,
        "rths.libraries": json.dumps(library_versions(), sort_keys=True),
    }
    if code is not None:
        meta["rths.code"] = json.dumps(code, sort_keys=True)
    return pa.table(cols).replace_schema_metadata(meta)


SUMMARY_STATS = ("mean", "std")


def summarize(df: pd.DataFrame, axes) -> pd.DataFrame:
    """Mean and standard deviation of every indicator per controller and sweep point, over the
    study's signals and records (the paper's "Mean"/"STD" of Figs. 11, 14, 15, 26); ok runs only.
    """
    metrics = [c for c in df.columns if re.match(r"^(j\d+_|ate_)", c)]
    keys = ["controller", *[a for a in axes if a in df.columns]]
    # one pass of groupby instead of a Python loop over groups (a sweep has thousands)
    frame = df[keys + metrics].copy()
    frame["_ok"] = (df["status"] == RunStatus.OK).to_numpy()
    for m in metrics:
        frame[m] = frame[m].where(frame["_ok"])
    grouped = frame.groupby(keys, sort=False, dropna=False)
    out = grouped.size().rename("n_runs").to_frame()
    out["n_ok"] = grouped["_ok"].sum().astype(int)
    means = grouped[metrics].mean()
    stds = grouped[metrics].std(ddof=1)
    for m in metrics:
        out[f"{m}_mean"] = means[m]
        out[f"{m}_std"] = stds[m]
    return out.reset_index()


def write_tables(root, table: pa.Table, axes):
    """``root``/indicators.parquet (the table) and summary.parquet (its grouped summary, with the
    table's metadata); returns the table as a frame and the summary."""
    from .io import atomic_write_parquet
    from .layout import INDICATORS_FILE, SUMMARY_FILE

    atomic_write_parquet(root / INDICATORS_FILE, table)
    df = table.to_pandas()
    summary = summarize(df, axes)
    atomic_write_parquet(root / SUMMARY_FILE, pa.Table.from_pandas(summary, preserve_index=False)
                         .replace_schema_metadata(table.schema.metadata))
    return df, summary


def select_point(summary: pd.DataFrame, select, axes) -> dict:
    """The sweep point (axis values) with the smallest mean of ``select.minimize``."""
    part = summary if select.controller is None else summary[summary["controller"] == select.controller]
    col = f"{select.minimize}_mean"
    if col not in part.columns or part[col].isna().all():
        raise ValueError(f"select: no ok run has {select.minimize}")
    best = part.loc[part[col].idxmin()]
    return {"metric": select.minimize, "controller": best["controller"], "value": float(best[col]),
            "axes": {a: (best[a].item() if hasattr(best[a], "item") else best[a]) for a in axes if a in part.columns}}
