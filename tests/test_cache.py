"""``rths cache``: the compiled-kernel cache's folders; ``--clean`` removes only the caches of
other rths sources (folders named rths-<16 hex digits>, not the current one, no link, no file)."""

import os
import subprocess
import sys

from helpers import rths_process


def _rths(args, cache_dir):
    return rths_process(*args, env=dict(os.environ, RTHS_NUMBA_CACHE_DIR=str(cache_dir)), timeout=120)


def test_cache_lists_and_cleans_only_stale_rths_folders(tmp_path):
    from rths.blocks.kernels import SOURCE_DIGEST

    base = tmp_path / "cache"
    current = base / f"rths-{SOURCE_DIGEST}"
    stale = [base / "rths-0123456789abcdef", base / "rths-fedcba9876543210"]
    for folder in (current, *stale):
        (folder / "composed").mkdir(parents=True)
        (folder / "composed" / "x.nbc").write_bytes(b"\0" * 300_000)
    keep = [base / "rths-notes", base / "other"]  # not the form rths-<16 hex>
    for folder in keep:
        folder.mkdir()
    (base / "rths-aaaaaaaaaaaaaaaa").write_text("a file, not a cache folder")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "keep.txt").write_text("x")
    (base / "rths-bbbbbbbbbbbbbbbb").symlink_to(outside, target_is_directory=True)

    shown = _rths(["cache"], base)
    assert shown.returncode == 0, shown.stderr
    assert f"current  rths-{SOURCE_DIGEST}  0.3 MB" in shown.stdout
    assert "stale    2 folders of other rths sources, 0.6 MB" in shown.stdout
    assert all(p.is_dir() for p in stale)  # listing removes nothing

    cleaned = _rths(["cache", "--clean"], base)
    assert cleaned.returncode == 0, cleaned.stderr
    assert "removed 2 folders, 0.6 MB" in cleaned.stdout
    assert not any(p.exists() for p in stale)
    assert current.is_dir() and all(p.is_dir() for p in keep)
    assert (base / "rths-aaaaaaaaaaaaaaaa").is_file() and (outside / "keep.txt").is_file()


def test_cache_of_a_folder_that_does_not_exist_yet(tmp_path):
    res = _rths(["cache", "--clean"], tmp_path / "none")
    assert res.returncode == 0, res.stderr
    assert "stale    0 folders" in res.stdout and "removed 0 folders" in res.stdout


CACHE_VARIABLES = ("RTHS_NUMBA_CACHE_DIR", "NUMBA_CACHE_DIR", "XDG_CACHE_HOME")  # what chooses the cache folder


def _rths_default(args, tmp_path, **extra):
    """``rths ARGS`` with neither cache variable set, HOME (and XDG_CACHE_HOME) in tmp_path."""
    env = {k: v for k, v in os.environ.items() if k not in CACHE_VARIABLES}
    env.update(HOME=str(tmp_path / "home"), **extra)
    return rths_process(*args, env=env, timeout=120)


def test_cache_is_in_the_user_cache_folder_unless_rths_numba_cache_dir_says(tmp_path):
    from pathlib import Path

    import rths

    home = tmp_path / "home"
    res = _rths_default(["cache"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines()[0] == f"kernel cache: {home / '.cache' / 'rths'}  (the user's cache folder; " \
                                         "RTHS_NUMBA_CACHE_DIR=DIR puts it in DIR)"
    res = _rths_default(["cache"], tmp_path, XDG_CACHE_HOME=str(tmp_path / "xdg"))
    assert res.stdout.splitlines()[0].startswith(f"kernel cache: {tmp_path / 'xdg' / 'rths'}  (the user's")
    res = _rths_default(["cache"], tmp_path, RTHS_NUMBA_CACHE_DIR=str(tmp_path / "mine"),
                        NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    assert res.stdout.splitlines()[0] == f"kernel cache: {tmp_path / 'mine'}  (from $RTHS_NUMBA_CACHE_DIR)"
    res = _rths_default(["cache"], tmp_path, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    assert res.stdout.splitlines()[0] == f"kernel cache: {tmp_path / 'numba'}  (from $NUMBA_CACHE_DIR)"
    # a run from the user's cache: the compiled kernels land there, nothing in the package
    probe = "from rths.blocks import kernels; print(kernels.CACHE_DIR)"
    env = {k: v for k, v in os.environ.items() if k not in CACHE_VARIABLES}
    out = subprocess.run([sys.executable, "-c", probe], env=dict(env, HOME=str(home)), capture_output=True, text=True,
                         check=True).stdout.strip()
    assert Path(out).parent == home / ".cache" / "rths"
    assert Path(rths.__file__).resolve().parent not in Path(out).parents
    assert not home.exists()  # `rths cache` and the import create nothing


def test_the_suite_keeps_its_own_cache():
    """tests/conftest.py sets RTHS_NUMBA_CACHE_DIR (.pytest_cache/rths-numba/) when neither cache
    variable is set, so the suite never fills the user's cache folder unless told to."""
    from rths.blocks import kernels

    chosen = os.environ.get("RTHS_NUMBA_CACHE_DIR") or os.environ.get("NUMBA_CACHE_DIR")
    assert chosen and kernels.CACHE_BASE == chosen
