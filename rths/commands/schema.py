"""``rths schema [--out FILE]``: the JSON Schema of a config file (see :mod:`rths.json_schema`).

The shipped configs name the copy in ``rths/examples/schema.json`` on their first line
(``# yaml-language-server: $schema=...``); the test suite checks that it equals this output.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    """Add ``schema`` to a typer app."""

    @app.command("schema")
    def schema(
        out: Annotated[Path | None, typer.Option("--out", help="write to FILE instead of stdout",
                                                    show_default=False)] = None,
    ):
        """Print the JSON Schema (draft-07) of a config: tracking, identify and multi-study files."""
        from ..json_schema import schema_text

        text = schema_text()
        if out is None:
            typer.echo(text, nl=False)
            return
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(text, encoding="utf-8")
        except OSError as exc:
            typer.echo(f"{out}: cannot write the schema ({exc.strerror or exc})", err=True)
            raise typer.Exit(code=2) from None
        typer.echo(str(out))
