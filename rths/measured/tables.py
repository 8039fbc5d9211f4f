"""Raw tables of measured files: text with a header block, MAT v5 and Parquet, every column a
name, values and the line it came from (see :mod:`rths.measured.files` for the formats)."""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputFileError
from .formats import (
    _COMMENT,
    _INF,
    _NAN_TOKENS,
    _NUMBER,
    FORMATS,
    MAT_EXTENSIONS,
    PARQUET_EXTENSIONS,
    TEXT_EXTENSIONS,
    _unit_token,
)

# ----------------------------------------------------------------------------------------------
# raw tables


@dataclass
class RawTable:
    """A file's columns before mapping: names, units found, header metadata."""

    path: Path
    kind: str  # "text", "mat" or "parquet"
    names: list
    columns: list  # per column: (values float64 with NaN for missing, or None when not numeric)
    lines: np.ndarray | None = None  # text: the line number of every row
    names_line: int | None = None
    unit_row: list | None = None  # units line of a text file, one entry per column
    header: list = field(default_factory=list)  # [(line, text)] of the header block
    meta_fs: tuple | None = None  # (fs [Hz], line or None, what said it)
    meta_units: tuple | None = None  # (displacement unit, line or None)
    problems: dict = field(default_factory=dict)  # column index -> (line, message): first bad cell
    n_rows: int = 0
    # a text table's cells, split, and its decimal mark: converted per column on demand (text_column)
    _rows: list[list[str]] = field(default_factory=list, init=False, repr=False, compare=False)
    _dec: str = field(default=".", init=False, repr=False, compare=False)

    def where(self, row: int) -> str:
        """How a message names sample ``row``: text files give the line, others the row."""
        if self.lines is not None:
            return f"line {int(self.lines[row])}"
        return f"{'sample' if self.kind == 'mat' else 'row'} {row + 1}"

    def line_of(self, row: int) -> int | None:
        return int(self.lines[row]) if self.lines is not None and 0 <= row < len(self.lines) else None


def file_digest(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


def read_table(path, delimiter: str = "auto", decimal: str = "auto") -> RawTable:
    """The columns of a measured file (any supported format); raises InputFileError."""
    path = Path(path)
    if not path.exists():
        raise InputFileError(path, f"file not found (expected {FORMATS})")
    if not path.is_file():
        raise InputFileError(path, f"not a file (expected {FORMATS})")
    ext = path.suffix.lower()
    if ext in MAT_EXTENSIONS:
        return _read_mat(path)
    if ext in PARQUET_EXTENSIONS:
        return _read_parquet(path)
    if ext in TEXT_EXTENSIONS or ext == "":
        return _read_text(path, delimiter, decimal)
    raise InputFileError(path, f"unknown file type {ext!r} (expected {FORMATS})")


# ---- text --------------------------------------------------------------------------------------

_DELIMS = {",": ",", ";": ";", "tab": "\t", "space": None}


def _split(line: str, delim):
    if delim is None:
        return line.split()
    if '"' in line:
        import csv

        try:
            return next(csv.reader([line], delimiter=delim))
        except (csv.Error, StopIteration):
            return line.split(delim)
    return line.split(delim)


def _token_kind(tok: str, dec: str) -> str:
    """'num', 'nan', 'inf' or 'text' for one cell."""
    t = tok.strip().strip('"').strip()
    if dec == ",":
        t = t.replace(",", ".")
    if _NUMBER.match(t):
        return "num"
    if t.lower() in _NAN_TOKENS:
        return "nan"
    if _INF.match(t):
        return "inf"
    return "text"


def _row_kind(fields, dec):
    kinds = [_token_kind(f, dec) for f in fields]
    n_num = sum(k == "num" for k in kinds)
    if n_num == 0:
        return "text"
    return "num" if all(k in ("num", "nan") for k in kinds) and n_num >= 1 else "mixed"


def _is_metadata(s: str) -> bool:
    s = s.lstrip("#%/ ").strip()
    return bool(_SR_KEYS.match(s) or _DT_KEYS.match(s) or _UNIT_LINE.match(s)) or ":" in s.split()[0]


def _is_comment(s: str) -> bool:
    return s.startswith(_COMMENT)


def _first_data(lines, delim, dec, start=0):
    """(index of the first confirmed numeric row, its field count) or None."""
    cand = None
    for i in range(start, len(lines)):
        s = lines[i].strip()
        if not s or _is_comment(s):
            continue
        fields = _split(s, delim)
        if cand is not None:
            kind = _row_kind(fields, dec)
            if len(fields) <= cand[1] and kind in ("num", "mixed"):
                return cand  # confirmed by the next row
            cand = None
        if len(fields) >= 2 and _row_kind(fields, dec) == "num":
            cand = (i, len(fields))
    return cand  # the last line of the file (one data row) or None


def _detect_format(lines, delimiter, decimal):
    """(delimiter, decimal) for the file: the candidates that make the data lines numeric."""
    delims = [_DELIMS[delimiter]] if delimiter != "auto" else [",", "\t", ";", None]
    decs = [decimal] if decimal != "auto" else [".", ","]
    best, best_score = None, -1
    for dec in decs:
        for d in delims:
            if d == "," and dec == ",":
                continue
            found = _first_data(lines, d, dec)
            if found is None:
                continue
            i0, nf = found
            # how many of the next 50 non-comment lines are numeric rows with this field count
            score, seen = 0, 0
            for s in lines[i0:]:
                s = s.strip()
                if not s or _is_comment(s):
                    continue
                fields = _split(s, d)
                score += len(fields) == nf and _row_kind(fields, dec) == "num"
                seen += 1
                if seen >= 50:
                    break
            score = 100 * score + nf  # more numeric rows first, then more columns
            if score > best_score:
                best, best_score = (d, dec), score
        if best is not None:
            break  # a decimal point reading works: never reinterpret it as a decimal comma
    return best


def _decode(path: Path) -> str:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputFileError(path, f"cannot read the file ({exc.strerror or exc})") from None
    if b"\x00" in raw:
        raise InputFileError(path, f"not a text file (it holds NUL bytes); expected {FORMATS}")
    for enc in ("utf-8-sig", "cp1252", "latin-1"):
        try:
            return raw.decode(enc)
        except UnicodeDecodeError:
            continue
    return raw.decode("latin-1", errors="replace")  # pragma: no cover - latin-1 decodes any byte


def _read_text(path: Path, delimiter, decimal) -> RawTable:
    text = _decode(path)
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    fmt = _detect_format(lines, delimiter, decimal)
    if fmt is None:
        how = "" if delimiter == "auto" else f" separated by {delimiter!r}"
        raise InputFileError(path, f"no data lines found (expected lines of at least 2 numbers{how}, "
                                   f"after an optional header block and a line of column names)")
    delim, dec = fmt
    i0, nf = _first_data(lines, delim, dec)
    # walk back over rows of the data's width that hold some numbers (data with a bad cell),
    # then an optional units line, then the names line; everything above is the header block
    start = i0
    j = i0 - 1
    names, names_idx, unit_row = None, None, None
    text_rows: list[tuple[int, list[str]]] = []
    while j >= 0:
        s = lines[j].strip()
        if not s or _is_comment(s):
            j -= 1
            continue
        fields = _split(s, delim)
        if len(fields) != nf or _is_metadata(s):
            break
        kind = _row_kind(fields, dec)
        if kind == "mixed" and not text_rows:
            start = j
            j -= 1
            continue
        if kind == "text" and len(text_rows) < 2:
            text_rows.append((j, fields))
            j -= 1
            continue
        break
    if text_rows:
        def clean(f):
            return f.strip().strip('"').strip()

        if len(text_rows) == 2 and all(_unit_token(clean(f)) is not None for f in text_rows[0][1]):
            unit_row = [_unit_token(clean(f)) for f in text_rows[0][1]]
            names_idx, names = text_rows[1][0], [clean(f) for f in text_rows[1][1]]
        else:
            names_idx, names = text_rows[0][0], [clean(f) for f in text_rows[0][1]]
    header_end = names_idx if names_idx is not None else start
    header = [(i + 1, lines[i]) for i in range(header_end) if lines[i].strip()]
    if names is None:
        names = [str(k + 1) for k in range(nf)]
    # the data rows
    rows, linenos = [], []
    for i in range(start, len(lines)):
        s = lines[i].strip()
        if not s or _is_comment(s):
            continue
        fields = _split(s, delim)
        if len(fields) > nf:
            raise InputFileError(path, f"expected {nf} fields (as the data lines above), found {len(fields)}", i + 1)
        rows.append(fields)
        linenos.append(i + 1)
    table = RawTable(path, "text", names, [None] * nf, lines=np.asarray(linenos, dtype=np.int64),
                     names_line=names_idx + 1 if names_idx is not None else None, unit_row=unit_row,
                     header=header, n_rows=len(rows))
    table._rows, table._dec = rows, dec  # converted per column on demand
    _header_metadata(table)
    return table


def text_column(table: RawTable, j: int) -> np.ndarray:
    """Column ``j`` of a text table as float64 (NaN where empty); InputFileError on a bad cell."""
    if table.columns[j] is not None:
        return table.columns[j]
    dec = table._dec
    out = np.empty(table.n_rows)
    name = table.names[j]
    for r, fields in enumerate(table._rows):
        tok = fields[j].strip().strip('"').strip() if j < len(fields) else ""
        if dec == ",":
            tok = tok.replace(",", ".")
        if _NUMBER.match(tok):
            out[r] = float(tok)
        elif tok.lower() in _NAN_TOKENS:
            out[r] = np.nan
        elif _INF.match(tok):
            raise InputFileError(table.path, f"column {name!r}: expected a finite number, found {tok!r}",
                                 table.line_of(r))
        else:
            raise InputFileError(table.path, f"column {name!r}: expected a number, found {tok[:40]!r}",
                                 table.line_of(r))
    table.columns[j] = out
    return out


_SR_KEYS = re.compile(r"(?i)^\W*(sample[\s_-]*rate|sampling[\s_-]*rate|sample[\s_-]*frequency|"
                      r"sampling[\s_-]*frequency|samplerate|scan[\s_-]*rate|fs)\s*(?:\[\s*(k?hz)\s*\]|\(\s*(k?hz)\s*\))?"
                      r"\s*[:=,;\t ]\s*(.*)$")
_DT_KEYS = re.compile(r"(?i)^\W*(dt|delta[\s_-]*t|time[\s_-]*step|sample[\s_-]*interval|sampling[\s_-]*interval)"
                      r"\s*(?:\[\s*(m?s)\s*\]|\(\s*(m?s)\s*\))?\s*[:=,;\t ]\s*(.*)$")
_UNIT_LINE = re.compile(r"(?i)^\W*(?:displacement[\s_-]*)?units?\s*[:=,;\t ]\s*\[?\s*([a-zµ]+)\s*\]?\s*$")


def _header_value(path, line, text, what, unit_hint, units):
    """(value, unit) of a header statement such as ``2048 Hz``; InputFileError if not a number."""
    m = re.match(r"^\s*\"?([+-]?(?:\d+(?:[.,]\d*)?|[.,]\d+)(?:[eE][+-]?\d+)?)\"?\s*\[?\(?\s*([A-Za-z]*)", text)
    if not m:
        raise InputFileError(path, f"{what}: expected a number, found {text.strip()[:40]!r}", line)
    value = float(m.group(1).replace(",", "."))
    unit = (unit_hint or m.group(2) or "").lower()
    if unit and unit not in units:
        raise InputFileError(path, f"{what}: unknown unit {unit!r} (expected {', '.join(units)})", line)
    return value, unit


def _header_metadata(table: RawTable):
    rates = []
    for line, raw in table.header:
        s = raw.strip().lstrip("#%/ ").strip()
        m = _SR_KEYS.match(s)
        if m:
            val, unit = _header_value(table.path, line, m.group(4), "sample rate", m.group(2) or m.group(3),
                                      ("hz", "khz"))
            fs = val * (1e3 if unit == "khz" else 1.0)
            if not (fs > 0 and math.isfinite(fs)):
                raise InputFileError(table.path, f"sample rate: expected a positive number of Hz, found {val:g}", line)
            rates.append((fs, line, s))
            continue
        m = _DT_KEYS.match(s)
        if m:
            val, unit = _header_value(table.path, line, m.group(4), "sample interval", m.group(2) or m.group(3),
                                      ("s", "ms"))
            dt = val * (1e-3 if unit == "ms" else 1.0)
            if not (dt > 0 and math.isfinite(dt)):
                raise InputFileError(table.path, f"sample interval: expected a positive number of seconds, "
                                                 f"found {val:g}", line)
            rates.append((1.0 / dt, line, s))
            continue
        m = _UNIT_LINE.match(s)
        if m:
            u = _unit_token(m.group(1))
            if u is None or u[0] != "length":
                raise InputFileError(table.path, f"units: expected m or mm, found {m.group(1)!r}", line)
            if table.meta_units is not None and table.meta_units[0] != u[1]:
                raise InputFileError(table.path, f"units: {u[1]} here, {table.meta_units[0]} on line "
                                                 f"{table.meta_units[1]}", line)
            table.meta_units = (u[1], line)
    for fs, line, _ in rates[1:]:
        if abs(fs / rates[0][0] - 1) > 1e-3:
            raise InputFileError(table.path, f"sample rate: {fs:g} Hz here, {rates[0][0]:g} Hz on line {rates[0][1]}",
                                 line)
    if rates:
        table.meta_fs = (rates[0][0], rates[0][1], f"header line {rates[0][1]}")


# ---- MAT ---------------------------------------------------------------------------------------

_MAT_RATE_NAMES = {"fs": 1, "sample_rate": 1, "sample_rate_hz": 1, "samplerate": 1, "sampling_rate": 1,
                   "sampling_frequency": 1, "dt": -1, "ts": -1, "sample_interval": -1}


def _read_mat(path: Path) -> RawTable:
    try:
        with open(path, "rb") as fh:
            head = fh.read(128)
    except OSError as exc:
        raise InputFileError(path, f"cannot read the file ({exc.strerror or exc})") from None
    v73 = (b"MATLAB 7.3" in head[:116]) or head.startswith(b"\x89HDF\r\n\x1a\n")
    msg73 = ("a MATLAB v7.3 (HDF5) file, which rths does not read; save it with save(FILE, ..., '-v7') "
             "or export a CSV")
    if v73:
        raise InputFileError(path, msg73)
    import scipy.io

    try:
        data = scipy.io.loadmat(path, squeeze_me=True, struct_as_record=False)
    except NotImplementedError:
        raise InputFileError(path, msg73) from None
    except Exception as exc:  # noqa: BLE001 - loadmat raises many types for a damaged file
        raise InputFileError(path, f"not a readable MATLAB v5 file ({type(exc).__name__}: {str(exc)[:200]})") from None
    names: list[str] = []
    cols: list[np.ndarray | None] = []
    table = RawTable(path, "mat", names, cols)
    rates = []

    def add(name, value):
        arr = np.asarray(value)
        if arr.dtype == object and arr.size and isinstance(arr.flat[0], scipy.io.matlab.mat_struct):
            return
        if arr.dtype.kind in "US":
            if name.lower() in ("units", "unit", "displacement_units") and arr.size == 1:
                u = _unit_token(str(arr.item()).strip())
                if u is None or u[0] != "length":
                    raise InputFileError(path, f"variable {name!r}: expected units m or mm, found {str(arr.item())!r}")
                table.meta_units = (u[1], None)
            return
        if arr.dtype.kind not in "biuf" or arr.dtype.kind == "b":
            if arr.dtype.kind == "c":
                names.append(name)
                cols.append(None)
            return
        arr = arr.astype(np.float64)
        if arr.ndim == 0 or arr.size == 1:
            kind = _MAT_RATE_NAMES.get(name.lower().split(".")[-1])
            if kind is not None:
                v = float(arr.ravel()[0])
                if not (v > 0 and math.isfinite(v)):
                    raise InputFileError(path, f"variable {name!r}: expected a positive "
                                               f"{'sample rate [Hz]' if kind == 1 else 'sample interval [s]'}, "
                                               f"found {v:g}")
                rates.append((v if kind == 1 else 1.0 / v, f"variable {name!r}"))
            return
        if arr.ndim == 1:
            names.append(name)
            cols.append(arr)
        elif arr.ndim == 2:
            if arr.shape[0] < arr.shape[1]:
                arr = arr.T  # samples along the longer side ([t; a] rows, as MATLAB users write)
            for k in range(arr.shape[1]):
                names.append(f"{name}({k + 1})")
                cols.append(np.ascontiguousarray(arr[:, k]))

    for key, value in data.items():
        if key.startswith("__"):
            continue
        if isinstance(value, scipy.io.matlab.mat_struct):
            for fld in getattr(value, "_fieldnames", []):
                add(f"{key}.{fld}", getattr(value, fld))
        else:
            add(key, value)
    if not cols:
        raise InputFileError(path, "no numeric vectors in this MATLAB file (expected one variable per channel, "
                                   "or a matrix with one column per channel)")
    for fs, what in rates[1:]:
        if abs(fs / rates[0][0] - 1) > 1e-3:
            raise InputFileError(path, f"sample rate: {what} says {fs:g} Hz, {rates[0][1]} {rates[0][0]:g} Hz")
    if rates:
        table.meta_fs = (rates[0][0], None, rates[0][1])
    n = max(len(c) for c in cols if c is not None) if any(c is not None for c in cols) else 0
    for k, c in enumerate(cols):
        if c is not None and len(c) < n:  # a shorter channel: missing values at its end
            cols[k] = np.concatenate([c, np.full(n - len(c), np.nan)])
            table.problems[k] = len(c)
    table.n_rows = n
    _check_finite(table)
    return table


# ---- Parquet -----------------------------------------------------------------------------------

def _read_parquet(path: Path) -> RawTable:
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        t = pq.read_table(path)
    except Exception as exc:  # noqa: BLE001 - any reader failure is a bad file
        raise InputFileError(path, f"not a readable Parquet file ({type(exc).__name__}: {str(exc)[:200]})") from None
    names: list[str] = []
    cols: list[np.ndarray | None] = []
    for name in t.column_names:
        col = t.column(name)
        names.append(str(name))
        if pa.types.is_integer(col.type) or pa.types.is_floating(col.type):
            cols.append(np.asarray(col.to_numpy(zero_copy_only=False), dtype=np.float64))
        else:
            cols.append(None)
    table = RawTable(path, "parquet", names, cols, n_rows=t.num_rows)
    meta = t.schema.metadata or {}
    raw_fs = meta.get(b"sample_rate_hz")
    if raw_fs is not None:
        try:
            fs = float(raw_fs)
        except ValueError:
            raise InputFileError(path, f"metadata sample_rate_hz: expected a number, found {raw_fs[:40]!r}") from None
        if not (fs > 0 and math.isfinite(fs)):
            raise InputFileError(path, f"metadata sample_rate_hz: expected a positive number of Hz, found {fs:g}")
        table.meta_fs = (fs, None, "metadata sample_rate_hz")
    _check_finite(table)
    return table


def _check_finite(table: RawTable):
    for k, c in enumerate(table.columns):
        if c is not None and np.isinf(c).any():
            r = int(np.flatnonzero(np.isinf(c))[0])
            table.problems[("inf", k)] = r
