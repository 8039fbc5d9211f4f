"""Execute a study's runs (serial or in a spawn-based process pool) and write the results.

Layout under ``DIR/<study>/``::

    indicators.parquet      one row per run, in the config's expansion order
    runs/<run_id>.json      each run's row, written atomically as soon as it finishes (resume)
    histories/<run_id>.parquet   time histories when ``save_histories: true``

A re-run of the same command reuses every ``runs/*.json`` written by the same rths version
and computes only the missing runs, so an interrupted sweep loses nothing.
"""

import json
import os
import platform
import sys
import tempfile
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from time import perf_counter

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
from pydantic import TypeAdapter

from . import __version__
from .controllers import ControllerSpec
from .indicators import IndicatorSettings, tracking_indicators
from .plant import PlantParams
from .signals import CsvSignal, SignalSpec
from .simulate import simulate_tracking

INDICATOR_COLUMNS = ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct"]
_SIGNAL = TypeAdapter(SignalSpec)
_CONTROLLER = TypeAdapter(ControllerSpec)


def library_versions():
    import numba
    import pydantic
    import scipy

    return {
        "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
        "scipy": scipy.__version__, "pandas": pd.__version__, "pyarrow": pa.__version__,
        "pydantic": pydantic.__version__,
    }


def atomic_write_bytes(path: Path, data: bytes):
    """Write to a temporary file in the same folder, then rename: readers never see half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _history_table(res, q):
    cols = {"t_s": res.t, "d_m": res.d, "dc_m": res.dc, "dm_m": res.dm, "force_n": res.force,
            "dff_m": res.dff, "da_m": res.da, "dfb_m": res.dfb}
    for j in range(q):
        cols[f"xhat_{j + 1}"] = res.xhat[:, j]
    return pa.table(cols)


def execute_run(run: dict, base_dir: str, histories_dir: str | None) -> dict:
    """Simulate one run and return its row. Never raises: failures become a status."""
    t0 = perf_counter()
    row = {"run_id": run["run_id"], "study": run["study"], "signal": run["signal"],
           "controller": run["controller"], "status": "ok", "message": "", "fail_time_s": np.nan}
    row.update({k: np.nan for k in INDICATOR_COLUMNS})
    try:
        p = run["params"]
        fs = p["sample_rate_hz"]
        sig = _SIGNAL.validate_python({k: v for k, v in p["signal"].items() if k != "sha256"})
        d = sig.generate(fs, Path(base_dir)) if isinstance(sig, CsvSignal) else sig.generate(fs)
        ctrl = _CONTROLLER.validate_python(p["controller"])
        res = simulate_tracking(d, fs, ctrl, PlantParams.model_validate(p["plant"]), p["substeps"])
        row["kernel_s"] = res.kernel_s
        if res.status != "ok":
            row.update(status=res.status, message=res.reason, fail_time_s=res.fail_time_s)
        else:
            row.update(tracking_indicators(res.d, res.dm, fs, IndicatorSettings.model_validate(p["indicators"])))
        if histories_dir is not None:
            sink = pa.BufferOutputStream()
            pq.write_table(_history_table(res, res.xhat.shape[1]), sink)
            atomic_write_bytes(Path(histories_dir) / f"{run['run_id']}.parquet", sink.getvalue().to_pybytes())
    except Exception as exc:  # a run that raises is a row, not a crash of the sweep
        row.update(status="error", message=f"{type(exc).__name__}: {exc}")
        row["traceback"] = traceback.format_exc(limit=5)
    row["wall_s"] = perf_counter() - t0
    return row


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
    base = ["run_id", "study", "signal", "controller", "status", *INDICATOR_COLUMNS]
    axes = list(study.config.sweep)
    tail = ["fail_time_s", "message", "wall_s", "kernel_s"]
    cols = {}
    for c in base:
        vals = [r.get(c) for r in rows]
        cols[c] = pa.array(vals, type=pa.float64() if c in INDICATOR_COLUMNS else pa.string())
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


def run_study(study, out_dir="results", jobs: int = 1, progress=None):
    """Run every missing run of ``study``; write and return the indicator table (pandas).

    Parameters
    ----------
    study : :class:`rths.config.Study`.
    out_dir : results root; the study writes to ``out_dir/<study>/``.
    jobs : worker processes (1 = in this process; > 1 = spawn-based pool).
    progress : optional callable ``progress(done, total, row)`` called after each run.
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

    def record(row):
        rec = {"rths_version": __version__, "row": row, "params": by_id[row["run_id"]]["params"]}
        atomic_write_bytes(runs_dir / f"{row['run_id']}.json", json.dumps(rec, allow_nan=True).encode())
        done[row["run_id"]] = row
        if progress:
            progress(len(done), total, row)

    base_dir = str(study.base_dir)
    if jobs <= 1 or len(todo) <= 1:
        for run in todo:
            record(execute_run(run, base_dir, hist_dir))
    else:
        with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(execute_run, run, base_dir, hist_dir) for run in todo]
            for fut in as_completed(futures):
                record(fut.result())

    rows = []
    for r in study.runs:
        row = dict(done[r["run_id"]])
        row["axes"] = r["axes"]
        rows.append(row)
    table = results_table(study, rows)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    atomic_write_bytes(root / "indicators.parquet", sink.getvalue().to_pybytes())
    return table.to_pandas()
