"""Make tests/naive.py importable as ``naive`` (and tests/helpers.py, the helpers the test modules
share, as ``helpers``); the fixtures they share: a seeded random generator, the loader's catch-all
off; the suite's own kernel cache.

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
from helpers import ROOT  # importable once tests/ is on the path; it imports no rths

if not (os.environ.get("RTHS_NUMBA_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")):
    os.environ["RTHS_NUMBA_CACHE_DIR"] = str(ROOT / ".pytest_cache" / "rths-numba")


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


@pytest.fixture
def no_catch_all(monkeypatch):
    """The loader's catch-all off (``RTHS_NO_CATCH_ALL=1``): an internal error fails the test with
    its traceback instead of becoming "rths could not check this config ... please report it".
    A module asks for it with ``pytestmark = pytest.mark.usefixtures("no_catch_all")``."""
    from rths.study.locations import CATCH_ALL_SWITCH

    monkeypatch.setenv(CATCH_ALL_SWITCH, "1")
