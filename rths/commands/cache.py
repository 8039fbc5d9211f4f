"""``rths cache``: where the compiled kernels live, how much room they take, and ``--clean`` to
remove the caches of other rths sources.

The cache is in the user's cache folder (``~/.cache/rths`` on Linux, ``~/Library/Caches/rths``
on macOS, ``%LOCALAPPDATA%\\rths\\Cache`` on Windows), or in ``$RTHS_NUMBA_CACHE_DIR``, else
``$NUMBA_CACHE_DIR``, when set (:mod:`rths.blocks.kernels`).

numba caches compiled code per source file, and rths names its cache folder after a hash of
every block and kernel source (:mod:`rths.blocks.kernels`), so each edit or upgrade starts a new
``rths-<digest>`` folder beside the old ones, which nothing removes (about 20 MB each). Only
folders of exactly that form, other than the current one, are ever removed; a process of
another rths version that still uses one recompiles (seconds), it never reads a wrong result.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path
from typing import Annotated

import typer

_FOLDER = re.compile(r"rths-[0-9a-f]{16}")


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file() and not p.is_symlink())


def _rths_folders(base: Path) -> list[tuple[Path, int]]:
    found = []
    if base.is_dir():
        for p in sorted(base.iterdir()):
            if _FOLDER.fullmatch(p.name) and p.is_dir() and not p.is_symlink():
                found.append((p, _size(p)))
    return found


def cache_folders() -> tuple[Path, str, list[tuple[Path, int]]]:
    """(the cache base folder, the current folder's name, [(folder, bytes)] of every rths cache
    folder there, the current one included)."""
    from ..blocks.kernels import CACHE_DIR

    current = Path(CACHE_DIR)
    return current.parent, current.name, _rths_folders(current.parent)


def package_caches() -> tuple[Path, list[tuple[Path, int]]]:
    """The caches that rths before the user cache folder kept inside the installed package
    (``rths/blocks/kernels/__pycache__/rths-<digest>``): nothing reads them now."""
    from ..blocks import kernels

    old = Path(kernels.__file__).resolve().parent / "__pycache__"
    return old, _rths_folders(old)


def register(app: typer.Typer) -> None:
    """Add ``cache`` to a typer app."""

    @app.command("cache")
    def cache(
        clean: Annotated[bool, typer.Option("--clean", help="remove the caches of other rths sources")] = False,
    ):
        """Show the compiled-kernel cache (folder, size, stale caches); --clean removes the stale ones."""
        from ..blocks.kernels import CACHE_BASE_SOURCE

        base, current, found = cache_folders()
        stale = [(p, n) for p, n in found if p.name != current]
        mb = 1024.0 * 1024.0
        now = sum(n for p, n in found if p.name == current)
        where = (f"from {CACHE_BASE_SOURCE}" if CACHE_BASE_SOURCE.startswith("$") else
                 f"{CACHE_BASE_SOURCE}; RTHS_NUMBA_CACHE_DIR=DIR puts it in DIR")
        typer.echo(f"kernel cache: {base}  ({where})")
        typer.echo(f"  current  {current}  {now / mb:.1f} MB")
        typer.echo(f"  stale    {len(stale)} folders of other rths sources, {sum(n for _, n in stale) / mb:.1f} MB")
        old, in_package = package_caches()
        if in_package and old != base:
            typer.echo(f"  unused   {len(in_package)} folders of an older rths inside the package, "
                       f"{sum(n for _, n in in_package) / mb:.1f} MB, in {old} (safe to delete)")
        if not clean:
            if stale:
                typer.echo("remove them with: rths cache --clean")
            return
        removed = 0
        for p, n in stale:
            try:
                shutil.rmtree(p)
            except OSError as exc:
                typer.echo(f"could not remove {p}: {exc.strerror or exc}", err=True)
                continue
            removed += n
        typer.echo(f"removed {len(stale)} folders, {removed / mb:.1f} MB")
