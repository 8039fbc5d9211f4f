"""Indicators of measured tests (``rths evaluate``), written as a simulation's indicator table.

Each file is one test: J1-J3 and the absolute tracking error from its desired and measured
displacement, and J4.. (paper eq. 22) where it holds the NS and reference floor displacements
(``ns_floor<l>``, ``ref_floor<l>``). Every requested profile is evaluated; the table has one row
per file and profile, the profile in the column ``indicators.profile``, exactly as a simulation
study with ``sweep: {indicators.profile: [seed, silva2020]}`` writes it. ``DIR/<study>/`` gets
``indicators.parquet`` (the columns and Parquet metadata of :func:`rths.results.tables.results_table`;
``run_id`` the hash of the run's identity as for a simulation: study, file, controller, profile),
``summary.parquet`` (mean and standard deviation over the files), ``runs/<run_id>.json`` (each
row with its parameters and how its file was read) and ``histories/<run_id>.parquet`` (the
record in SI units, for ``rths plot``; one per file, under its first profile's row).
"""

from __future__ import annotations

import json
from pathlib import Path
from time import perf_counter
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, field_validator

from ..errors import InputFileError
from ..indicators import IndicatorSettings, Window
from ..model_base import STRICT_MODEL
from ..results.layout import HISTORIES_FOLDER
from ..status import RunStatus
from .files import DataSpec, MeasuredRecord, read_measured

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
PROFILE_AXIS = "indicators.profile"


def _both_profiles() -> list[Literal["seed", "silva2020"]]:
    return ["seed", "silva2020"]


class EvaluateIndicators(BaseModel):
    model_config = STRICT_MODEL
    profiles: list[Literal["seed", "silva2020"]] = Field(default_factory=_both_profiles, min_length=1)
    window: Window = Window()
    max_lag_ms: float = Field(50.0, gt=0, description="J1 lag search range [ms]")

    @field_validator("profiles")
    @classmethod
    def _distinct(cls, v):
        if len(set(v)) != len(v):
            raise ValueError(f"expected distinct profiles, found {v}")
        return v


class EvaluateConfig(BaseModel):
    """``rths evaluate``: the test's name, how to read its files, which indicators."""

    model_config = STRICT_MODEL
    kind: Literal["evaluate"] = "evaluate"
    study: str = Field("measured", pattern=NAME_PATTERN, description="results go to DIR/<study>/")
    description: str = ""
    controller: str = Field("test", min_length=1, description="the controller column: the controller the lab ran")
    data: DataSpec = DataSpec()
    indicators: EvaluateIndicators = EvaluateIndicators()
    save_histories: bool = True

    @property
    def axes(self):
        return [PROFILE_AXIS]


class _Study:
    """What :func:`rths.results.tables.results_table` reads of a study."""

    def __init__(self, config, source):
        self.config = config
        self.source = source
        self.name = config.study


def _labels(paths):
    """A signal name per file: its stem, made unique with -2, -3 ..."""
    out, seen = [], {}
    for p in paths:
        stem = Path(p).stem or "test"
        n = seen.get(stem, 0) + 1
        seen[stem] = n
        out.append(stem if n == 1 else f"{stem}-{n}")
    return out


def record_indicators(rec: MeasuredRecord, settings: IndicatorSettings) -> dict:
    """J1-J3, ATE and (with floors) J4.. of one record."""
    from ..indicators import global_indicators, tracking_indicators

    try:
        row = tracking_indicators(rec.signals["desired"], rec.signals["measured"], rec.fs, settings)
    except ValueError as exc:  # a window outside the record
        raise InputFileError(rec.path, f"indicators.window: {exc} (the record is {rec.n / rec.fs:.6g} s)") from None
    ns, ref = rec.floors("ns"), rec.floors("ref")
    if ns.shape[1] or ref.shape[1]:
        if ns.shape[1] != ref.shape[1]:
            raise InputFileError(rec.path, f"floors: {ns.shape[1]} NS floor columns (ns_floor<l>) but "
                                           f"{ref.shape[1]} reference floor columns (ref_floor<l>); J4.. need both")
        row.update(global_indicators(ref, ns, rec.fs, settings, rec.signals["measured"]))
    return row


def read_all(files, cfg: EvaluateConfig):
    """Every file read and mapped (all before any is evaluated, so a bad one fails early)."""
    recs = []
    for f in files:
        recs.append(read_measured(f, cfg.data, need=("desired", "measured"), optional=("command", "force", "floors")))
    return recs


def evaluate_files(files, cfg: EvaluateConfig, out_dir="results", source="command line"):
    """Evaluate every file, write ``DIR/<study>/``; returns the indicator table (pandas)."""
    from .. import __version__
    from ..results.io import atomic_write_bytes, atomic_write_parquet
    from ..results.store import run_id_of, run_identity
    from ..results.tables import results_table, write_tables

    if not files:
        raise InputFileError("FILE", "no files given")
    t_read = perf_counter()
    recs = read_all(files, cfg)
    read_s = (perf_counter() - t_read) / len(recs)
    root = Path(out_dir) / cfg.study
    rows = []
    for rec, label in zip(recs, _labels(files)):
        hist_written = False
        for profile in cfg.indicators.profiles:
            t0 = perf_counter()
            settings = IndicatorSettings(profile=profile, window=cfg.indicators.window,
                                         max_lag_ms=cfg.indicators.max_lag_ms)
            params = {
                "sample_rate_hz": rec.fs,
                "data": {"file": Path(rec.path).name, "sha256": rec.digest, "columns": rec.info["columns"],
                         "units": {r: u.split(" ")[0] for r, u in rec.info["units"].items()},
                         **({"resampled_from_hz": rec.info["resampled_from_hz"]}
                            if "resampled_from_hz" in rec.info else {})},
                "indicators": settings.model_dump(mode="json", exclude_defaults=True),
                "controller": cfg.controller,
            }
            identity = run_identity(cfg.study, label, cfg.controller, {PROFILE_AXIS: profile})
            rid = run_id_of(identity)
            t_ind = perf_counter()
            row = {"run_id": rid, "study": cfg.study, "signal": label, "controller": cfg.controller,
                   "status": RunStatus.OK.value, "message": "", "fail_time_s": np.nan}
            row.update(record_indicators(rec, settings))
            row["indicators_s"] = perf_counter() - t_ind
            row["kernel_s"] = np.nan  # no simulation ran
            row["axes"] = {PROFILE_AXIS: profile}
            if cfg.save_histories and not hist_written:
                atomic_write_parquet(root / HISTORIES_FOLDER / f"{rid}.parquet", history_table(rec))
                hist_written = True
            row["wall_s"] = perf_counter() - t0 + read_s / len(cfg.indicators.profiles)
            body = {"rths_version": __version__, "identity": identity,
                    "row": {k: v for k, v in row.items() if k != "axes"}, "params": params, "source": rec.info}
            atomic_write_bytes(root / "runs" / f"{rid}.json", json.dumps(body, allow_nan=True, default=str).encode(),
                               durable=False)
            rows.append(row)
    study = _Study(cfg, source)
    df, _ = write_tables(root, results_table(study, rows), cfg.axes)
    return df


def history_table(rec: MeasuredRecord):
    """The record as an rths history (t_s, d_m, dm_m, dc_m, force_n, floors), SI units."""
    import pyarrow as pa

    names = {"desired": "d_m", "measured": "dm_m", "command": "dc_m", "force": "force_n"}
    cols = {"t_s": rec.t}
    for role, col in names.items():
        if role in rec.signals:
            cols[col] = rec.signals[role]
    for prefix in ("ns", "ref"):
        fl = rec.floors(prefix)
        for i in range(fl.shape[1]):
            cols[f"{prefix}_floor{i + 1}_m"] = fl[:, i]
    return pa.table(cols)
