"""Loading a config for a command (exit 2 printing every problem) and checking ``--out``
before anything runs; shared by ``rths run``, ``rths validate``, ``rths identify``, ``rths tune``,
with their ``--study``, ``--set`` and ``--only`` options."""

from pathlib import Path

import typer

from ..errors import ConfigError, RthsError


def load(config: Path, overrides, out=None, only=None, studies=None, cuts=None, verb="running"):
    """Every study of the file (a list; with ``studies``, ``--study``, those and the ones they
    read from, said on stderr unless ``only``), or exit 2 printing every problem."""
    from ..bundled import resolve_config
    from ..study import load_studies

    notes: list[str] = []
    try:
        loaded = load_studies(resolve_config(config), overrides or [], out, only, studies=studies or None,
                              cuts=cuts or (), notes=notes, verb=verb)  # example:NAME too
    except ConfigError as exc:
        for loc, msg in exc.issues:
            typer.echo(f"{loc}: {msg}" if loc else msg, err=True)
        n = len(exc.issues)
        typer.echo(f"{config}: {n} problem{'s' if n != 1 else ''}; nothing was run", err=True)
        raise typer.Exit(code=2) from None
    except RthsError as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(code=2) from None
    if only is None:  # a study loaded again once the earlier ones ran has been said
        for note in notes:
            typer.echo(note, err=True)
    return loaded


def check_out(out, studies):
    """Exit 2, writing nothing, when ``out`` (or a study folder in it) cannot hold results."""
    from ..errors import OutputError
    from ..run.study import check_output_root

    try:
        root = check_output_root(out)
        for study in studies:
            sub = root / study.name
            if sub.exists() and not sub.is_dir():
                raise OutputError(sub, "expected a folder for the study's results, found a file")
    except OutputError as exc:
        typer.echo(f"--out: {exc}; nothing was run", err=True)
        raise typer.Exit(code=2) from None
