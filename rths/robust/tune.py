"""``rths tune``: robust calibration of a controller's parameters (``kind: tune``).

A trial is one set of values of the tuned parameters; its runs are every case (signal, vRTHS
record) x plant sample (``perturb``) x noise seed of the study, through the tuned controller,
computed by the runner (:func:`rths.run.study.compute_runs`) into ``DIR/<study>/runs/``, so each
run is stored and reused by provenance like any study's (the trial's values are one-value sweep
axes of its runs, so they are part of their ids). Its objective is ``objective.statistic`` of
``objective.indicator`` over those runs, a failed run counting as ``objective.failure`` (never
dropped), with a percentile bootstrap interval over the plant samples (each sample with all
its cases; seeded from the optimiser's seed).

Written under ``DIR/<study>/``:

* ``trials/<n>.json`` (``baseline.json``): each finished trial, atomically, with a checksum;
* ``trials.parquet``: one row per trial (the baseline first, when ``tune.baseline``);
* ``best.json``: the best trial's parameters, objective and interval, and the baseline's;
* ``selection.json``: the best values as ``{axes: {controllers.NAME.PARAM: value}}``, so that a
  later study takes them with ``{from: PATH, selected: controllers.NAME.PARAM}``.

Resume: the optimiser is started again from its seed and asks its trials in order; a trial
whose record is stored with the same parameters and the same key (the study's resolved config
but ``optimiser.trials``, the parameters of its runs, and the code fingerprint) is told its
stored objective without running anything; the others are computed (their stored runs reused).
So a killed tune, run again, gives the trials table an uninterrupted one gives, and a tune run
again with more ``trials`` continues the same sequence.
"""

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..results.io import atomic_write_bytes, atomic_write_parquet
from ..results.layout import BEST_FILE, SELECTION_FILE, TRIALS_FILE, TRIALS_FOLDER
from ..results.paired import bootstrap_ci, bootstrap_rng, resample_indices, statistic
from ..status import RunStatus
from .settings import configured_values, tuned_axes

TRIAL_FORMAT = "rths-trial/1"
BASELINE = -1  # the trial number of the configured values


@dataclass
class TuneOutcome:
    table: object  # the trials table (pandas)
    best: dict
    replayed: int  # trials read back from their records
    computed: int  # trials evaluated in this invocation


def objective_of(rows, objective, tuned_keys=(), perturbed=(), seed: int = 0):
    """(value, lo, hi, counts) of ``objective`` over a trial's rows.

    The runs form a (samples, cases) matrix (one sample per perturbation ``seed``, or one per run
    without a perturbation); a failed run is ``objective.penalty`` (inf by default); the
    statistic is over every entry and the interval resamples whole samples.
    """
    units: dict[Any, int] = {}
    cols: dict[tuple[Any, str], int] = {}
    cells = []
    for r in rows:
        axes = r.get("axes") or {}
        unit = axes.get("seed") if "seed" in axes else len(units)
        other = {k: v for k, v in axes.items() if k != "seed" and k not in tuned_keys and k not in perturbed}
        col = (r["signal"], json.dumps(other, sort_keys=True, default=str))
        u = units.setdefault(unit, len(units))
        c = cols.setdefault(col, len(cols))
        ok = r["status"] == RunStatus.OK
        v = r.get(objective.indicator)
        v = float(v) if ok and v is not None and np.isfinite(v) else objective.penalty
        cells.append((u, c, v))
    mat = np.full((len(units), len(cols)), np.nan)
    for u, c, v in cells:
        mat[u, c] = v
    counts = {"n_runs": len(rows), "n_failed": sum(r["status"] != RunStatus.OK for r in rows),
              "n_diverged": sum(r["status"] == RunStatus.DIVERGED for r in rows),
              "n_error": sum(r["status"] == RunStatus.ERROR for r in rows)}
    if not rows:
        return np.inf, np.nan, np.nan, counts
    if np.isnan(mat).any():  # an incomplete design (should not happen): every run, one unit each
        mat = np.array([v for _, _, v in cells])[:, None]

    def func(x):
        return statistic(x, objective.statistic, objective.q, axis=-1)

    idx = resample_indices(mat.shape[0], objective.bootstrap, bootstrap_rng(seed, 0x74756E65))
    value, lo, hi = bootstrap_ci(mat, func, indices=idx, level=objective.level)
    return value, lo, hi, counts


def tune_key(study) -> str:
    """What a stored trial's objective depends on besides its values: the resolved config (but
    the number of trials), the parameters of the runs of the configured values (file digests,
    plant, cases) and the code fingerprint."""
    from ..results.store import canonical_json, code_fingerprint

    cfg = study.config.model_dump(mode="json")
    cfg["tune"]["optimiser"].pop("trials", None)
    runs = [r["params"] for r in study.runs]
    body = canonical_json({"config": cfg, "runs": runs, "code": code_fingerprint()})
    return hashlib.sha256(body.encode()).hexdigest()[:32]


def _encode(rec: dict) -> bytes:
    from ..results.store import canonical_json

    body = dict(rec, format=TRIAL_FORMAT)
    body["sha256"] = hashlib.sha256(canonical_json(body).encode()).hexdigest()
    return canonical_json(body).encode()


def _read(path: Path):
    from ..results.store import canonical_json

    try:
        rec = json.loads(path.read_bytes())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
    if not isinstance(rec, dict) or rec.get("format") != TRIAL_FORMAT or not isinstance(rec.get("sha256"), str):
        return None
    body = {k: v for k, v in rec.items() if k != "sha256"}
    if hashlib.sha256(canonical_json(body).encode()).hexdigest() != rec["sha256"]:
        return None
    return rec


def _trial_file(root, number):
    return root / TRIALS_FOLDER / ("baseline.json" if number == BASELINE else f"{number:06d}.json")


def run_tune(study, out_dir="results", jobs: int = 1, progress=None, fresh: bool = False, *,
             trial_study) -> TuneOutcome:
    """Run (or resume) the tune ``study``; write its folder and return the outcome. ``trial_study(study,
    values)``: the plain study of one trial (:func:`rths.study.kinds.tune.trial_study`; raises
    ConfigError for values the controller rejects).

    ``progress(kind, info)`` is called with ``("trial", {number, total, params})`` when a trial
    starts, ``("runs", {done, total})`` as its runs finish and ``("done", record)`` at its end.
    """
    from ..run.executors import process_pool
    from ..run.study import check_output_root, compute_runs

    cfg = study.config
    tune = cfg.tune
    root = check_output_root(out_dir) / study.name
    (root / TRIALS_FOLDER).mkdir(parents=True, exist_ok=True)
    key = tune_key(study)
    keys = tuned_axes(tune)
    perturbed = list(cfg.perturb.params) if cfg.perturb is not None else []
    records, stats = [], {"replayed": 0, "computed": 0}
    pool = process_pool(jobs) if jobs > 1 else None
    report = progress or (lambda kind, info: None)

    def evaluate_trial(number, values):
        stored = None if fresh else _read(_trial_file(root, number))
        if stored is not None and stored.get("key") == key and stored.get("params") == values:
            stats["replayed"] += 1
            rec = stored
        else:
            report("trial", {"number": number, "total": tune.optimiser.trials, "params": values})
            t0 = time.perf_counter()
            rec = {"trial": number, "role": "baseline" if number == BASELINE else "trial", "params": values,
                   "key": key, "message": ""}
            try:
                sub = trial_study(study, values)
            except ConfigError as exc:
                value, lo, hi = np.inf, np.nan, np.nan
                counts = {"n_runs": 0, "n_failed": 0, "n_diverged": 0, "n_error": 0}
                rec["message"] = "; ".join(f"{loc}: {msg}" for loc, msg in exc.issues)[:2000]
                rec["status"] = "invalid"
            else:
                rows, _, _ = compute_runs(
                    sub, root, jobs, lambda done, total, row: report("runs", {"done": done, "total": total}),
                    "processes" if pool is not None else "serial", pool=pool, fresh=fresh)
                value, lo, hi, counts = objective_of(rows, tune.objective, tuple(keys.values()), perturbed,
                                                     tune.optimiser.seed)
                rec["status"] = "ok" if np.isfinite(value) else "failed"
            rec.update(objective=float(value), objective_lo=float(lo), objective_hi=float(hi), **counts,
                       wall_s=time.perf_counter() - t0)
            atomic_write_bytes(_trial_file(root, number), _encode(rec), durable=False)
            stats["computed"] += 1
        records.append(rec)
        _write_table(root, records, tune, cfg)
        report("done", rec)
        return rec["objective"]

    try:
        if tune.baseline:
            evaluate_trial(BASELINE, configured_values(cfg))
        counter = iter(range(tune.optimiser.trials))

        def evaluate(values):
            return evaluate_trial(next(counter), values)

        from .optimisers import drive

        drive(tune.optimiser, tune.params, evaluate)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    best = _write_best(root, records, tune, cfg)
    return TuneOutcome(_frame(records, tune), best, stats["replayed"], stats["computed"])


TABLE_COLUMNS = ("objective", "objective_lo", "objective_hi", "n_runs", "n_failed", "n_diverged", "n_error")


def _frame(records, tune):
    import pandas as pd

    rows = []
    for r in records:
        rows.append({"trial": r["trial"], "role": r["role"], "status": r["status"],
                     **{name: r["params"][name] for name in tune.params},
                     **{c: r[c] for c in TABLE_COLUMNS}, "message": r["message"], "wall_s": r["wall_s"]})
    df = pd.DataFrame(rows)
    trial = df["role"] == "trial"
    df["best_so_far"] = df["objective"].where(trial).cummin()
    return df


def _write_table(root, records, tune, cfg):
    import pyarrow as pa

    from .. import __version__

    df = _frame(records, tune)
    for name, p in tune.params.items():  # a choice column of mixed types is stored as text
        if p.choices is not None and len({type(c) for c in p.choices}) > 1:
            df[name] = df[name].map(str)
    meta = {"rths.config": json.dumps(cfg.model_dump(mode="json"), sort_keys=True), "rths.version": __version__,
            "rths.tune.axes": json.dumps(tuned_axes(tune))}
    atomic_write_parquet(root / TRIALS_FILE, pa.Table.from_pandas(df, preserve_index=False), meta, durable=False)


def _summary(rec, tune):
    return {"trial": rec["trial"], "params": rec["params"],
            "axes": {tuned_axes(tune)[k]: v for k, v in rec["params"].items()},
            "objective": rec["objective"], "objective_lo": rec["objective_lo"], "objective_hi": rec["objective_hi"],
            "n_runs": rec["n_runs"], "n_failed": rec["n_failed"], "status": rec["status"]}


def best_record(records):
    """The trial (not the baseline) with the smallest objective; the first of equals."""
    trials = [r for r in records if r["role"] == "trial"]
    if not trials:
        return None
    return min(trials, key=lambda r: (r["objective"], r["trial"]))


def _write_best(root, records, tune, cfg):
    best = best_record(records)
    base = next((r for r in records if r["role"] == "baseline"), None)
    out = {"study": cfg.study, "controller": tune.controller, "objective": tune.objective.model_dump(mode="json"),
           "statistic": tune.objective.describe(), "optimiser": tune.optimiser.model_dump(mode="json"),
           "trials": sum(r["role"] == "trial" for r in records),
           "best": _summary(best, tune) if best else None, "baseline": _summary(base, tune) if base else None}
    if best is not None:
        out["params"] = dict(best["params"])
        out["axes"] = {tuned_axes(tune)[k]: v for k, v in best["params"].items()}
    atomic_write_bytes(root / BEST_FILE, (json.dumps(out, indent=2, allow_nan=True) + "\n").encode())
    if best is not None:
        selection = {"metric": tune.objective.indicator, "statistic": tune.objective.describe(),
                     "controller": tune.controller, "value": best["objective"], "axes": out["axes"]}
        atomic_write_bytes(root / SELECTION_FILE, (json.dumps(selection, indent=2, allow_nan=True) + "\n").encode())
    return out
