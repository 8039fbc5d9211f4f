"""Which engine runs the kernels of an invocation: numba (compiled, cached) or, for an
invocation too small to repay numba's start-up, the same functions as plain Python.

numba costs about 0.7 s in a new process before the first tick (its import, its compiler's
set-up and loading each cached kernel; seconds more on an empty cache), while the kernels as
plain Python take about 60-300 us a tick. So ``rths run`` of a few thousand ticks in all is
done sooner without numba: it sets ``RTHS_JIT=0`` (:func:`rths.blocks.kernels.interpreted`)
before any kernel is imported, for itself and its worker processes. The numbers are the same
bit for bit: the kernels are IEEE double arithmetic and libm calls either way
(tests/test_engine.py runs every built-in composition both ways).

Only the command line chooses (a library caller, or a test, keeps the process it has), only
for tracking studies of built-in blocks (a user's block may use what only numba provides), and
never over an explicit ``RTHS_JIT``.
"""

import os
import sys

PLAIN_PYTHON_TICKS = 2048
"""At most this many controller ticks in all (every run of every study of the invocation) run
as plain Python: about 0.1-0.6 s, against numba's 0.7 s start-up (2 s of a 1024 Hz record)."""

_KERNEL_MODULES = "rths.blocks.kernels."


def _has_user_block(value) -> bool:
    from ..blocks.user import USER_BLOCK_TYPE

    if isinstance(value, dict):
        return value.get("type") == USER_BLOCK_TYPE and "block" in value \
            or any(_has_user_block(v) for v in value.values())
    if isinstance(value, list):
        return any(_has_user_block(v) for v in value)
    return False


def plain_python_is_faster(studies) -> bool:
    """Whether the runs of ``studies`` (loaded, not yet run) are few enough ticks in all for
    plain Python; False for anything but tracking studies of built-in blocks."""
    ticks = 0
    for study in studies:
        if study.kind != "tracking" or study.deferred:
            return False
        for run in study.runs:
            if _has_user_block(run["params"]):
                return False
            ticks += run["ticks"]
            if ticks > PLAIN_PYTHON_TICKS:
                return False
    return True


def choose_engine(studies) -> str:
    """Set the engine of this process for ``studies`` ("python" or "numba"); the kernels must
    not be imported yet (else the process keeps numba)."""
    if "RTHS_JIT" in os.environ:
        return "python" if os.environ["RTHS_JIT"].strip() == "0" else "numba"
    if any(name.startswith(_KERNEL_MODULES) for name in sys.modules) or not plain_python_is_faster(studies):
        return "numba"
    os.environ["RTHS_JIT"] = "0"  # worker processes inherit it
    return "python"
