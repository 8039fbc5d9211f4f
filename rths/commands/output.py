"""What the commands print: rich consoles that never crop a table, and a results table as CSV or
JSON (``--format``) for a program to read.

A terminal gets rich's tables at its width. Anything else (a pipe, a file, a CI log, typer's
CliRunner) gets a console as wide as the output needs (:data:`UNBOUNDED_WIDTH`), so a table is
printed whole, every column at its full width, never cut at 80 columns with an ellipsis, and a
long line is never wrapped.

``--format csv`` and ``--format json`` print the rows of the indicator table as the table shows
them (its columns, under their Parquet names, and every row, not only the first 40) with every
digit (floats as Python's ``repr``, which reads back to the same double) on stdout, and nothing
else there: progress, notes, summaries and the closing line go to stderr.
"""

from __future__ import annotations

import json
import math
import sys
from contextlib import contextmanager
from typing import TYPE_CHECKING, TextIO

if TYPE_CHECKING:
    import pandas as pd

FORMATS = ("table", "csv", "json")
"""``--format`` choices: rich table (default), CSV, JSON."""

UNBOUNDED_WIDTH = 100_000
"""The width of a console that is not a terminal: wider than any table rths prints."""


def console(stderr: bool = False, **options):
    """A rich Console on stdout (stderr): the terminal's width on a terminal, else
    :data:`UNBOUNDED_WIDTH` (nothing cropped or wrapped)."""
    from rich.console import Console

    c = Console(stderr=stderr, **options)
    if not c.is_terminal:
        c = Console(stderr=stderr, width=UNBOUNDED_WIDTH, **options)
    return c


def check_format(fmt: str) -> str:
    """``fmt`` if it is one of :data:`FORMATS`, else exit 2 with the choices."""
    import typer

    if fmt not in FORMATS:
        typer.echo(f"--format: expected {', '.join(FORMATS[:-1])} or {FORMATS[-1]}, found {fmt!r}", err=True)
        raise typer.Exit(code=2)
    return fmt


def _plain(v):
    """A cell as a JSON value: NaN and missing as null, infinities as "inf" / "-inf"."""
    if v is None:
        return None
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):  # numpy scalars
        v = v.item()
    if isinstance(v, float):
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(v, (bool, int, str)):
        return v
    try:
        import pandas as pd

        if pd.isna(v):
            return None
    except (TypeError, ValueError):
        pass
    return str(v)


def write_rows(frame, fmt: str, stream=None):
    """``frame`` (a pandas DataFrame) as CSV (header, one line per row, NaN empty) or JSON (one
    array of row objects, NaN null) on ``stream`` (stdout)."""
    stream = sys.stdout if stream is None else stream
    if fmt == "csv":
        frame.to_csv(stream, index=False, lineterminator="\n")
    elif fmt == "json":
        rows = [{str(k): _plain(v) for k, v in zip(frame.columns, rec)}
                for rec in frame.itertuples(index=False, name=None)]
        stream.write(json.dumps(rows, indent=1, allow_nan=False) + "\n")
    else:  # pragma: no cover - the commands check the format first
        raise ValueError(f"format: expected csv or json, found {fmt!r}")
    stream.flush()


class DataOutput:
    """The machine-readable output of a command that prints tables: collects the frames of
    ``--format csv|json`` and prints them once, on stdout, as one table (the union of the
    columns); between :meth:`start` and :meth:`stop`, everything else printed to stdout goes to stderr.
    With ``--format table`` it does nothing."""

    def __init__(self, fmt: str = "table"):
        self.fmt = fmt
        self.frames: list[pd.DataFrame] = []
        self._saved: TextIO | None = None

    @property
    def wanted(self) -> bool:
        return self.fmt != "table"

    def start(self):
        """From here to :meth:`stop`, stdout is stderr (rich consoles and typer.echo look
        sys.stdout up when they print), so that stdout holds the data alone."""
        if self.wanted and self._saved is None:
            self._saved = sys.stdout
            sys.stdout = sys.stderr

    def stop(self):
        if self._saved is not None:
            sys.stdout, self._saved = self._saved, None

    @contextmanager
    def active(self):
        """:meth:`start` ... :meth:`stop` as a ``with`` block."""
        self.start()
        try:
            yield self
        finally:
            self.stop()

    def add(self, frame):
        if self.wanted:
            self.frames.append(frame)

    def emit(self, stream=None):
        """Print the collected rows (an empty table when there are none)."""
        if not self.wanted:
            return
        import pandas as pd

        frame = pd.concat(self.frames, ignore_index=True, sort=False) if self.frames else pd.DataFrame()
        write_rows(frame, self.fmt, stream)
