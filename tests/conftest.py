"""Make tests/naive.py importable as ``naive``; a seeded random generator for every test; the
suite's own kernel cache.

The compiled-kernel cache of the suite is ``.pytest_cache/rths-numba/`` in the checkout (set as
``RTHS_NUMBA_CACHE_DIR`` before rths is imported, so the xdist workers and every subprocess a
test starts inherit it), not the user's cache folder that ``rths`` uses (``~/.cache/rths``);
a ``RTHS_NUMBA_CACHE_DIR`` or ``NUMBA_CACHE_DIR`` already set wins. ``pytest --cache-clear``
leaves it alone (it clears ``.pytest_cache/v`` and ``d`` only).
"""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
if not (os.environ.get("RTHS_NUMBA_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")):
    os.environ["RTHS_NUMBA_CACHE_DIR"] = str(Path(__file__).resolve().parents[1] / ".pytest_cache" / "rths-numba")


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)
