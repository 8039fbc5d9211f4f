"""``rths examples``: the example configs that ship with rths (list, show, copy).

``rths examples`` lists them (the same as ``rths examples list``); ``rths examples show NAME``
prints one; ``rths examples copy [NAME ...] [--to DIR] [--force]`` copies them (all of them
without a NAME) below DIR (default: the current folder), keeping their folder layout, with the
JSON Schema beside them (``DIR/schema.json``) so that their first line still points an editor at
it. Any command that takes a config also takes ``example:NAME`` (``rths run example:paper/vrths``).
The worker functions live in :mod:`rths.bundled`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..bundled import (
    EXAMPLE_PREFIX,
    SCHEMA_FILE,
    example_names,
    example_path,
    example_summary,
    examples_dir,
    schema_path,
)
from ..errors import ConfigError


def _fail(exc: ConfigError):
    for loc, msg in exc.issues:
        typer.echo(f"{loc}: {msg}" if loc else msg, err=True)
    raise typer.Exit(code=2)


def list_examples():
    """[summary dict] of every bundled example (see :func:`rths.bundled.example_summary`)."""
    return [example_summary(n) for n in example_names()]


def copy_examples(names, dest: Path, force: bool = False) -> list:
    """Copy the examples ``names`` (all when empty) and the schema below ``dest``; returns the
    files written. Raises ConfigError for an unknown name or a file that exists and differs
    (unless ``force``); nothing is written then."""
    names = list(names) or example_names()
    plan = []
    for name in names:
        src = example_path(name)
        plan.append((src, dest / src.relative_to(examples_dir())))
    plan.append((schema_path(), dest / SCHEMA_FILE))
    clashes = [str(dst) for src, dst in plan
               if dst.exists() and (not dst.is_file() or dst.read_bytes() != src.read_bytes())]
    if clashes and not force:
        raise ConfigError([(c, "exists and differs from the bundled file: nothing was copied (--force overwrites)")
                           for c in clashes])
    written = []
    for src, dst in plan:
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(src.read_bytes())
        written.append(dst)
    return written


def register(app: typer.Typer) -> None:
    """Add ``examples`` (with ``list``, ``show``, ``copy``) to a typer app."""
    examples_app = typer.Typer(add_completion=False, no_args_is_help=False, invoke_without_command=True,
                               help="The example configs that ship with rths: list, show, copy; run one with "
                                    "`rths run example:NAME`.")

    def _list():
        from rich.console import Console
        from rich.table import Table

        try:
            rows = list_examples()
        except ConfigError as exc:
            _fail(exc)
        table = Table(title="bundled examples (rths run example:NAME)")
        for col in ("NAME", "studies", "records", "description"):
            table.add_column(col, no_wrap=col == "NAME")
        for r in rows:
            studies = ", ".join(f"{s}" + (f" ({k})" if k != "tracking" else "") for s, k in r["studies"])
            table.add_row(r["name"], studies, ", ".join(r["records"]) or "-", r["description"])
        console = Console(highlight=False)
        if not console.is_terminal:
            console = Console(highlight=False, width=max(console.width, 160))
        console.print(table)
        console.print(f"run one: rths run {EXAMPLE_PREFIX}NAME [--out DIR]; copy one to edit: "
                      f"rths examples copy NAME [--to DIR]", markup=False)

    @examples_app.callback()
    def examples(ctx: typer.Context):
        """List the bundled example configs (or: list, show NAME, copy NAME ...)."""
        if ctx.invoked_subcommand is None:
            _list()

    @examples_app.command("list")
    def list_cmd():
        """List the bundled example configs: name, studies, built-in records, description."""
        _list()

    @examples_app.command("show")
    def show(name: Annotated[str, typer.Argument(help="example name, e.g. paper/vrths", show_default=False)]):
        """Print an example config (e.g. `rths examples show quickstart > my_study.yaml`)."""
        try:
            text = example_path(name).read_text(encoding="utf-8")
        except ConfigError as exc:
            _fail(exc)
        typer.echo(text, nl=False)

    @examples_app.command("copy")
    def copy(
        names: Annotated[list[str] | None, typer.Argument(help="example names (default: all)",
                                                              show_default=False)] = None,
        to: Annotated[Path, typer.Option("--to", help="destination folder (the layout below it is kept)")] = Path("."),
        force: Annotated[bool, typer.Option("--force", help="overwrite files that differ")] = False,
    ):
        """Copy examples (all without a NAME) and schema.json below a folder, to edit and run."""
        try:
            written = copy_examples(names or [], to, force)
        except ConfigError as exc:
            _fail(exc)
        for p in written:
            typer.echo(str(p))

    app.add_typer(examples_app, name="examples")
