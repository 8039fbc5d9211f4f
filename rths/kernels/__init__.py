"""Numba kernels. Nothing here validates input: the Python API in :mod:`rths` does that.

Every kernel is ``@njit(cache=True)`` and chooses its variant by an integer code, so a new
process loads the compiled code from the cache instead of recompiling.

numba keys a cached function on its own source file only: after an edit of ``plant.py`` a
cached ``run_tracking`` (in ``tracking.py``) would still hold the old plant. So the cache lives
in a folder named after a hash of every kernel source file: any kernel edit starts a fresh
cache, and every process with the same sources (the workers of a sweep included) shares one.
The folder is ``$RTHS_NUMBA_CACHE_DIR``, else ``$NUMBA_CACHE_DIR``, else this package's
``__pycache__``; numba's own setting is restored once the kernels are defined.
"""

import hashlib
import os
from pathlib import Path

import numba

_HERE = Path(__file__).resolve().parent
_SOURCES = sorted(_HERE.glob("*.py"))
SOURCE_DIGEST = hashlib.sha256(b"".join(p.name.encode() + p.read_bytes() for p in _SOURCES)).hexdigest()[:16]
_base = os.environ.get("RTHS_NUMBA_CACHE_DIR") or numba.config.CACHE_DIR or str(_HERE / "__pycache__")
CACHE_DIR = os.path.join(_base, f"rths-{SOURCE_DIGEST}")

_saved = numba.config.CACHE_DIR
numba.config.CACHE_DIR = CACHE_DIR
try:
    # every kernel module is decorated (and so bound to CACHE_DIR) here
    from . import controllers, correlation, frame, inverse_model, kalman, open_loop, plant, status, tracking  # noqa: F401
finally:
    numba.config.CACHE_DIR = _saved
