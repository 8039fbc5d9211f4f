"""Writing result files so that a reader never sees half of one, with the permissions of any
other file the user writes (``0o666`` less the umask: 0644 under umask 022, 0600 under 077)."""

from __future__ import annotations

import os
import re
import tempfile
import threading
from pathlib import Path

_UMASK = None
_UMASK_LOCK = threading.Lock()


def _read_umask() -> int:
    """The process's umask: from /proc/self/status where the kernel says it (Linux >= 4.7),
    else by setting it and putting it back at once (under a lock, once per process: no file of
    this process is created in that instant by rths)."""
    try:
        with open("/proc/self/status", encoding="ascii", errors="replace") as fh:
            m = re.search(r"^Umask:\s*([0-7]+)\s*$", fh.read(), re.M)
        if m:
            return int(m.group(1), 8)
    except OSError:
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def umask() -> int:
    """The umask, read once per process (:func:`_read_umask`)."""
    global _UMASK
    if _UMASK is None:
        with _UMASK_LOCK:
            if _UMASK is None:
                _UMASK = _read_umask()
    return _UMASK


def file_mode() -> int:
    """The mode a file created by ``open(..., "w")`` gets: ``0o666`` less the umask."""
    return 0o666 & ~umask()


def atomic_write_bytes(path: Path, data: bytes, durable: bool = True):
    """Write to a temporary file in the same folder, then rename: readers never see half a file.

    The rename alone survives a killed process; ``durable`` also fsyncs, against a power cut
    (skipped for the per-run files, where it would cost more than a short run). The file gets
    :func:`file_mode` (``mkstemp`` creates its temporary file 0600, readable by its owner only).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            os.chmod(tmp, file_mode())  # by path: os.fchmod is POSIX only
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
