"""The regression check: compare a results folder with a stored baseline (``rths check``).

``rths check RESULTS_DIR --baseline BASELINE_DIR [--rtol X] [--atol X] [--tol COL=RTOL[,ATOL]]
[--update]``

Folders
    RESULTS_DIR and BASELINE_DIR are each a *study folder* (it holds ``indicators.parquet``) or a
    *root* (its sub-folders are study folders, as ``rths run --out DIR`` writes them). Two roots:
    every study of either is compared, pairing studies by folder name; a study in only one of
    them makes all its runs new (results only) or missing (baseline only). A study folder
    against a root: only that study is compared, with the root's folder of the same name. Two
    study folders: compared with each other whatever their names.

Matching runs (on their identity)
    1. ``run_id`` (the hash of a configured run's study, case and controller names and sweep
       point) is the key: the same id on both sides is the same configured run.
    2. The runs left over on each side (ids of another rths version) are paired on their
       *identifying columns*: every column that is not an indicator (``j<N>_...``, ``ate_...``,
       ``capacity_...``)
       and not a status or measurement column (``run_id``, ``status``, ``fail_time_s``,
       ``message``, ``wall_s``, ``kernel_s``), i.e. study, signal, record, pga_g, controller and
       the sweep-axis columns.
    3. What is still unpaired is ``new`` (results only) or ``missing`` (baseline only); each
       fails.
    A matched run whose parameters differ (from both sides' ``runs/<run_id>.json``, on the keys
    both give) and whose indicators fail is reported as ``parameters changed``, naming them;
    one whose indicators pass anyway passes, with a note.

Comparing a matched run
    Every indicator column (``j<N>_...``, ``ate_...`` and a capacity run's ``capacity_limit`` and
    ``capacity_value``, from either side) with
    ``|result - baseline| <= atol + rtol * |baseline|``. Defaults: ``j1_delay_ms`` within one
    controller sample, ``atol = 1000 / f_s`` ms, ``rtol = 0`` (f_s from the run's
    ``runs/<run_id>.json`` params ``sample_rate_hz``, else the Parquet metadata ``rths.config``,
    else 1024 Hz); every other indicator :data:`DEFAULT_RTOL` and :data:`DEFAULT_ATOL`.
    ``--rtol``/``--atol`` replace those for all columns but J1; ``--tol PATTERN=RTOL[,ATOL]``
    (repeatable, shell-style pattern, last match wins) sets a column's own, J1 included. NaN
    equals NaN; NaN against a number (either way) fails. A run passes when every indicator is
    within its tolerance and its ``status`` equals the baseline's (so a run that diverges in both
    passes; a baseline run that is not ok is listed as a note).

Output: a rich table of the worst failed runs (largest deviation / tolerance first; structural
failures, i.e. status, NaN, changed, new, missing, count as infinite), at most
:data:`MAX_OFFENDERS`, then exactly one closing line ``N passed, M failed`` (N, M: runs). Exit
0 when M == 0, 1 otherwise, 2 on bad input (a missing folder, no ``indicators.parquet``, an
unreadable Parquet file, a bad ``--tol``), naming the path.

``--update`` copies the results' ``indicators.parquet``, ``summary.parquet`` and the
``runs/<run_id>.json`` of their rows into the baseline (``BASELINE_DIR/<study>/`` for a root, or
BASELINE_DIR itself when it is a study folder), removes run files of runs no longer in the
table, prints what it wrote and exits 0. Baseline studies absent from the results are kept.
"""

from __future__ import annotations

import fnmatch
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..columns import MEASUREMENT_COLUMNS
from ..model_base import DEFAULT_SAMPLE_RATE_HZ
from ..status import RunStatus
from .layout import INDICATORS_FILE

if TYPE_CHECKING:
    import pandas as pd

DEFAULT_RTOL = 1e-6
"""Relative tolerance of every indicator but J1."""
DEFAULT_ATOL = 1e-9
"""Absolute tolerance of every indicator but J1 (in the column's unit)."""
"""f_s for J1's one-sample tolerance when neither the run file nor the metadata gives one."""
J1_COLUMN = "j1_delay_ms"
J1_SAMPLES = 1.0
"""J1's default tolerance in controller samples (atol = J1_SAMPLES * 1000 / f_s ms)."""
MAX_OFFENDERS = 20
SLACK = 1e-9
"""Relative slack on every bound: a J1 shift of exactly one sample is not failed by rounding."""

INDICATOR_PATTERN = re.compile(r"^(j\d+_|ate_|capacity_)")  # capacity_*: a capacity run's limit and value
NON_IDENTIFYING = frozenset({"run_id", "status", "fail_time_s", "message", "traceback", *MEASUREMENT_COLUMNS})
CLOSING_LINE = re.compile(r"^(\d+) passed, (\d+) failed$")

# run outcomes; all but "pass" fail
PASS, TOLERANCE, NAN, STATUS, CHANGED, NEW, MISSING = "pass", "tolerance", "nan", "status", "changed", "new", "missing"
_PROBLEM = {TOLERANCE: "outside tolerance", NAN: "NaN mismatch", STATUS: "status changed",
            CHANGED: "parameters changed", NEW: "new", MISSING: "missing"}
_RANK = {STATUS: 0, NAN: 1, CHANGED: 2, MISSING: 3, NEW: 4, TOLERANCE: 5, PASS: 6}


class CheckInputError(Exception):
    """Bad input (exit 2): ``path`` is the file or folder at fault."""

    def __init__(self, path, message):
        super().__init__(f"{path}: {message}")
        self.path = Path(path)


@dataclass
class ColumnOutcome:
    """One indicator of one run: both values, the tolerance used and the verdict."""

    column: str
    baseline: float
    result: float
    rtol: float
    atol: float
    deviation: float  # |result - baseline|; inf for NaN against a number
    ratio: float  # deviation / (atol + rtol |baseline|); inf for NaN against a number
    outcome: str  # "ok", TOLERANCE or NAN

    @property
    def passed(self):
        return self.outcome == "ok"


@dataclass
class RunOutcome:
    """One run: matched, changed, new or missing, with its column outcomes."""

    study: str
    kind: str  # PASS, TOLERANCE, NAN, STATUS, CHANGED, NEW, MISSING
    run_id: str | None  # the results' id (None: missing)
    baseline_run_id: str | None  # the baseline's id (None: new)
    case: dict  # identifying columns (signal, controller, record, pga_g, sweep axes ...)
    status: str | None = None
    baseline_status: str | None = None
    sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ
    columns: list = field(default_factory=list)  # [ColumnOutcome]
    details: list = field(default_factory=list)  # [str]: parameter differences, messages

    @property
    def passed(self):
        return self.kind == PASS

    @property
    def failed_columns(self):
        return [c for c in self.columns if not c.passed]

    @property
    def worst(self) -> ColumnOutcome | None:
        cols = self.failed_columns or [c for c in self.columns if c.deviation > 0]
        return max(cols, key=lambda c: c.ratio) if cols else None

    @property
    def score(self):
        """How bad: the largest deviation / tolerance; infinite for a structural failure."""
        if self.kind in (PASS, TOLERANCE):
            w = self.worst
            return w.ratio if w is not None else 0.0
        return math.inf

    @property
    def label(self):
        c = self.case
        parts = [str(c.get(k)) for k in ("signal", "controller") if c.get(k) is not None]
        extra = [f"{k}={_fmt_key(v)}" for k, v in c.items()
                 if k not in ("study", "signal", "controller", "record", "pga_g") and v is not None]
        return ":".join([self.study, *parts]) + (f" [{', '.join(extra)}]" if extra else "")


@dataclass
class CheckReport:
    """What :func:`check_results` found: per-run (and per-column) outcomes, and notes."""

    results_dir: Path
    baseline_dir: Path
    runs: list  # [RunOutcome], per study: the results' order, then the missing runs
    studies: list  # [(name, in results, in baseline)]
    notes: list = field(default_factory=list)
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL
    tol: dict = field(default_factory=dict)

    @property
    def passed(self):
        return sum(r.passed for r in self.runs)

    @property
    def failed(self):
        return len(self.runs) - self.passed

    @property
    def ok(self):
        return self.failed == 0

    def by_kind(self, kind):
        return [r for r in self.runs if r.kind == kind]

    def offenders(self, limit: int | None = MAX_OFFENDERS):
        """Failed runs, worst first (structural failures, then deviation / tolerance)."""
        order = sorted(((i, r) for i, r in enumerate(self.runs) if not r.passed),
                       key=lambda ir: (-ir[1].score, _RANK[ir[1].kind], ir[0]))
        out = [r for _, r in order]
        return out if limit is None else out[:limit]

    def closing_line(self):
        return f"{self.passed} passed, {self.failed} failed"


# ----------------------------------------------------------------------------------------------
# reading


@dataclass
class _Study:
    name: str
    folder: Path
    df: pd.DataFrame
    meta_fs: float | None
    _params: dict = field(default_factory=dict)

    def params(self, run_id):
        """The run's resolved parameters from runs/<run_id>.json, or None."""
        if run_id not in self._params:
            p = None
            f = self.folder / "runs" / f"{run_id}.json"
            try:
                rec = json.loads(f.read_text())
                p = rec.get("params") if isinstance(rec, dict) else None
            except (OSError, ValueError):
                p = None
            self._params[run_id] = p if isinstance(p, dict) else None
        return self._params[run_id]


def _discover(path: Path, what: str):
    """("study", {name: folder}) or ("root", {name: folder}); raises CheckInputError."""
    path = Path(path)
    if not path.exists():
        raise CheckInputError(path, f"{what} folder not found")
    if not path.is_dir():
        raise CheckInputError(path, f"{what}: expected a folder (a study folder or a results root)")
    if (path / INDICATORS_FILE).exists():
        return "study", {path.resolve().name: path}
    subs = {p.name: p for p in sorted(path.iterdir()) if p.is_dir() and (p / INDICATORS_FILE).exists()}
    if not subs:
        raise CheckInputError(path, f"{what}: no indicators.parquet here or in its sub-folders")
    return "root", subs


def _read_study(name: str, folder: Path) -> _Study:
    import pyarrow.parquet as pq

    f = folder / INDICATORS_FILE
    try:
        table = pq.read_table(f)
    except Exception as exc:  # noqa: BLE001 - any reader failure is bad input
        raise CheckInputError(f, f"unreadable Parquet file ({type(exc).__name__}: {exc})") from None
    df = table.to_pandas()
    lacking = [c for c in ("run_id", "status") if c not in df.columns]
    if lacking:
        raise CheckInputError(f, f"not an rths indicator table: no column {', '.join(lacking)}")
    ids = df["run_id"].astype(str)
    dup = ids[ids.duplicated()]
    if len(dup):
        raise CheckInputError(f, f"run_id {dup.iloc[0]} appears more than once")
    meta_fs = None
    meta = table.schema.metadata or {}
    try:
        cfg = json.loads(meta.get(b"rths.config", b"{}"))
        if isinstance(cfg, dict) and cfg.get("sample_rate_hz") is not None:
            meta_fs = float(cfg["sample_rate_hz"])
    except (ValueError, TypeError):
        meta_fs = None
    return _Study(name, folder, df, meta_fs)


def _is_missing(v):
    if v is None:
        return True
    try:
        import pandas as pd

        r = pd.isna(v)
        return bool(r) if isinstance(r, (bool,)) or getattr(r, "shape", None) == () else False
    except (TypeError, ValueError):
        return False


def _key_value(v):
    """A hashable, type-insensitive form of an identifying cell (1 == 1.0; NaN == None)."""
    import numpy as np

    if _is_missing(v):
        return None
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, float, np.integer, np.floating)):
        return float(f"{float(v):.12g}")
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v, sort_keys=True, default=str)
    return str(v)


def _fmt_key(v):
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _float(v):
    try:
        return math.nan if _is_missing(v) else float(v)
    except (TypeError, ValueError):
        return math.nan


def _flatten(d, prefix=""):
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and v:
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _param_diff(base: dict, res: dict):
    """The parameters that both sides give, with different values. A key on one side only is
    not a difference: run files of other rths versions store other sets of defaults."""
    b, r = _flatten(base), _flatten(res)

    def enc(v):
        return json.dumps(v, sort_keys=True, allow_nan=True)

    out = []
    for k in sorted(set(b) & set(r)):
        if enc(b[k]) != enc(r[k]):
            out.append(f"{k}: {enc(b[k])} -> {enc(r[k])}")
    return out


# ----------------------------------------------------------------------------------------------
# comparing


def parse_tol(items) -> dict:
    """``["j2_nrms_pct=1e-4", "j4*=1e-3,1e-6"]`` -> {pattern: (rtol, atol or None)}; ValueError."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--tol {item}: expected COLUMN=RTOL[,ATOL]")
        col, vals = (s.strip() for s in item.split("=", 1))
        parts = [s.strip() for s in vals.split(",")]
        if not col or len(parts) not in (1, 2):
            raise ValueError(f"--tol {item}: expected COLUMN=RTOL[,ATOL]")
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            raise ValueError(f"--tol {item}: expected numbers, found {vals!r}") from None
        if any(not (x >= 0) or math.isinf(x) for x in nums):
            raise ValueError(f"--tol {item}: tolerances must be finite and >= 0")
        out[col] = (nums[0], nums[1] if len(nums) == 2 else None)
    return out


def column_tolerance(column, sample_rate_hz, rtol=None, atol=None, tol=None):
    """(rtol, atol) of ``column`` for a run at ``sample_rate_hz``."""
    if column == J1_COLUMN:
        r, a = 0.0, J1_SAMPLES * 1000.0 / sample_rate_hz
    else:
        r = DEFAULT_RTOL if rtol is None else float(rtol)
        a = DEFAULT_ATOL if atol is None else float(atol)
    for pattern, (pr, pa) in (tol or {}).items():
        if fnmatch.fnmatchcase(column, pattern):
            r, a = pr, (a if pa is None else pa)
    return r, a


def compare_values(column, baseline, result, rtol, atol) -> ColumnOutcome:
    b, v = _float(baseline), _float(result)
    nb, nv = math.isnan(b), math.isnan(v)
    if nb and nv:
        return ColumnOutcome(column, b, v, rtol, atol, 0.0, 0.0, "ok")
    if nb != nv:
        return ColumnOutcome(column, b, v, rtol, atol, math.inf, math.inf, NAN)
    dev = 0.0 if b == v else abs(v - b)  # inf == inf is no deviation
    if math.isnan(dev):
        dev = math.inf
    bound = atol + rtol * (abs(b) if math.isfinite(b) else 0.0)
    ratio = dev / bound if bound > 0 else (0.0 if dev == 0 else math.inf)
    return ColumnOutcome(column, b, v, rtol, atol, dev, ratio, "ok" if ratio <= 1 + SLACK else TOLERANCE)


def _sample_rate(rid, res: _Study | None, bid, base: _Study | None):
    for study, run_id in ((res, rid), (base, bid)):
        if study is not None and run_id is not None:
            p = study.params(run_id)
            if p and p.get("sample_rate_hz"):
                try:
                    return float(p["sample_rate_hz"])
                except (TypeError, ValueError):
                    pass
    for study in (res, base):
        if study is not None and study.meta_fs:
            return study.meta_fs
    return DEFAULT_SAMPLE_RATE_HZ


def _pair_studies(r_mode, r_map, b_mode, b_map):
    if r_mode == "study" and b_mode == "study":
        (rn, rf), = r_map.items()
        (_, bf), = b_map.items()
        return [(rn, rf, bf)]
    if r_mode == "study":
        (rn, rf), = r_map.items()
        return [(rn, rf, b_map.get(rn))]
    if b_mode == "study":
        (bn, bf), = b_map.items()
        return [(bn, r_map.get(bn), bf)]
    names = list(r_map) + [n for n in b_map if n not in r_map]
    return [(n, r_map.get(n), b_map.get(n)) for n in names]


def _compare_study(name, res: _Study | None, base: _Study | None, rtol, atol, tol, notes):
    rdf = res.df if res is not None else None
    bdf = base.df if base is not None else None
    cols_r = list(rdf.columns) if rdf is not None else []
    cols_b = list(bdf.columns) if bdf is not None else []
    all_cols = cols_r + [c for c in cols_b if c not in cols_r]
    indicators = [c for c in all_cols if INDICATOR_PATTERN.match(c)]
    ident = [c for c in all_cols if c not in NON_IDENTIFYING and c not in indicators]
    r_rows = rdf.to_dict("records") if rdf is not None else []
    b_rows = bdf.to_dict("records") if bdf is not None else []
    for rows in (r_rows, b_rows):
        for row in rows:
            row["run_id"] = str(row["run_id"])

    def case(row):
        return {c: _key_value(row.get(c)) for c in ident}

    def key(row):
        return tuple(_key_value(row.get(c)) for c in ident)

    def status(row):
        s = row.get("status")
        return None if _is_missing(s) else str(s)

    def compare(r, b, kind_if_ok=PASS):
        fs = _sample_rate(r["run_id"], res, b["run_id"], base)
        out = RunOutcome(name, PASS, r["run_id"], b["run_id"], case(r), status(r), status(b), fs)
        for c in indicators:
            rt, at = column_tolerance(c, fs, rtol, atol, tol)
            out.columns.append(compare_values(c, b.get(c), r.get(c), rt, at))
        failed = out.failed_columns
        if out.status != out.baseline_status:
            out.kind = STATUS
            msg = r.get("message")
            if not _is_missing(msg) and str(msg):
                out.details.append(f"result: {msg}")
            msg = b.get("message")
            if not _is_missing(msg) and str(msg):
                out.details.append(f"baseline: {msg}")
        elif any(c.outcome == NAN for c in failed):
            out.kind = NAN
        elif failed:
            out.kind = TOLERANCE
        else:
            out.kind = kind_if_ok
        return out

    def matched(r, b):
        o = compare(r, b)
        pr, pb = res.params(r["run_id"]), base.params(b["run_id"])
        diff = _param_diff(pb, pr) if pr is not None and pb is not None else []
        if r["run_id"] != b["run_id"]:
            o.details.append(f"was {b['run_id']} in the baseline")
        if diff:
            text = "; ".join(diff[:6]) + (f"; ... ({len(diff) - 6} more)" if len(diff) > 6 else "")
            if o.kind == PASS:
                notes.append(f"{name}: run {r['run_id']} has the same indicators from other parameters ({text})")
            else:
                o.kind = CHANGED
                o.details.append(text)
        return o

    b_by_id = {row["run_id"]: row for row in b_rows}
    r_ids = {row["run_id"] for row in r_rows}
    outcomes, r_left = [], []
    for r in r_rows:
        b = b_by_id.get(r["run_id"])
        if b is None:
            r_left.append(r)
            continue
        if key(r) != key(b):
            diff = [f"{c}: {_fmt_key(case(b)[c])} -> {_fmt_key(case(r)[c])}" for c in ident if case(b)[c] != case(r)[c]]
            notes.append(f"{name}: run {r['run_id']} has other identifying columns in the baseline ({'; '.join(diff)})")
        outcomes.append(matched(r, b))
    b_left = [b for b in b_rows if b["run_id"] not in r_ids]
    pool: dict[tuple[Any, ...], list[dict[str, Any]]] = {}
    for b in b_left:
        pool.setdefault(key(b), []).append(b)
    paired = set()
    for r in r_left:
        cands = pool.get(key(r))
        if not cands:
            outcomes.append(RunOutcome(name, NEW, r["run_id"], None, case(r), status(r), None,
                                       _sample_rate(r["run_id"], res, None, None),
                                       details=["not in the baseline (no run of this case)"]))
            continue
        b = cands.pop(0)
        paired.add(b["run_id"])
        outcomes.append(matched(r, b))
    for b in b_left:
        if b["run_id"] in paired:
            continue
        outcomes.append(RunOutcome(name, MISSING, None, b["run_id"], case(b), None, status(b),
                                   _sample_rate(None, None, b["run_id"], base),
                                   details=["in the baseline, not in the results"]))
    if base is not None:
        bad = [b for b in b_rows if status(b) != RunStatus.OK]
        if bad:
            notes.append(f"{name}: the baseline holds {len(bad)} run{'s' if len(bad) != 1 else ''} that "
                         f"{'are' if len(bad) != 1 else 'is'} not ok: "
                         + ", ".join(f"{b['run_id']} ({status(b)})" for b in bad[:5])
                         + (" ..." if len(bad) > 5 else ""))
    return outcomes, indicators


def check_results(results_dir, baseline_dir, rtol=None, atol=None, tol=None) -> CheckReport:
    """Compare the results under ``results_dir`` with the baseline under ``baseline_dir``.

    ``rtol``/``atol`` replace :data:`DEFAULT_RTOL`/:data:`DEFAULT_ATOL` for every indicator but
    J1; ``tol`` maps a column pattern to ``(rtol, atol or None)`` (see :func:`parse_tol`).
    Raises :class:`CheckInputError` on bad input. See the module docstring for the rules.
    """
    results_dir, baseline_dir = Path(results_dir), Path(baseline_dir)
    tol = dict(tol or {})
    for name, v in (("rtol", rtol), ("atol", atol)):
        if v is not None and not (float(v) >= 0 and math.isfinite(float(v))):
            raise ValueError(f"{name} must be finite and >= 0, found {v}")
    r_mode, r_map = _discover(results_dir, "results")
    b_mode, b_map = _discover(baseline_dir, "baseline")
    report = CheckReport(results_dir, baseline_dir, [], [], rtol=DEFAULT_RTOL if rtol is None else rtol,
                         atol=DEFAULT_ATOL if atol is None else atol, tol=tol)
    seen_cols = set()
    for name, rf, bf in _pair_studies(r_mode, r_map, b_mode, b_map):
        res = _read_study(name, rf) if rf is not None else None
        base = _read_study(name, bf) if bf is not None else None
        report.studies.append((name, res is not None, base is not None))
        if res is None:
            report.notes.append(f"study {name}: in the baseline only (all its runs missing)")
        elif base is None:
            report.notes.append(f"study {name}: in the results only (all its runs new)")
        outcomes, cols = _compare_study(name, res, base, rtol, atol, tol, report.notes)
        report.runs += outcomes
        seen_cols |= set(cols)
    for pattern in tol:
        if not any(fnmatch.fnmatchcase(c, pattern) for c in seen_cols):
            raise CheckInputError(results_dir, f"--tol {pattern}: matches no indicator column "
                                               f"(has {', '.join(sorted(seen_cols)) or 'none'})")
    return report
