"""One run, from its resolved parameters to its row: what a worker process executes.

Kept light (no pandas; pyarrow only to write histories) so that worker processes start fast.
"""

import json
import os
import traceback
from functools import cache, lru_cache
from pathlib import Path
from time import perf_counter

import numpy as np
from pydantic import TypeAdapter

from ..columns import INDICATOR_COLUMNS, TRUE_COLUMNS
from ..controllers import ControllerSpec
from ..ground_motions import RecordSpec
from ..indicators import IndicatorSettings, global_indicator_names, global_indicators, tracking_indicators
from ..plant import PlantParams
from ..results.io import atomic_write_parquet
from ..sensors import SensorSpec
from ..signals import SignalSpec
from ..simulate import prepare_tracking
from ..status import RunStatus


@cache
def _adapter(spec):
    """The validator of a run's section, built when a run first needs it (each costs ms)."""
    return TypeAdapter(spec)


def _history_table(res, q):
    import pyarrow as pa

    cols = {"t_s": res.t, "d_m": res.d, "dc_m": res.dc, "dm_m": res.dm, "force_n": res.force,
            "dff_m": res.dff, "da_m": res.da, "dfb_m": res.dfb}
    if res.x_true is not None:  # a sensor measures: d^m is the recorded reading, x_m the true piston position
        cols["x_m"] = res.x_true
    for j in range(q):
        cols[f"xhat_{j + 1}"] = res.xhat[:, j]
    for name, values in res.histories.items():  # what a user's controller declares
        if values.ndim == 1:
            cols[name] = values
        else:
            for j in range(values.shape[1]):
                cols[f"{name}_{j + 1}"] = values[:, j]
    if hasattr(res, "ns_floors"):
        n = len(res.ns_floors)
        for i in range(res.ns_floors.shape[1]):
            cols[f"ns_floor{i + 1}_m"] = res.ns_floors[:, i]
        for i in range(res.ref_floors.shape[1]):
            cols[f"ref_floor{i + 1}_m"] = res.ref_floors[:n, i]
        cols["ref_force_n"] = res.ref_force[:n]
    return pa.table(cols)


@lru_cache(maxsize=16)
def _desired(signal_json, fs, base_dir, plant_json):
    # a sweep over controller or plant settings tracks the same signal in every run: generate it
    # once per process (the kernel only reads d in prescribed tracking)
    sig = _adapter(SignalSpec).validate_python(_strip_digests(json.loads(signal_json)))
    plant = PlantParams.model_validate(json.loads(plant_json))
    return sig.generate(fs, Path(base_dir), plant)


def _strip_digests(obj):
    if isinstance(obj, dict):
        return {k: _strip_digests(v) for k, v in obj.items() if k != "sha256"}
    return obj


def _prepare(p: dict, base_dir: Path, row: dict):
    """The run (tracking or vRTHS) ready for its loop; fills the case columns of ``row``."""
    fs = p["sample_rate_hz"]
    plant = PlantParams.model_validate(p["plant"])
    ctrl = _adapter(ControllerSpec).validate_python(p["controller"])
    sensors = [_adapter(SensorSpec).validate_python(x) for x in p.get("sensors", ())]
    if "signal" in p:
        d = _desired(json.dumps(p["signal"], sort_keys=True), fs, str(base_dir), json.dumps(p["plant"], sort_keys=True))
        return prepare_tracking(d, fs, ctrl, plant, p["substeps"], sensors, p.get("seed"))
    from ..vrths import prepare_vrths

    v = p["vrths"]
    partition = v.get("partition")
    # a partitioned case's reference is the linear structure: it does not depend on the plant
    plant_key = "" if partition is not None else json.dumps(p["plant"], sort_keys=True)
    frame, ag, pga_g, reference = _vrths_case(json.dumps(v, sort_keys=True), fs, str(base_dir), plant_key,
                                              p["substeps"])
    row["pga_g"] = pga_g
    if partition is not None:
        from ..silva2020 import PartitionSpec

        partition = PartitionSpec.model_validate(partition)
    return prepare_vrths(frame, ag, fs, ctrl, plant, p["substeps"], v["integrator"], v["bound_m"], reference,
                         sensors, partition, p.get("seed"))


def prepare_run(run: dict, base_dir: Path, row: dict):
    """The run ready for its loop (every executed run passes here, alone or in an ensemble)."""
    return _prepare(run["params"], base_dir, row)


@lru_cache(maxsize=16)
def _vrths_case(vrths_json, fs, base_dir, plant_json, substeps):
    # every controller of a study runs the same case: load the record and simulate the
    # reference structure once per process (the kernels only read ag and the reference)
    from ..ground_motions import G
    from ..structures import build_structure
    from ..vrths import prepare_ground_motion, simulate_reference

    v = json.loads(vrths_json)
    rec = _adapter(RecordSpec).validate_python(_strip_digests(v["record"]))
    ag, gm = prepare_ground_motion(rec, Path(base_dir), fs, v["record_name"], pga_g=v.get("pga_g"),
                                   factor=v.get("factor"), pad_s=v["pad_s"], duration_s=v["duration_s"])
    frame = build_structure(v["structure"])
    if v.get("partition") is not None:
        from ..vrths import simulate_partition_reference

        reference = simulate_partition_reference(frame, ag, fs, v["integrator"], v["bound_m"])
    else:
        plant = PlantParams.model_validate(json.loads(plant_json))
        reference = simulate_reference(frame, ag, fs, plant, v["integrator"], substeps, v["bound_m"])
    return frame, ag, gm.pga / G, reference


def _new_row(run):
    row = {"run_id": run["run_id"], "study": run["study"], "signal": run["signal"],
           "controller": run["controller"], "status": RunStatus.OK.value, "message": "", "fail_time_s": np.nan}
    row.update(dict.fromkeys(INDICATOR_COLUMNS, np.nan))
    row.update(run.get("columns", {}))
    return row


def _error(row, exc):
    row.update(status=RunStatus.ERROR.value, message=f"{type(exc).__name__}: {exc}")
    row["traceback"] = "".join(traceback.format_exception(exc, limit=5))


def _finish_row(run, row, res, histories_dir):
    """Indicators (and histories) of a simulated run into its row."""
    p = run["params"]
    fs = p["sample_rate_hz"]
    row["kernel_s"] = res.kernel_s
    t_ind = perf_counter()
    settings = IndicatorSettings.model_validate(p["indicators"])
    vrths = hasattr(res, "ns_floors")
    if vrths:
        row.update(dict.fromkeys(global_indicator_names(res.ref_floors.shape[1], settings.profile), np.nan))
    if res.x_true is not None:
        row.update(dict.fromkeys(TRUE_COLUMNS.values(), np.nan))
    if res.status != RunStatus.OK:
        row.update(status=res.status, message=res.reason, fail_time_s=res.fail_time_s)
        if res.capacity_limit == res.capacity_limit:  # a capacity status: the limit and the value that reached it
            row.update(capacity_limit=res.capacity_limit, capacity_value=res.capacity_value)
    else:
        row.update(tracking_indicators(res.d, res.dm, fs, settings))
        if res.x_true is not None:  # J1-J3 of the true piston position beside those of the recorded reading
            true = tracking_indicators(res.d, res.x_true, fs, settings)
            row.update({col: true[key] for key, col in TRUE_COLUMNS.items()})
        if vrths:
            row.update(global_indicators(res.ref_floors, res.ns_floors, fs, settings, res.dm))
    row["indicators_s"] = perf_counter() - t_ind
    if histories_dir is not None and run.get("save_history", True):
        atomic_write_parquet(Path(histories_dir) / f"{run['run_id']}.parquet", _history_table(res, res.xhat.shape[1]))


def execute_run(run: dict, base_dir: str, histories_dir: str | None) -> dict:
    """Simulate one run and return its row. Never raises: failures become a status."""
    t0 = perf_counter()
    row = _new_row(run)
    try:
        res = prepare_run(run, Path(base_dir), row).run()
        _finish_row(run, row, res, histories_dir)
    except Exception as exc:  # noqa: BLE001 - a run that raises is a row, not a crash of the sweep
        _error(row, exc)
    row["wall_s"] = perf_counter() - t0
    return row


ENSEMBLE = os.environ.get("RTHS_ENSEMBLE", "1") != "0"
"""Runs of a batch that share their blocks, length and rate run as one ensemble (lanes);
``RTHS_ENSEMBLE=0`` runs each alone (the same numbers, bit for bit)."""


def execute_runs(runs, base_dir: str, histories_dir: str | None) -> list:
    """The rows of a batch of runs: those that can run in lock-step as an ensemble do
    (:func:`rths.blocks.ensemble.run_lanes`), the others alone; every run's row as
    :func:`execute_run` gives it (``wall_s`` is the run's share of the batch)."""
    if not ENSEMBLE or len(runs) < 2:
        return [execute_run(run, base_dir, histories_dir) for run in runs]
    from ..blocks.ensemble import run_lanes

    t0 = perf_counter()
    rows = [_new_row(run) for run in runs]
    prepared, where = [], []
    for i, (run, row) in enumerate(zip(runs, rows)):
        try:
            prepared.append(prepare_run(run, Path(base_dir), row))
            where.append(i)
        except Exception as exc:  # noqa: BLE001 - a run that raises is a row
            _error(row, exc)
    for i, pr, loop in zip(where, prepared, run_lanes(prepared)):
        try:
            if isinstance(loop, Exception):
                raise loop
            _finish_row(runs[i], rows[i], pr.finish(loop), histories_dir)
        except Exception as exc:  # noqa: BLE001 - a run that raises is a row
            _error(rows[i], exc)
    share = (perf_counter() - t0) / len(runs)
    for row in rows:
        row["wall_s"] = share
    return rows
