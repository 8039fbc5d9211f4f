"""``rths cache``: the compiled-kernel cache's folders; ``--clean`` removes only the caches of
other rths sources (folders named rths-<16 hex digits>, not the current one, no link, no file)."""

import os
import subprocess
import sys


def _rths(args, cache_dir):
    env = dict(os.environ, RTHS_NUMBA_CACHE_DIR=str(cache_dir))
    return subprocess.run([sys.executable, "-m", "rths", *args], env=env, capture_output=True, text=True, timeout=120)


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
