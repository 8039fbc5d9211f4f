"""Reading a lab's measured files: formats, column mapping, units and the sample rate.

Formats (by extension):

* text (``.csv``, ``.txt``, ``.dat``, ``.tsv``, ``.asc``, ``.lvm``): a header block (any lines
  before the column names: ``# Date: ...``, ``Sample rate: 2048 Hz``), a line of column names,
  optionally a line of units (``s, mm, kN``), then one sample per line. The delimiter (comma,
  tab, semicolon or white space) and a decimal comma are detected from the data lines. Lines
  starting with ``#``, ``%`` or ``//`` are comments. Without a names line the columns are
  named ``1``, ``2``, ...; an empty cell (or ``nan``, ``NA``, ``N/A``) is a missing value.
* MATLAB ``.mat`` (v4-v7.2, :func:`scipy.io.loadmat`): every numeric vector is a column named
  after its variable; a matrix of k columns gives ``NAME(1)`` .. ``NAME(k)``; a struct's fields
  give ``STRUCT.FIELD``; a scalar ``fs`` / ``Fs`` / ``sample_rate_hz`` / ``dt`` gives the rate,
  a string ``units`` the displacement unit. v7.3 (HDF5) files are refused with a clear message.
* Parquet (``.parquet``, ``.pq``): every numeric column (nulls are missing values); rths's own
  history files (``t_s``, ``d_m``, ``dm_m``, ...) are read as they are.

Roles (``columns:``): ``time``, ``desired``, ``command``, ``measured``, ``force``,
``ns_floor<l>``, ``ref_floor<l>``. A role maps to a column name (matched as written, or without
its unit decoration, case-insensitively) or to a 1-based column number. A role that is not
mapped is detected from the column names where exactly one column matches its synonyms
(:data:`SYNONYMS`); two candidates are an error that asks for the mapping.

Units: displacements in m or mm, forces in N or kN, time in s or ms. ``auto`` reads them from a
units line, from the column name (``disp [mm]``, ``disp (mm)``, ``disp_mm``, ``disp in mm``)
or from a header line ``Units: mm``; a displacement column whose unit cannot be read is an
error (a factor of 1000 is not guessed). Time without a unit is taken as seconds.

Sample rate: from ``sample_rate_hz`` (config or flag), a header line, a scalar in a MAT file,
or the time column; sources that disagree by more than 0.1 % are an error. A time column
must increase; samples more than a quarter sample off the uniform grid (jitter, dropped
samples) are refused, or, with ``nonuniform: resample``, interpolated linearly onto it.

Missing values: columns that start or end at different samples have unequal lengths (refused,
or ``lengths: trim`` to the common span); gaps inside are refused, or with ``gaps: interpolate``
filled linearly when no longer than ``max_gap_samples``. Every problem raises
:class:`rths.errors.InputFileError` naming the file and, in text files, the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, field_validator

from ..errors import InputFileError
from ..model_base import STRICT_MODEL
from .formats import (
    _FLOOR,
    FORCE_UNITS,
    LENGTH_UNITS,
    ROLE_PATTERN,
    SYNONYMS,
    TIME_UNITS,
    _unit_token,
    normalise,
    split_unit,
)
from .tables import RawTable, file_digest, read_table, text_column


class DataSpec(BaseModel):
    """How to read a measured file (the ``data:`` section of a config, or command-line flags)."""

    model_config = STRICT_MODEL

    columns: dict[str, str | int] = Field(
        default_factory=dict, description="role -> column name (or 1-based number); unmapped roles are detected")
    units: Literal["auto", "m", "mm"] = Field("auto", description="displacement unit")
    force_units: Literal["auto", "N", "kN"] = "auto"
    time_units: Literal["auto", "s", "ms"] = "auto"
    sample_rate_hz: float | None = Field(None, gt=0, description="sample rate of the file [Hz]")
    resample_hz: float | None = Field(None, gt=0, description="resample every column to this rate [Hz]")
    gaps: Literal["refuse", "interpolate"] = "refuse"
    max_gap_samples: int = Field(10, ge=1, description="longest gap that `gaps: interpolate` fills")
    lengths: Literal["refuse", "trim"] = "refuse"
    nonuniform: Literal["refuse", "resample"] = "refuse"
    delimiter: Literal["auto", ",", ";", "tab", "space"] = "auto"
    decimal: Literal["auto", ".", ","] = "auto"

    @field_validator("columns")
    @classmethod
    def _roles(cls, v):
        for role, col in v.items():
            if not ROLE_PATTERN.match(role):
                raise ValueError(f"{role}: unknown role (expected time, desired, command, measured, force, "
                                 f"ns_floor<l> or ref_floor<l>)")
            if isinstance(col, bool) or (isinstance(col, int) and col < 1):
                raise ValueError(f"{role}: expected a column name or a 1-based column number, found {col!r}")
            if isinstance(col, str) and not col.strip():
                raise ValueError(f"{role}: expected a column name, found an empty string")
        return v


class MeasuredInput(DataSpec):
    """A measured file and how to read it (``identification: {data: {path: ..., ...}}``)."""

    path: str = Field(description="the file, relative to the config's folder")
    input_delay: Literal["none", "auto"] | int = Field(
        "none", description="identification: pure input delay in samples removed before the fits "
                            "(auto: estimated; none: absorbed by the models, as the paper's)")

    @field_validator("input_delay")
    @classmethod
    def _delay(cls, v):
        if isinstance(v, int) and not isinstance(v, bool) and v < 0:
            raise ValueError(f"expected none, auto or a number of samples >= 0, found {v}")
        return v


# ----------------------------------------------------------------------------------------------
# the mapped record


@dataclass
class MeasuredRecord:
    """A measured test on a uniform grid t_k = k / fs (from the file's first sample), SI units."""

    path: Path
    fs: float
    signals: dict  # role -> (N,) float64 [m, N]
    info: dict  # provenance: format, columns, units, sample rate and their sources, fixes applied
    digest: str = ""

    @property
    def n(self) -> int:
        return len(next(iter(self.signals.values())))

    @property
    def t(self) -> np.ndarray:
        return np.arange(self.n) / self.fs

    def floors(self, prefix: str) -> np.ndarray:
        """(N, n) of ``ns_floor<l>`` or ``ref_floor<l>`` columns, floors 1..n (empty if none)."""
        ls = sorted(int(r[len(prefix) + len("_floor"):]) for r in self.signals if r.startswith(prefix + "_floor"))
        if not ls:
            return np.zeros((self.n, 0))
        return np.column_stack([self.signals[f"{prefix}_floor{i}"] for i in ls])


def _find_column(table: RawTable, role: str, col, source_line):
    """Index of the column that ``col`` names; InputFileError naming the names line."""
    where = table.names_line
    listing = ", ".join(repr(n) for n in table.names[:30]) + (" ..." if len(table.names) > 30 else "")
    if isinstance(col, int):
        if not 1 <= col <= len(table.names):
            raise InputFileError(table.path, f"columns.{role}: column number {col} does not exist (the file has "
                                             f"{len(table.names)} columns: {listing})", where)
        return col - 1
    exact = [k for k, n in enumerate(table.names) if n == col]
    if len(exact) == 1:
        return exact[0]
    want = col.strip().lower()
    loose = [k for k, n in enumerate(table.names) if n.strip().lower() == want or split_unit(n)[0].lower() == want]
    if len(loose) == 1:
        return loose[0]
    if len(exact) > 1 or len(loose) > 1:
        raise InputFileError(table.path, f"columns.{role}: {len(exact) or len(loose)} columns are named {col!r}; "
                                         f"give its number instead", where)
    raise InputFileError(table.path, f"columns.{role}: no column {col!r} (the file has: {listing})", where)


def _detect_roles(table: RawTable, wanted, mapped):
    """{role: column index} for the wanted roles that are not mapped, by the names' synonyms."""
    out = {}
    taken = set(mapped.values())
    norm = [normalise(n) for n in table.names]
    for role in wanted:
        if role in mapped or role not in SYNONYMS:
            continue
        for tier in SYNONYMS[role]:
            hits = [k for k, n in enumerate(norm) if n in tier and k not in taken]
            if len(hits) > 1:
                names = ", ".join(repr(table.names[k]) for k in hits)
                raise InputFileError(table.path, f"columns.{role}: several columns could be the {role} one "
                                                 f"({names}); name it (columns.{role}, --column {role}=NAME)",
                                     table.names_line)
            if hits:
                out[role] = hits[0]
                taken.add(hits[0])
                break
    if "floors" in wanted:  # ns_floor<l> / ref_floor<l> by pattern
        for k, n in enumerate(norm):
            m = _FLOOR.match(n)
            if m and k not in taken:
                role = f"{m.group(1)}_floor{int(m.group(2))}"
                if role not in mapped and role not in out:
                    out[role] = k
                    taken.add(k)
    return out


def _unit_for(table: RawTable, k: int, role: str, spec: DataSpec):
    """(SI factor, unit, how it was found) of column ``k`` in ``role``."""
    kind = "time" if role == "time" else "force" if role == "force" else "length"
    found = []
    if table.unit_row is not None and table.unit_row[k][0] != "none":
        found.append((table.unit_row[k], f"the units line {table.names_line + 1 if table.names_line else ''}".strip()))
    _, tok = split_unit(table.names[k])
    if tok is not None:
        u = _unit_token(tok)
        if u is not None and u[0] != "none":
            found.append((u, f"the column name {table.names[k]!r}"))
    detected = None
    for u, how in found:
        if u[0] == "other":
            raise InputFileError(table.path, f"column {table.names[k]!r}: unit {u[1]!r} is not supported "
                                             f"(expected {_expected(kind)})", table.names_line)
        if u[0] != kind:
            raise InputFileError(table.path, f"column {table.names[k]!r} ({role}): {how} gives {u[1]}, "
                                             f"expected a {kind} unit ({_expected(kind)})", table.names_line)
        if detected is not None and detected[0] != u[1]:
            raise InputFileError(table.path, f"column {table.names[k]!r}: {detected[1]} gives {detected[0]}, "
                                             f"{how} gives {u[1]}", table.names_line)
        detected = (u[1], how)
    if detected is None and kind == "length" and table.meta_units is not None:
        detected = (table.meta_units[0], f"line {table.meta_units[1]}" if table.meta_units[1] else "the file's units")
    given = {"length": spec.units, "force": spec.force_units, "time": spec.time_units}[kind]
    table_of = {"length": LENGTH_UNITS, "force": FORCE_UNITS, "time": TIME_UNITS}[kind]
    if given != "auto":
        if detected is not None and detected[0] != given:
            raise InputFileError(table.path, f"column {table.names[k]!r}: {_units_key(kind)} {given} was given, "
                                             f"but {detected[1]} says {detected[0]}", table.names_line)
        return table_of[given], given, "given"
    if detected is not None:
        return table_of[detected[0]], detected[0], f"from {detected[1]}"
    if kind == "time":
        return 1.0, "s", "assumed (no unit in the column name)"
    raise InputFileError(table.path, f"column {table.names[k]!r} ({role}): no unit found (no units line, "
                                     f"no unit in the name, no 'Units:' header line); give "
                                     f"{_units_key(kind)}: {' or '.join(table_of)} "
                                     f"(--{_units_key(kind).replace('_', '-')})", table.names_line)


def _expected(kind):
    return {"length": "m or mm", "force": "N or kN", "time": "s or ms"}[kind]


def _units_key(kind):
    return {"length": "units", "force": "force_units", "time": "time_units"}[kind]


def read_measured(path, spec: DataSpec = DataSpec(), need=("desired", "measured"), optional=()) -> MeasuredRecord:
    """Read ``path`` and map its columns to roles (SI units, uniform grid).

    ``need``: roles that must be present (mapped or detected); ``optional``: roles taken when
    mapped or detected (``"floors"`` stands for every ``ns_floor<l>`` / ``ref_floor<l>``).
    Mapped roles outside both are read as well.
    """
    path = Path(path)
    table = read_table(path, spec.delimiter, spec.decimal)
    mapped = {}
    for role, col in spec.columns.items():
        mapped[role] = _find_column(table, role, col, None)
    dup = {k for k in mapped.values() if list(mapped.values()).count(k) > 1}
    if dup:
        same = [r for r, k in mapped.items() if k in dup]
        raise InputFileError(path, f"columns: {', '.join(same)} name the same column {table.names[next(iter(dup))]!r}",
                             table.names_line)
    roles = dict(mapped)
    roles.update(_detect_roles(table, [r for r in (*need, "time", *optional) if r not in mapped], mapped))
    missing = [r for r in need if r not in roles]
    if missing:
        listing = ", ".join(repr(n) for n in table.names[:30])
        raise InputFileError(path, f"no {' or '.join(missing)} column (the file has: {listing}); map it with "
                                   + " ".join(f"columns.{r} (--column {r}=NAME)" for r in missing), table.names_line)
    info: dict[str, Any] = {"file": str(path), "format": table.kind, "columns": {}, "units": {}}
    values = {}
    for role, k in roles.items():
        name = table.names[k]
        if table.kind == "text":
            raw = text_column(table, k)
        else:
            raw = table.columns[k]
            if raw is None:
                raise InputFileError(path, f"column {name!r} ({role}): expected numbers, found a non-numeric column")
            if ("inf", k) in table.problems:
                raise InputFileError(path, f"column {name!r}: expected finite numbers, found inf at "
                                           f"{table.where(table.problems[('inf', k)])}")
        factor, unit, how = _unit_for(table, k, role, spec)
        values[role] = raw * factor if factor != 1.0 else raw.copy()
        info["columns"][role] = name
        info["units"][role] = f"{unit} ({how})"
    values, span_info = _fix_missing(table, roles, values, spec)
    offset = span_info.pop("_offset")
    info.update(span_info)
    fs, t_info = _sample_rate(table, roles, values, spec, offset)
    info.update(t_info)
    values.pop("time", None)
    if spec.resample_hz is not None and abs(spec.resample_hz / fs - 1) > 1e-12:
        values = {r: _resample(v, fs, spec.resample_hz, path) for r, v in values.items()}
        info["resampled_from_hz"] = fs
        fs = float(spec.resample_hz)
    n = len(next(iter(values.values())))
    if n < 2:
        raise InputFileError(path, f"expected at least 2 samples, found {n}")
    info["sample_rate_hz"] = fs
    info["samples"] = n
    return MeasuredRecord(path, float(fs), {r: np.ascontiguousarray(v) for r, v in values.items()}, info,
                          file_digest(path))


def _fix_missing(table: RawTable, roles, values, spec: DataSpec):
    """Unequal lengths and gaps: refuse, trim, or interpolate (see the module docstring)."""
    info: dict[str, Any] = {}
    spans = {}
    n = table.n_rows
    for role, v in values.items():
        ok = np.isfinite(v)
        if not ok.any():
            raise InputFileError(table.path, f"column {table.names[roles[role]]!r} ({role}): no values")
        idx = np.flatnonzero(ok)
        spans[role] = (int(idx[0]), int(idx[-1]))
    lo = max(s[0] for s in spans.values())
    hi = min(s[1] for s in spans.values())
    if len(set(spans.values())) > 1:
        if spec.lengths != "trim" or hi - lo < 1:
            (r_short, s_short), (r_long, s_long) = min(spans.items(), key=lambda kv: kv[1][1] - kv[1][0]), \
                max(spans.items(), key=lambda kv: kv[1][1] - kv[1][0])
            if s_short[1] < s_long[1]:
                where, what = s_short[1] + 1, f"ends at {table.where(s_short[1])}"
            else:
                where, what = s_short[0], f"starts at {table.where(s_short[0])}"
            line = table.line_of(min(where, n - 1))
            raise InputFileError(
                table.path,
                f"unequal lengths: column {table.names[roles[r_short]]!r} ({r_short}) {what} "
                f"({s_short[1] - s_short[0] + 1} samples), column {table.names[roles[r_long]]!r} ({r_long}) has "
                f"{s_long[1] - s_long[0] + 1}; set lengths: trim (--set data.lengths=trim) to use the common part",
                line)
        info["trimmed"] = {"first": table.where(lo), "last": table.where(hi), "dropped": n - (hi - lo + 1)}
    elif lo > 0 or hi < n - 1:
        info["dropped_empty_rows"] = n - (hi - lo + 1)
    values = {r: v[lo:hi + 1] for r, v in values.items()}
    filled = {}
    for role, v in values.items():
        bad = ~np.isfinite(v)
        if not bad.any():
            continue
        starts = np.flatnonzero(bad & ~np.r_[False, bad[:-1]])
        ends = np.flatnonzero(bad & ~np.r_[bad[1:], False])
        lengths = ends - starts + 1
        worst = int(np.argmax(lengths))
        name = table.names[roles[role]]
        if spec.gaps != "interpolate" or lengths[worst] > spec.max_gap_samples:
            first = int(starts[0]) if spec.gaps != "interpolate" else int(starts[worst])
            L = int(lengths[0]) if spec.gaps != "interpolate" else int(lengths[worst])
            hint = ("set gaps: interpolate (--set data.gaps=interpolate) to fill gaps of up to "
                    f"max_gap_samples ({spec.max_gap_samples}) linearly" if spec.gaps != "interpolate"
                    else f"longer than max_gap_samples ({spec.max_gap_samples})")
            raise InputFileError(table.path, f"column {name!r} ({role}): {len(starts)} gap"
                                             f"{'s' if len(starts) != 1 else ''} of missing values; this one "
                                             f"{L} sample{'s' if L != 1 else ''} long; {hint}",
                                 table.line_of(lo + first))
        k = np.arange(len(v))
        v = v.copy()
        v[bad] = np.interp(k[bad], k[~bad], v[~bad])
        values[role] = v
        filled[role] = int(bad.sum())
    if filled:
        info["gaps_filled"] = filled
    info["_offset"] = lo
    return values, info


def _sample_rate(table: RawTable, roles, values, spec: DataSpec, offset: int = 0):
    """fs [Hz] from the spec, the header and the time column (they must agree); the record is
    put on the uniform grid (or refused)."""
    info: dict[str, Any] = {}
    path = table.path
    sources = []
    if spec.sample_rate_hz is not None:
        sources.append((float(spec.sample_rate_hz), "sample_rate_hz (given)", None))
    if table.meta_fs is not None:
        sources.append((table.meta_fs[0], table.meta_fs[2], table.meta_fs[1]))
    for fs, what, line in sources[1:]:
        if abs(fs / sources[0][0] - 1) > 1e-3:
            raise InputFileError(path, f"sample rate: {what} says {fs:g} Hz, {sources[0][1]} {sources[0][0]:g} Hz",
                                 line)
    t = values.get("time")
    if t is None:
        if not sources:
            raise InputFileError(path, "no sample rate: the file has no time column and no sample-rate header "
                                       "line; give sample_rate_hz (--sample-rate HZ) or map columns.time")
        info["sample_rate_from"] = sources[0][1]
        return sources[0][0], info
    n = len(t)
    dt = np.diff(t)
    bad = np.flatnonzero(~(dt > 0))
    if len(bad):
        i = int(bad[0]) + 1
        raise InputFileError(path, f"column {table.names[roles['time']]!r} (time): time must increase, found "
                                   f"{t[i]:.9g} s after {t[i - 1]:.9g} s", table.line_of(offset + i))
    span = t[-1] - t[0]
    fs_span = (n - 1) / span  # robust to rounded time stamps
    fs_med = 1.0 / float(np.median(dt))  # robust to dropped samples
    given = sources[0] if sources else None
    fs = given[0] if given else fs_span
    k = np.arange(n)
    resid = t - (t[0] + k / fs)  # the uniform grid through the first sample
    uniform = bool(np.max(np.abs(resid)) <= 0.25 / fs)
    if given and not uniform and abs(fs_med / fs - 1) > 1e-2:
        what, line = given[1], given[2]
        raise InputFileError(path, f"sample rate: {what} says {fs:g} Hz, but the time column steps "
                                   f"{1e3 / fs_med:.6g} ms ({fs_med:.6g} Hz)", line)
    info["sample_rate_from"] = f"{given[1]}, agrees with the time column" if given else "the time column"
    if not uniform:
        i = int(np.argmax(np.abs(dt * fs - 1.0))) + 1  # the step furthest from one sample
        if spec.nonuniform != "resample":
            steps = 1e3 * dt
            raise InputFileError(path, f"column {table.names[roles['time']]!r} (time): non-uniform sampling: "
                                       f"{t[i]:.9g} s comes {dt[i - 1] * fs:.3g} samples after {t[i - 1]:.9g} s "
                                       f"(steps {steps.min():.6g}-{steps.max():.6g} ms, {fs:.6g} Hz); set "
                                       f"nonuniform: resample (--set data.nonuniform=resample) to interpolate "
                                       f"linearly onto the grid", table.line_of(offset + i))
        if not given:
            fs = fs_med
            info["sample_rate_from"] = "the time column's median step"
        n_new = int(math.floor(span * fs + 1e-9)) + 1
        grid = t[0] + np.arange(n_new) / fs
        for r in list(values):
            if r != "time":
                values[r] = np.interp(grid, t, values[r])
        values["time"] = grid
        info["resampled_nonuniform"] = f"{n} samples onto {n_new} at {fs:.6g} Hz (linear)"
    info["t0_s"] = float(t[0])
    return float(fs), info


def _resample(v, fs, target, path):
    from fractions import Fraction

    from scipy.signal import resample_poly

    ratio = Fraction(target / fs).limit_denominator(10000)
    if ratio == 0 or abs(float(ratio) * fs / target - 1) > 1e-9:
        raise InputFileError(path, f"resample_hz: {target:g} / {fs:g} Hz is not a ratio of integers below 10000")
    return resample_poly(v, ratio.numerator, ratio.denominator, padtype="line")
