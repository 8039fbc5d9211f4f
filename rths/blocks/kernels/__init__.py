"""Numba kernels: the per-tick arithmetic the blocks share. Nothing here validates input.

Every kernel is decorated with this package's :func:`njit` (numba's, with ``cache=True``), so a
new process loads the compiled code from the cache instead of compiling.

numba keys a cached function on its own source file only: after an edit of ``plant.py`` a
cached function of another file that calls it would still hold the old plant. So the cache
lives in a folder named after a hash of every source file of :mod:`rths.blocks` (the kernels,
the built-in blocks) and of :mod:`rths.status` (the status codes, compiled in as constants): any
edit starts a fresh cache, and every process with the same sources (the workers of a sweep
included) shares one. The folder is in
``$RTHS_NUMBA_CACHE_DIR``, else ``$NUMBA_CACHE_DIR``, else the user's cache folder
(:func:`user_cache_dir`, platformdirs: ``~/.cache/rths`` on Linux), never in the installed package (which a
system install cannot write, and every user would share).

Importing this package does not import numba; importing a kernel module does, except in a
process that runs the kernels as plain Python (``RTHS_JIT=0``, :func:`interpreted`): there the
decorators return the functions as written, and numba is never imported. ``rths run`` chooses
that for an invocation too small to repay numba's start-up (``rths.run.engine``); the numbers are
the same (the arithmetic is IEEE double either way, tested bit for bit in tests/test_engine.py).
"""

import os
from pathlib import Path

from ...cache_folder import CACHE_BASE, CACHE_BASE_SOURCE, CACHE_DIR, SOURCE_DIGEST, user_cache_dir

LANE_BLOCK = 8
"""Lanes an ensemble's vectorised kernels hold at once (two 4-wide AVX2 vectors, one 8-wide):
the plants' blocks of lanes (:mod:`.lanes`) and a controller's ``step_lanes``."""

__all__ = ["CACHE_BASE", "CACHE_BASE_SOURCE", "CACHE_DIR", "SOURCE_DIGEST", "user_cache_dir"]


def write_generated(name: str, src: str) -> Path:
    """The path of generated source ``src`` (a composed loop, a step generated for a chunk's
    sizes) as ``composed/NAME.py`` in the cache folder, written when it is not there already."""
    folder = Path(CACHE_DIR) / "composed"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    if not path.is_file() or path.read_text() != src:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(src)
        os.replace(tmp, path)  # atomic: processes that generate the same module write the same bytes
    return path


def interpreted() -> bool:
    """Whether this process runs the kernels as plain Python: ``RTHS_JIT=0`` when the kernel
    modules are imported (a process does not switch afterwards)."""
    return os.environ.get("RTHS_JIT", "").strip() == "0"


if interpreted():
    import numpy as np

    np.seterr(all="ignore")  # the compiled kernels never warn of an overflow: nor do the same as written


def _as_written(*args, **options):
    if args and callable(args[0]) and len(args) == 1 and not options:
        return args[0]
    return lambda fn: fn


def generated_njit(*args, **options):
    """numba's ``njit`` for the generated loops (:mod:`rths.blocks.compose`), or the functions
    as written in an interpreted process."""
    if interpreted():
        return _as_written(*args, **options)
    import numba

    return numba.njit(*args, **options)


def njit(*args, **options):
    """``numba.njit(cache=True, ...)`` bound to :data:`CACHE_DIR` (numba reads its cache folder
    when a function is decorated, so it is set around the decoration only); the function as
    written in an interpreted process (:func:`interpreted`)."""
    if interpreted():
        return _as_written(*args, **options)
    import numba

    options.setdefault("cache", True)

    def decorate(fn):
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = CACHE_DIR
        try:
            return numba.njit(**options)(fn)
        finally:
            numba.config.CACHE_DIR = saved

    if args and callable(args[0]) and len(args) == 1 and not options.keys() - {"cache"}:
        return decorate(args[0])
    return decorate
