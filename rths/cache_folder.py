"""Where the compiled kernels are cached: a folder named after a hash of the sources that are
compiled (every file of :mod:`rths.blocks` and :mod:`rths.status`), in ``$RTHS_NUMBA_CACHE_DIR``,
else ``$NUMBA_CACHE_DIR``, else the user's cache folder. A leaf module (it reads those files, it
imports none of them), so that the config side (rths.nominal's stored matrix exponentials) and
the kernels (rths.blocks.kernels) share the folder without importing each other."""

import hashlib
import os
from pathlib import Path

_BLOCKS = Path(__file__).resolve().parent / "blocks"
_SOURCES = [*sorted(p for p in _BLOCKS.rglob("*.py") if "__pycache__" not in p.parts), _BLOCKS.parent / "status.py"]
SOURCE_DIGEST = hashlib.sha256(b"".join(p.relative_to(_BLOCKS.parent).as_posix().encode() + p.read_bytes()
                                        for p in _SOURCES)).hexdigest()[:16]


def user_cache_dir(app: str = "rths") -> str:
    """The user's cache folder for ``app`` by the platform's rules (platformdirs: Linux
    ``$XDG_CACHE_HOME/app`` else ``~/.cache/app``, macOS ``~/Library/Caches/app``, Windows
    ``%LOCALAPPDATA%\\app\\Cache``). Without a home folder (platformdirs then answers a relative
    path): ``rths-cache-<uid>`` in the temporary folder."""
    import platformdirs

    folder = platformdirs.user_cache_dir(app, appauthor=False)
    if not os.path.isabs(os.path.expanduser(folder)):
        import tempfile

        uid = getattr(os, "getuid", lambda: None)()
        return os.path.join(tempfile.gettempdir(), f"{app}-cache" + (f"-{uid}" if uid is not None else ""))
    return folder


def _cache_base() -> tuple[str, str]:
    """(the folder that holds the cache folders, what chose it)."""
    for name in ("RTHS_NUMBA_CACHE_DIR", "NUMBA_CACHE_DIR"):
        if os.environ.get(name):
            return os.environ[name], f"${name}"
    return user_cache_dir(), "the user's cache folder"


CACHE_BASE, CACHE_BASE_SOURCE = _cache_base()
CACHE_DIR = os.path.join(CACHE_BASE, f"rths-{SOURCE_DIGEST}")
