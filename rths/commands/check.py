"""``rths check``: the command line of the regression check (the rules: :mod:`rths.results.check`)."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from ..model_base import DEFAULT_SAMPLE_RATE_HZ
from ..results.baseline import update_baseline
from ..results.check import (
    _PROBLEM,
    _RANK,
    CHANGED,
    DEFAULT_ATOL,
    DEFAULT_RTOL,
    J1_COLUMN,
    J1_SAMPLES,
    MAX_OFFENDERS,
    NAN,
    STATUS,
    TOLERANCE,
    CheckInputError,
    CheckReport,
    check_results,
    parse_tol,
)

# ----------------------------------------------------------------------------------------------
# command line


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return f"{v:.10g}"
    return str(v)


def _ratio(v):
    return "-" if v is None else ("inf" if math.isinf(v) else f"{v:.3g}")


def _console():
    from .output import console

    return console(highlight=False)  # CI logs, pipes: as wide as the table, nothing wrapped or cut


def print_report(report: CheckReport, console=None, limit=MAX_OFFENDERS):
    """The worst offenders (rich table), notes, and the closing line ``N passed, M failed``."""
    from rich.markup import escape
    from rich.table import Table

    console = console or _console()
    n_st = len(report.studies)
    fs = sorted({r.sample_rate_hz for r in report.runs}) or [DEFAULT_SAMPLE_RATE_HZ]
    j1 = ", ".join(f"{1000 * J1_SAMPLES / f:.4g} ms at {f:g} Hz" for f in fs)
    console.print(f"{report.results_dir} against baseline {report.baseline_dir}: {len(report.runs)} runs in "
                  f"{n_st} stud{'ies' if n_st != 1 else 'y'}; tolerances: {J1_COLUMN} one sample ({j1}), other "
                  f"indicators rtol {report.rtol:g}, atol {report.atol:g}"
                  + (", " + ", ".join(f"{k} rtol {r:g}" + (f" atol {a:g}" if a is not None else "")
                                      for k, (r, a) in report.tol.items()) if report.tol else ""),
                  markup=False)
    for note in report.notes:
        console.print(f"note: {note}", markup=False)
    bad = report.offenders(limit=None)
    if bad:
        table = Table(title=f"worst offenders ({min(len(bad), limit)} of {len(bad)} failed runs)")
        for col, kw in (("#", {"justify": "right"}), ("run_id", {"no_wrap": True}), ("run", {}),
                        ("problem", {"no_wrap": True}), ("column", {"no_wrap": True}),
                        ("baseline", {"justify": "right", "no_wrap": True}),
                        ("result", {"justify": "right", "no_wrap": True}),
                        ("dev/tol", {"justify": "right", "no_wrap": True}), ("detail", {})):
            table.add_column(col, **kw)
        for i, r in enumerate(bad[:limit], 1):
            w = r.worst
            if r.kind == STATUS:
                col, vb, vr, ratio = "status", r.baseline_status, r.status, "-"
            elif w is not None and r.kind in (TOLERANCE, NAN, CHANGED):
                col, vb, vr, ratio = w.column, _fmt(w.baseline), _fmt(w.result), _ratio(w.ratio)
            else:
                col, vb, vr, ratio = "-", "-", "-", "-"
            details = list(r.details)
            others = [c for c in r.failed_columns if w is None or c.column != w.column]
            if others and r.kind == CHANGED:
                details.append(f"{len(others)} more indicator{'s' if len(others) != 1 else ''} differ")
            elif others and r.kind != STATUS:
                details.append("also " + ", ".join(f"{c.column} ({_ratio(c.ratio)})" for c in others[:5])
                               + (" ..." if len(others) > 5 else ""))
            rid = r.run_id or r.baseline_run_id
            table.add_row(str(i), rid, escape(r.label), _PROBLEM[r.kind], escape(col), escape(str(vb)), escape(str(vr)),
                          ratio, escape("; ".join(details)))
        console.print(table)
        if len(bad) > limit:
            console.print(f"... and {len(bad) - limit} more failed runs", markup=False)
        counts: dict[str, int] = {}
        for r in bad:
            counts[r.kind] = counts.get(r.kind, 0) + 1
        console.print("failed: " + ", ".join(f"{n} {_PROBLEM[k]}" for k, n in
                                            sorted(counts.items(), key=lambda kv: _RANK[kv[0]])), markup=False)
    else:
        worst = max((r for r in report.runs if r.worst is not None), key=lambda r: r.score, default=None)
        if worst is not None:
            console.print(f"largest deviation: {_ratio(worst.score)} of tolerance ({worst.worst.column}, "
                          f"run {worst.run_id}, {worst.label})", markup=False)
    typer.echo(report.closing_line())


def register(app: typer.Typer):
    """Add ``check`` to a typer app (the main CLI wires it with ``register(app)``)."""

    @app.command("check")
    def check(
        results_dir: Annotated[Path, typer.Argument(help="results: a study folder or a root of study folders",
                                                    show_default=False)],
        baseline: Annotated[Path, typer.Option("--baseline", help="baseline: a study folder or a root, or "
                                               "example:baseline (the stored results of `rths run example:baseline`, "
                                               "shipped with rths)", show_default=False)],
        rtol: Annotated[float | None, typer.Option("--rtol", help=f"relative tolerance, every indicator "
                                                      f"but J1 (default {DEFAULT_RTOL:g})", show_default=False)] = None,
        atol: Annotated[float | None, typer.Option("--atol", help=f"absolute tolerance, every indicator "
                                                      f"but J1 (default {DEFAULT_ATOL:g})", show_default=False)] = None,
        tol: Annotated[list[str] | None, typer.Option("--tol", help="per column: COLUMN=RTOL[,ATOL], COLUMN "
                                                         "may be a pattern (j4*); repeatable; J1 too")] = None,
        update: Annotated[bool, typer.Option("--update", help="store the results as the baseline (on purpose) "
                                             "and exit 0")] = False,
    ):
        """Compare results with a stored baseline: exit 0 when every run passes, 1 on a regression, 2 on bad input.

        Runs are matched on their parameters (run_id, then the identifying columns: such a pair is 'parameters changed'); every indicator is compared within its tolerance (J1: one controller sample). The last line is `N passed, M failed`.
        """  # noqa: E501 - one line: typer's rich help keeps a paragraph's line breaks
        from ..bundled import is_example, resolve_baseline
        from ..errors import ConfigError

        if update and is_example(baseline):
            typer.echo(f"--baseline {baseline} --update: the baselines shipped with rths are not rewritten from the "
                       f"command line; give the folder (in a clone: rths/data/baselines/"
                       f"{str(baseline).split(':', 1)[1]})", err=True)
            raise typer.Exit(code=2)
        try:
            baseline = resolve_baseline(baseline)
        except ConfigError as exc:
            for loc, msg in exc.issues:
                typer.echo(f"{loc}: {msg}", err=True)
            raise typer.Exit(code=2) from None
        if update:
            try:
                written = update_baseline(results_dir, baseline)
            except CheckInputError as exc:
                typer.echo(str(exc), err=True)
                raise typer.Exit(code=2) from None
            console = _console()
            for name, dst, files in written:
                runs = sum(1 for f in files if f.parent.name == "runs")
                names = ", ".join(f.name for f in files if f.parent.name != "runs")
                console.print(f"wrote {dst}: {names} and {runs} run file{'s' if runs != 1 else ''} (study {name})",
                              markup=False)
            typer.echo(f"baseline updated: {len(written)} stud{'ies' if len(written) != 1 else 'y'} -> {baseline}")
            return
        for name, v in (("--rtol", rtol), ("--atol", atol)):
            if v is not None and not (v >= 0 and math.isfinite(v)):
                typer.echo(f"{name}: expected a finite number >= 0, found {v}", err=True)
                raise typer.Exit(code=2)
        try:
            per_col = parse_tol(tol)
            report = check_results(results_dir, baseline, rtol, atol, per_col)
        except (CheckInputError, ValueError) as exc:
            typer.echo(str(exc), err=True)
            raise typer.Exit(code=2) from None
        print_report(report)
        raise typer.Exit(code=0 if report.ok else 1)

    return check


if __name__ == "__main__":  # pragma: no cover - `python -m rths.commands.check RESULTS --baseline B`
    _app = typer.Typer(add_completion=False)
    register(_app)
    sys.exit(_app())
