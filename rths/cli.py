"""Command line: ``rths run``, ``rths validate``. Thin: each command calls one worker."""

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.markup import escape
from rich.table import Table

from . import __version__
from .errors import ConfigError, RthsError

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Design, compare and regression-test RTHS tracking controllers.")

ConfigArg = Annotated[Path, typer.Argument(help="study config (YAML)", show_default=False)]
SetOpt = Annotated[Optional[list[str]], typer.Option("--set", help="override a config value: dotted.key=value (repeatable)")]


def _load(config: Path, overrides):
    from .config import load_study

    try:
        return load_study(config, overrides or [])
    except ConfigError as exc:
        for loc, msg in exc.issues:
            typer.echo(f"{loc}: {msg}" if loc else msg, err=True)
        n = len(exc.issues)
        typer.echo(f"{config}: {n} problem{'s' if n != 1 else ''}; nothing was run", err=True)
        raise typer.Exit(code=2) from None
    except RthsError as exc:
        typer.echo(str(exc), err=True)
        raise typer.Exit(code=2) from None


def _fmt(v, digits=3):
    try:
        if v != v:  # NaN
            return "-"
        return f"{v:.{digits}f}"
    except (TypeError, ValueError):
        return str(v)


def _summary(df, axes, console):
    table = Table(title="indicators", show_lines=False)
    for col in ["signal", "controller", *axes, "status", "J1 [ms]", "J2 [%]", "J3 [%]"]:
        table.add_column(escape(col), justify="right" if col.startswith("J") else "left", no_wrap=True)
    for _, r in df.iterrows():
        table.add_row(str(r["signal"]), str(r["controller"]), *[_fmt(r[a]) for a in axes], str(r["status"]),
                      _fmt(r["j1_delay_ms"], 2), _fmt(r["j2_nrms_pct"]), _fmt(r["j3_peak_pct"]))
    console.print(table)


@app.command()
def run(
    config: ConfigArg,
    out: Annotated[Path, typer.Option("--out", help="results root; the study writes DIR/<study>/")] = Path("results"),
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="worker processes (spawn)")] = 1,
    set_: SetOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar or summary")] = False,
):
    """Run a study: every missing run is simulated, then DIR/<study>/indicators.parquet is written."""
    from .runner import run_study

    study = _load(config, set_)
    err = Console(stderr=True)
    out_console = Console()
    if quiet:
        df = run_study(study, out, jobs)
    else:
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                      TimeElapsedColumn(), console=err, transient=False) as bar:
            task = bar.add_task(study.name, total=len(study.runs))

            def progress(done, total, row):
                bar.update(task, completed=done)

            df = run_study(study, out, jobs, progress)
    failed = df[df["status"] != "ok"]
    if not quiet:
        _summary(df, list(study.config.sweep), out_console)
        out_console.print(f"{len(df)} runs, {len(failed)} not ok -> {out / study.name / 'indicators.parquet'}",
                          markup=False, highlight=False)
    for _, r in failed.iterrows():
        err.print(f"run {r['run_id']} ({r['signal']}, {r['controller']}): {r['status']}: {r['message']}",
                  markup=False, highlight=False)


@app.command()
def validate(config: ConfigArg, set_: SetOpt = None):
    """Check a config and list the runs it expands to; runs nothing."""
    study = _load(config, set_)
    c = study.config
    console = Console()
    console.print(f"{config}: study {c.study!r} is valid: {len(study.runs)} runs "
                  f"({len(c.signals)} signals x {len(c.controllers)} controllers"
                  + (f" x sweep {' x '.join(f'{k}[{len(v)}]' for k, v in c.sweep.items())}" if c.sweep else "")
                  + f"), f_s = {c.sample_rate_hz:g} Hz, {c.substeps} RK4 sub-steps per tick",
                  markup=False, highlight=False)


@app.command()
def version():
    """Print the rths version."""
    typer.echo(__version__)


def main():  # pragma: no cover
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
