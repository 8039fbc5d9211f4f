"""Executing a study's runs (serial, a spawn-based process pool, or Dask) and writing its folder.

Layout under ``DIR/<study>/`` (:mod:`rths.results.layout`)::

    indicators.parquet      one row per configured run, in the config's expansion order
    summary.parquet         mean and standard deviation per controller and sweep point
    runs/<run_id>.json      each run's record, written atomically as soon as it finishes
    histories/<run_id>.parquet   time histories when ``save_histories`` asks for them

A re-run of the same command reuses every stored run whose parameters and code fingerprint
equal the current run's (:mod:`rths.results.store`) and computes the rest, so an interrupted
sweep loses nothing and a changed config or code never shows an old number.
"""

import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ..results.io import atomic_write_bytes
from ..results.layout import HISTORIES_FOLDER, RUNS_FOLDER, SELECTION_FILE
from ..results.tables import results_table, select_point, write_tables
from ..status import CAPACITY_STATUSES, DIVERGED_STATUSES, FAILED_STATUSES
from .executors import run_dask, run_processes, run_serial

NAME_FIELDS = ("run_id", "study", "signal", "controller", "record")


"""Row fields that name a run: they always come from the current config, never from a store."""


@dataclass
class RunCounts:
    """What ``run_study`` did with each configured run."""

    total: int = 0
    reused: int = 0
    computed: int = 0  # no stored result (with fresh: every run)
    recomputed: int = 0  # a stored result that was stale (parameters, code), an error, or unreadable
    failed: int = 0  # rows with status error (FAILED_STATUSES) after this invocation
    diverged: int = 0  # DIVERGED_STATUSES
    capacity: int = 0  # rows that ended at the actuator's capacity (CAPACITY_STATUSES: force_capacity, ...)
    unreadable: list = field(default_factory=list)  # run files that were corrupt or truncated
    fresh: bool = False  # --fresh: every run computed, no stored one read (so none is "stale")

    def line(self, name=None):
        head = f"{name}: " if name else ""
        done = (f"{self.computed} computed fresh (--fresh)" if self.fresh else
                f"{self.computed} computed, {self.recomputed} recomputed (stale)")
        return (f"{head}{self.total} runs: {self.reused} reused, {done}, {self.failed} failed"
                + (f", {self.diverged} diverged" if self.diverged else "")
                + (f", {self.capacity} at the actuator's capacity" if self.capacity else ""))

    def not_ok(self, capacity: bool = True) -> int:
        """The runs that did not end ok: errors and divergences, and with ``capacity`` those at the
        actuator's capacity (what makes ``rths run`` exit 1)."""
        return self.failed + self.diverged + (self.capacity if capacity else 0)

    def __add__(self, other: "RunCounts") -> "RunCounts":
        """Two studies' counts together (the last line of an invocation of several)."""
        return RunCounts(self.total + other.total, self.reused + other.reused, self.computed + other.computed,
                         self.recomputed + other.recomputed, self.failed + other.failed,
                         self.diverged + other.diverged, self.capacity + other.capacity,
                         self.unreadable + other.unreadable, self.fresh or other.fresh)


@dataclass
class StudyOutcome:
    table: pd.DataFrame
    counts: RunCounts
    metadata: dict[bytes, bytes] = field(default_factory=dict)  # the indicator table's (provenance)


def check_output_root(out_dir) -> Path:
    """``out_dir`` as a folder rths can write, created if absent; :class:`OutputError` if not.

    Checked before any run: a regular file, a path under a file, or a folder that cannot be
    written to fails here, with nothing written.
    """
    from ..errors import OutputError

    out = Path(out_dir)
    for parent in [out, *out.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise OutputError(parent, "expected a folder for results, found a file" if parent == out
                                  else f"cannot hold the results folder {out}: it is a file, not a folder")
            break
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = tempfile.NamedTemporaryFile(dir=out, prefix=".rths-probe-", delete=True)
        probe.close()
    except OSError as exc:
        raise OutputError(out, f"cannot write results here ({exc.strerror or exc})") from None
    return out


def _stored_result(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in NAME_FIELDS}


def _history_file(hist_dir, run_id):
    return Path(hist_dir) / f"{run_id}.parquet"


def run_study(study, out_dir="results", jobs: int = 1, progress=None, executor: str = "auto",
              scheduler: str | None = None, local_workers: int | None = None, pool=None,
              fresh: bool = False) -> StudyOutcome:
    """Run what ``study`` needs; write and return the indicator table and what was done.

    Each configured run reuses its stored result only if that is intact and was computed from
    the same parameters by the same code (:mod:`rths.results.store`); otherwise it is computed (runs
    with equal parameters once) and stored. ``fresh`` recomputes everything.

    Parameters
    ----------
    study : :class:`rths.study.schema.Study`.
    out_dir : results root; the study writes to ``out_dir/<study>/``.
    jobs : worker processes for ``executor="processes"`` (``auto``: serial for 1, else processes).
    progress : optional callable ``progress(done, total, row)`` called as runs finish.
    executor : ``auto``, ``serial``, ``processes`` or ``dask`` (see :mod:`rths.run.executors`).
    scheduler, local_workers : the Dask cluster (an address, or a LocalCluster size).
    pool : an open process pool to use (``executor="processes"``), e.g. shared by several studies.
    fresh : recompute every run, whatever is stored.
    """
    root = check_output_root(out_dir) / study.name
    rows, counts, code = compute_runs(study, root, jobs, progress, executor, scheduler, local_workers, pool, fresh)
    table = results_table(study, rows, code)
    df, summary = write_tables(root, table, study.config.axes)
    if study.config.select is not None:
        selection = select_point(summary, study.config.select, study.config.axes)
        atomic_write_bytes(root / SELECTION_FILE, json.dumps(selection, indent=2).encode())
    if study.config.perturb is not None:
        from ..results.paired import write_paired

        write_paired(root, df, study.config, table.schema.metadata)
    return StudyOutcome(df, counts, table.schema.metadata)


def compute_runs(study, root, jobs: int = 1, progress=None, executor: str = "auto", scheduler=None,
                 local_workers=None, pool=None, fresh: bool = False):
    """Reuse or compute every run of ``study`` under ``root`` (``root/runs/``, ``root/histories/``).

    Returns ``(rows, counts, code)``: one row per configured run in expansion order (names from
    the config, ``axes`` its sweep point), the :class:`RunCounts` and the code fingerprint.
    :func:`run_study` writes the tables from them; ``rths tune`` and sensitivity studies call it
    for their own sets of runs.
    """
    from ..results.store import ABSENT, code_fingerprint, digest, encode_run, read_run, reuse_verdict, run_path

    root = Path(root)
    runs_dir = root / RUNS_FOLDER
    runs_dir.mkdir(parents=True, exist_ok=True)
    hist_dir = root / HISTORIES_FOLDER if study.config.save_histories else None
    code = code_fingerprint()
    counts = RunCounts(total=len(study.runs))
    results, todo = {}, []
    for r in study.runs:
        path = run_path(runs_dir, r["run_id"])
        exists = path.exists()
        rec = None if fresh else read_run(path)
        verdict = (ABSENT if not exists else "fresh") if fresh else reuse_verdict(rec, r, code, exists)
        if verdict is None and hist_dir is not None and r["save_history"] \
                and not _history_file(hist_dir, r["run_id"]).is_file():
            verdict = "history"  # histories asked for now, not stored then
        if verdict is None:
            assert rec is not None  # reuse_verdict passes a stored record only
            results[r["run_id"]] = rec["result"]
            counts.reused += 1
            continue
        if verdict == "corrupt":
            counts.unreadable.append(str(path))
        todo.append((r, verdict))
    counts.fresh = fresh
    counts.computed = len(todo) if fresh else sum(v == ABSENT for _, v in todo)
    counts.recomputed = len(todo) - counts.computed
    if progress:
        progress(len(results), counts.total, None)

    # runs with equal parameters are computed once; each keeps its own row and files
    groups: dict[str, list[dict[str, Any]]] = {}
    for r, _ in todo:
        groups.setdefault(digest(r["params"]), []).append(r)
    tasks, members = [], {}
    for grp in groups.values():
        tasks.append(dict(grp[0], save_history=hist_dir is not None and any(m["save_history"] for m in grp)))
        members[grp[0]["run_id"]] = grp

    base_dir = str(study.base_dir)
    hist_arg = str(hist_dir) if hist_dir is not None else None
    if executor == "auto":
        executor = "serial" if jobs <= 1 or len(tasks) <= 1 else "processes"
    if executor == "serial":
        finished = run_serial(tasks, base_dir, hist_arg)
    elif executor == "processes":
        finished = run_processes(tasks, base_dir, hist_arg, jobs, pool)
    elif executor == "dask":
        finished = run_dask(tasks, base_dir, hist_arg, scheduler, local_workers)
    else:
        raise ValueError(f"executor: expected auto, serial, processes or dask, found {executor!r}")
    for batch_rows in finished:
        for row in batch_rows:
            result = _stored_result(row)
            for m in members[row["run_id"]]:
                _place_history(hist_dir, row["run_id"], m)
                atomic_write_bytes(run_path(runs_dir, m["run_id"]), encode_run(m, result, code), durable=False)
                results[m["run_id"]] = result
            if hist_dir is not None and not members[row["run_id"]][0]["save_history"]:
                _history_file(hist_dir, row["run_id"]).unlink(missing_ok=True)
        if progress:
            progress(len(results), counts.total, batch_rows[-1])

    rows = []
    for r in study.runs:
        row = {**results[r["run_id"]], **{k: r[k] for k in ("run_id", "study", "signal", "controller")}}
        for col in ("record", "benchmark_case", "protocol"):
            if col in r["columns"]:
                row[col] = r["columns"][col]
        row["axes"] = r["axes"]
        rows.append(row)
    counts.failed = sum(row["status"] in FAILED_STATUSES for row in rows)
    counts.diverged = sum(row["status"] in DIVERGED_STATUSES for row in rows)
    counts.capacity = sum(row["status"] in CAPACITY_STATUSES for row in rows)
    return rows, counts, code


def _place_history(hist_dir, computed_id, run):
    """Give ``run`` the histories computed under ``computed_id`` (or drop a stale file)."""
    if hist_dir is None:
        return
    target = _history_file(hist_dir, run["run_id"])
    if not run["save_history"]:
        if run["run_id"] != computed_id:
            target.unlink(missing_ok=True)  # from an earlier computation: stale now
        return
    if run["run_id"] != computed_id:
        atomic_write_bytes(target, _history_file(hist_dir, computed_id).read_bytes(), durable=False)
