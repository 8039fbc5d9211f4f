"""Execute a study's runs (serial or in a spawn-based process pool) and write the results.

Layout under ``DIR/<study>/``::

    indicators.parquet      one row per run, in the config's expansion order
    runs/<run_id>.json      each run's row, written atomically as soon as it finishes (resume)
    histories/<run_id>.parquet   time histories when ``save_histories: true``

A re-run of the same command reuses every ``runs/*.json`` written by the same rths version
and computes only the missing runs, so an interrupted sweep loses nothing.
"""

import json
import platform
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from . import __version__
from .execute import INDICATOR_COLUMNS, MEASUREMENT_COLUMNS, atomic_write_bytes, execute_run  # noqa: F401
from .executors import run_dask, run_processes, run_serial


def library_versions():
    import numba
    import pydantic
    import scipy

    return {
        "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
        "scipy": scipy.__version__, "pandas": pd.__version__, "pyarrow": pa.__version__,
        "pydantic": pydantic.__version__,
    }


def _read_done(runs_dir: Path, run_ids):
    done = {}
    for rid in run_ids:
        f = runs_dir / f"{rid}.json"
        if f.is_file():
            try:
                rec = json.loads(f.read_text())
            except (OSError, ValueError):
                continue  # unreadable: compute it again
            if rec.get("rths_version") == __version__:
                done[rid] = rec["row"]
    return done


def _axis_array(values):
    try:
        return pa.array(values)
    except (pa.ArrowInvalid, pa.ArrowTypeError):
        return pa.array([None if v is None else json.dumps(v) for v in values])


def results_table(study, rows: list[dict]) -> pa.Table:
    """The indicator table in expansion order, with provenance in the schema metadata."""
    import re

    extra = sorted({c for r in rows for c in r if re.match(r"^j\d+_", c) and c not in INDICATOR_COLUMNS},
                   key=lambda c: int(re.match(r"^j(\d+)_", c).group(1)))
    floats = set(INDICATOR_COLUMNS) | set(extra) | {"pga_g"}
    case = ["record", "pga_g"] if getattr(study.config, "vrths", None) is not None else []
    base = ["run_id", "study", "signal", *case, "controller", "status", *INDICATOR_COLUMNS, *extra]
    axes = study.config.axes
    tail = ["fail_time_s", "message", *MEASUREMENT_COLUMNS]
    cols = {}
    for c in base:
        vals = [r.get(c) for r in rows]
        cols[c] = pa.array([np.nan if (v is None and c in floats) else v for v in vals],
                           type=pa.float64() if c in floats else pa.string())
    for a in axes:
        cols[a] = _axis_array([r["axes"].get(a) for r in rows])
    for c in tail:
        vals = [r.get(c, np.nan if c != "message" else "") for r in rows]
        cols[c] = pa.array(vals, type=pa.string() if c == "message" else pa.float64())
    meta = {
        "rths.config": json.dumps(study.config.model_dump(mode="json"), sort_keys=True),
        "rths.source": study.source,
        "rths.version": __version__,
        "rths.libraries": json.dumps(library_versions(), sort_keys=True),
    }
    return pa.table(cols).replace_schema_metadata(meta)


def run_identify_study(study, out_dir="results"):
    """Run an identification study; writes DIR/<study>/ and returns (fits, summary)."""
    from .identification import identify, write_identification

    cfg = study.config
    root = Path(out_dir) / study.name
    root.mkdir(parents=True, exist_ok=True)
    data, fits, frf, summary = identify(cfg.identification, cfg.sample_rate_hz, cfg.plant, cfg.substeps)
    provenance = {"config": cfg.model_dump(mode="json"), "source": study.source, "version": __version__,
                  "libraries": library_versions()}
    write_identification(root, data, fits, frf, summary, provenance)
    return fits, summary


SUMMARY_STATS = ("mean", "std")


def summarize(df: pd.DataFrame, axes) -> pd.DataFrame:
    """Mean and standard deviation of every indicator per controller and sweep point, over the
    study's signals and records (the paper's "Mean"/"STD" of Figs. 11, 14, 15, 26); ok runs only.
    """
    import re

    metrics = [c for c in df.columns if re.match(r"^(j\d+_|ate_)", c)]
    keys = ["controller", *[a for a in axes if a in df.columns]]
    # one pass of groupby instead of a Python loop over groups (a sweep has thousands)
    frame = df[keys + metrics].copy()
    frame["_ok"] = (df["status"] == "ok").to_numpy()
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


def select_point(summary: pd.DataFrame, select, axes) -> dict:
    """The sweep point (axis values) with the smallest mean of ``select.minimize``."""
    part = summary if select.controller is None else summary[summary["controller"] == select.controller]
    col = f"{select.minimize}_mean"
    if col not in part.columns or part[col].isna().all():
        raise ValueError(f"select: no ok run has {select.minimize}")
    best = part.loc[part[col].idxmin()]
    return {"metric": select.minimize, "controller": best["controller"], "value": float(best[col]),
            "axes": {a: (best[a].item() if hasattr(best[a], "item") else best[a]) for a in axes if a in part.columns}}


def run_study(study, out_dir="results", jobs: int = 1, progress=None, executor: str = "auto",
              scheduler: str | None = None, local_workers: int | None = None, pool=None):
    """Run every missing run of ``study``; write and return the indicator table (pandas).

    Parameters
    ----------
    study : :class:`rths.config.Study`.
    out_dir : results root; the study writes to ``out_dir/<study>/``.
    jobs : worker processes for ``executor="processes"`` (``auto``: serial for 1, else processes).
    progress : optional callable ``progress(done, total, row)`` called as runs finish.
    executor : ``auto``, ``serial``, ``processes`` or ``dask`` (see :mod:`rths.executors`).
    scheduler, local_workers : the Dask cluster (an address, or a LocalCluster size).
    pool : an open process pool to use (``executor="processes"``), e.g. shared by several studies.
    """
    root = Path(out_dir) / study.name
    runs_dir = root / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    hist_dir = str(root / "histories") if study.config.save_histories else None
    by_id = {r["run_id"]: r for r in study.runs}
    done = _read_done(runs_dir, by_id)
    todo = [r for r in study.runs if r["run_id"] not in done]
    total = len(study.runs)
    if progress:
        progress(len(done), total, None)

    base_dir = str(study.base_dir)
    if executor == "auto":
        executor = "serial" if jobs <= 1 or len(todo) <= 1 else "processes"
    if executor == "serial":
        finished = run_serial(todo, base_dir, hist_dir)
    elif executor == "processes":
        finished = run_processes(todo, base_dir, hist_dir, jobs, pool)
    elif executor == "dask":
        finished = run_dask(todo, base_dir, hist_dir, scheduler, local_workers)
    else:
        raise ValueError(f"executor: expected auto, serial, processes or dask, found {executor!r}")
    for batch_rows in finished:
        for row in batch_rows:
            rec = {"rths_version": __version__, "row": row, "params": by_id[row["run_id"]]["params"]}
            atomic_write_bytes(runs_dir / f"{row['run_id']}.json", json.dumps(rec, allow_nan=True).encode(),
                               durable=False)
            done[row["run_id"]] = row
        if progress:
            progress(len(done), total, batch_rows[-1])

    rows = []
    for r in study.runs:
        row = dict(done[r["run_id"]])
        row["axes"] = r["axes"]
        rows.append(row)
    table = results_table(study, rows)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    atomic_write_bytes(root / "indicators.parquet", sink.getvalue().to_pybytes())
    df = table.to_pandas()
    summary = summarize(df, study.config.axes)
    sink = pa.BufferOutputStream()
    pq.write_table(pa.Table.from_pandas(summary, preserve_index=False).replace_schema_metadata(table.schema.metadata), sink)
    atomic_write_bytes(root / "summary.parquet", sink.getvalue().to_pybytes())
    if study.config.select is not None:
        selection = select_point(summary, study.config.select, study.config.axes)
        atomic_write_bytes(root / "selection.json", json.dumps(selection, indent=2).encode())
    return df
