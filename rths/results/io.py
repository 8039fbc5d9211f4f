"""Writing result files so that a reader never sees half of one."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def atomic_write_bytes(path: Path, data: bytes, durable: bool = True):
    """Write to a temporary file in the same folder, then rename: readers never see half a file.

    The rename alone survives a killed process; ``durable`` also fsyncs, against a power cut
    (skipped for the per-run files, where it would cost more than a short run).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_parquet(path: Path, table, metadata: dict | None = None, durable: bool = True):
    """A pyarrow Table (its schema metadata replaced by ``metadata`` when given) as a Parquet file,
    written by :func:`atomic_write_bytes`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if metadata is not None:
        table = table.replace_schema_metadata(metadata)
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    atomic_write_bytes(path, sink.getvalue().to_pybytes(), durable)
