"""Readers of record files: CSV, MATLAB .mat and PEER NGA .AT2 (every error names the file and line)."""

import csv
import math
import re
from pathlib import Path

import numpy as np

from ..errors import InputFileError
from .motion import SUPPORTED_FORMATS, G, GroundMotion

# ----------------------------------------------------------------------------------------------
# readers
# ----------------------------------------------------------------------------------------------


def read_record(path, variable: str | None = None) -> GroundMotion:
    """Read a record, choosing the reader by the file's extension (case-insensitive).

    Parameters
    ----------
    path : str or Path
        A ``.csv`` (:func:`read_csv_record`), ``.mat`` (:func:`read_mat_record`) or ``.at2``
        (:func:`read_at2_record`) file.
    variable : str, optional
        The MATLAB variable to read (``.mat`` only).

    Raises
    ------
    InputFileError
        The file is missing, has another extension, or is malformed (the message names the file
        and, for text files, the line).
    """
    path = Path(path)
    ext = path.suffix.lower()
    readers = {".csv": read_csv_record, ".at2": read_at2_record}
    if ext not in readers and ext != ".mat":
        raise InputFileError(
            path, f"unknown record format {path.suffix or '(no extension)'!r}: expected one of {SUPPORTED_FORMATS}"
        )
    _require_file(path)
    if ext == ".mat":
        return read_mat_record(path, variable)
    if variable is not None:
        raise InputFileError(path, f"variable={variable!r} applies only to .mat files, found a {ext} file")
    return readers[ext](path)


def _require_file(path: Path, what: str = "record"):
    if not path.is_file():
        why = "is a directory" if path.is_dir() else "not found"
        raise InputFileError(path, f"{what} file {why} (expected one of {SUPPORTED_FORMATS})")


def _check_time(path, t, where):
    """Strictly increasing time; ``where(i)`` -> (message suffix, line) for sample i."""
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if len(bad):
        i = int(bad[0]) + 1
        suffix, line = where(i)
        raise InputFileError(path, f"time must increase, found {t[i]!r} after {t[i - 1]!r}{suffix}", line)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _csv_rows(path, text):
    try:
        yield from csv.reader(text.splitlines())
    except csv.Error as exc:
        raise InputFileError(path, f"not a readable CSV ({exc})") from None


def read_csv_record(path) -> GroundMotion:
    """Read a two-column CSV ``time_s, accel_m_s2`` (time [s], acceleration [m/s^2]).

    A first line of two labels is the header; blank lines are skipped. Every error names the file
    and the line: an empty file, a row without exactly two values, a non-numeric value, NaN or
    inf, a time that does not increase, fewer than 2 samples.

    Returns
    -------
    GroundMotion
        Named after the file's stem, ``source`` = the path.
    """
    path = Path(path)
    _require_file(path)
    times: list[float] = []
    values: list[float] = []
    seen_line = False
    with open(path, newline="", encoding="utf-8", errors="replace") as fh:
        text = fh.read()
    if "\x00" in text:
        raise InputFileError(path, "a NUL character; expected a CSV text file",
                             text[: text.index("\x00")].count("\n") + 1)
    for lineno, row in enumerate(_csv_rows(path, text), start=1):
        cells = [c.strip() for c in row]
        while cells and not cells[-1]:
            cells.pop()  # trailing separators
        if not cells:
            continue
        first_content = not seen_line
        seen_line = True
        if len(cells) != 2:
            raise InputFileError(
                path, f"expected 2 columns (time_s, accel_m_s2), found {len(cells)}: {','.join(cells)!r}", lineno
            )
        try:
            t, a = float(cells[0]), float(cells[1])
        except ValueError:
            if first_content and not any(_is_number(c) for c in cells):
                continue  # header: two labels
            raise InputFileError(
                path, f"expected numbers (time_s, accel_m_s2), found {cells[0]!r}, {cells[1]!r}", lineno
            ) from None
        if not (math.isfinite(t) and math.isfinite(a)):
            raise InputFileError(path, f"expected finite numbers, found {cells[0]!r}, {cells[1]!r}", lineno)
        if times and t <= times[-1]:
            raise InputFileError(path, f"time must increase, found {t!r} after {times[-1]!r}", lineno)
        times.append(t)
        values.append(a)
    if not seen_line:
        raise InputFileError(path, "file is empty (expected a header time_s,accel_m_s2 and one sample a line)")
    if len(times) < 2:
        raise InputFileError(path, f"expected at least 2 samples (time_s, accel_m_s2), found {len(times)}")
    return GroundMotion(path.stem, np.asarray(times), np.asarray(values), str(path))


def read_mat_record(path, variable: str | None = None) -> GroundMotion:
    """Read a MATLAB record: one 2 x N double array, row 1 time [s], row 2 acceleration [m/s^2].

    Parameters
    ----------
    path : str or Path
        A MATLAB v4-v7.2 file readable by :func:`scipy.io.loadmat` (the RTHS benchmark's
        ``ElCentroAccelNoScaling.mat`` etc.).
    variable : str, optional
        The variable to read; None takes the file's only (non-``__dunder__``) array.

    Raises
    ------
    InputFileError
        Missing or unreadable file, no / several candidate variables, a shape other than 2 x N
        (N >= 2), NaN or inf, a time that does not increase (the message names the sample).
    """
    import scipy.io

    path = Path(path)
    _require_file(path)
    try:
        data = scipy.io.loadmat(path)
    except NotImplementedError as exc:  # v7.3 = HDF5
        raise InputFileError(path, f"cannot read this MATLAB file ({exc}); save it with -v7") from None
    except Exception as exc:  # noqa: BLE001 - scipy raises several types for corrupt files
        raise InputFileError(path, f"not a readable MATLAB file: {exc}") from None
    arrays = {k: v for k, v in data.items() if not k.startswith("__") and isinstance(v, np.ndarray)}
    if variable is None:
        if len(arrays) != 1:
            raise InputFileError(
                path, f"expected exactly one array variable (or give variable=), found {sorted(arrays) or 'none'}"
            )
        variable, arr = next(iter(arrays.items()))
    else:
        if variable not in arrays:
            raise InputFileError(path, f"variable {variable!r} not found; the file holds {sorted(arrays) or 'none'}")
        arr = arrays[variable]
    if arr.ndim != 2 or arr.shape[0] != 2 or arr.shape[1] < 2 or not np.issubdtype(arr.dtype, np.number):
        raise InputFileError(
            path, f"variable {variable!r}: expected a 2 x N numeric array [t; a] with N >= 2, "
            f"found shape {arr.shape} of {arr.dtype}"
        )
    if np.iscomplexobj(arr):
        raise InputFileError(path, f"variable {variable!r}: expected real numbers, found complex values")
    arr = np.asarray(arr, dtype=np.float64)
    t, a = arr[0], arr[1]
    nonfinite = np.nonzero(~np.isfinite(arr).all(axis=0))[0]
    if len(nonfinite):
        j = int(nonfinite[0])
        raise InputFileError(
            path, f"variable {variable!r}: expected finite numbers, found t = {t[j]!r}, a = {a[j]!r} "
            f"in column {j + 1} of {arr.shape[1]}"
        )
    _check_time(path, t, lambda i: (f" in column {i + 1} of variable {variable!r}", None))
    return GroundMotion(path.stem, t, a, str(path))


_NGA_WEST2 = re.compile(r"NPTS\s*=\s*(?P<npts>[^\s,]+)[\s,]*DT\s*=\s*(?P<dt>[^\s,]+)", re.IGNORECASE)
_NGA_OLD = re.compile(r"^\s*(?P<npts>[^\s,]+)[\s,]+(?P<dt>[^\s,]+)[\s,]+NPTS[\s,]*DT\b", re.IGNORECASE)


def _fortran_float(token: str) -> float:
    """float() that also accepts a Fortran ``D`` exponent (``1.0D-03``)."""
    return float(token.replace("D", "E").replace("d", "e"))


def read_at2_record(path, g: float = G) -> GroundMotion:
    """Read a PEER NGA ``.AT2`` acceleration file (values in g, converted with ``g`` to m/s^2).

    Layout: 4 header lines (title, event / station, units, then NPTS and DT), then the NPTS
    values in rows of any count; the last row may be shorter; LF or CRLF line endings. The 4th
    line is read in either form (case-insensitive, commas optional)::

        NPTS=  4000, DT=   .0100 SEC      (NGA-West2)
        4000    0.0100    NPTS, DT        (older NGA)

    Time is ``t_k = k DT``, k = 0 .. NPTS-1.

    Raises
    ------
    InputFileError
        Fewer than 4 header lines, an unreadable NPTS/DT line, a header that announces velocity or
        displacement, a non-numeric, NaN or inf value (naming its line), or a value count other
        than NPTS (naming the header line).
    """
    path = Path(path)
    _require_file(path)
    with open(path, encoding="latin-1") as fh:  # universal newlines: CRLF is read as LF
        lines = fh.read().splitlines()
    if not any(line.strip() for line in lines):
        raise InputFileError(path, "file is empty (expected 4 PEER header lines, then the values in g)")
    if len(lines) < 4:
        raise InputFileError(path, f"expected 4 PEER header lines, found {len(lines)}", len(lines))
    units = lines[2].upper()
    if "VELOCITY" in units or "DISPLACEMENT" in units:
        raise InputFileError(
            path, f"expected an acceleration time series in g, found the header {lines[2].strip()!r}", 3
        )
    head = lines[3]
    m = _NGA_WEST2.search(head) or _NGA_OLD.search(head)
    if m is None:
        raise InputFileError(
            path, f"expected 'NPTS= n, DT= dt SEC' or 'n dt NPTS, DT' on the 4th header line, found {head.strip()!r}", 4
        )
    try:
        npts_f = _fortran_float(m["npts"])
        dt = _fortran_float(m["dt"])
    except ValueError:
        raise InputFileError(path, f"expected numbers for NPTS and DT, found {m['npts']!r}, {m['dt']!r}", 4) from None
    if not (math.isfinite(npts_f) and npts_f == int(npts_f) and npts_f >= 2):
        raise InputFileError(path, f"expected an integer NPTS >= 2, found {m['npts']!r}", 4)
    if npts_f > 10**8:
        raise InputFileError(path, f"NPTS = {m['npts']} is beyond {10**8} samples; expected a record", 4)
    if not (math.isfinite(dt) and dt > 0):
        raise InputFileError(path, f"expected DT > 0 [s], found {m['dt']!r}", 4)
    npts = int(npts_f)
    values = []
    for lineno, line in enumerate(lines[4:], start=5):
        for token in line.replace(",", " ").split():
            try:
                v = _fortran_float(token)
            except ValueError:
                raise InputFileError(path, f"expected a number (acceleration in g), found {token!r}", lineno) from None
            if not math.isfinite(v):
                raise InputFileError(path, f"expected a finite number, found {token!r}", lineno)
            values.append(v)
    if len(values) != npts:
        raise InputFileError(path, f"the header announces NPTS = {npts}, found {len(values)} values", 4)
    t = np.arange(npts) * dt
    return GroundMotion(path.stem, t, g * np.asarray(values), str(path))
