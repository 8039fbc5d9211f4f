"""``rths plot RESULTS_DIR``: the command line of :func:`rths.figures.make_figures`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from ..errors import RthsError

DEFAULT_MAX_RUNS = 20  # rths.figures.DEFAULT_MAX_RUNS (a test checks they agree); the figures import late


def register(app: typer.Typer) -> None:
    """Add ``plot`` to a typer app."""

    @app.command("plot")
    def plot(
        results_dir: Annotated[Path, typer.Argument(help="a study's results folder, or a root holding several",
                                                    show_default=False)],
        out: Annotated[Path | None, typer.Option(
            "--out", help="figure folder (default RESULTS_DIR/<study>/figures/)", show_default=False)] = None,
        max_runs: Annotated[int, typer.Option("--max-runs", min=0, help="at most this many runs' histories "
                                              "plotted per study")] = DEFAULT_MAX_RUNS,
    ):
        """PNG figures of a results folder: tracking, D-M, x-hat, hysteresis, J bars, Bode."""
        from ..figures import make_figures

        try:
            paths = make_figures(results_dir, out, max_runs)
        except RthsError as exc:
            typer.echo(str(exc), err=True)
            raise typer.Exit(code=2) from None
        for p in paths:
            typer.echo(str(p))
        if not paths:
            typer.echo(f"{results_dir}: nothing to plot", err=True)
