"""Command line: ``rths run``, ``rths validate``. Thin: each command calls one worker."""

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from . import __version__
from .commands import cache as _cache
from .commands import check as _check
from .commands import examples as _examples
from .commands import measured as _measured
from .commands import plots as _plots
from .commands import records as _records
from .commands import report as _report
from .commands import schema as _schema
from .commands import tune as _tune
from .commands.loading import check_out as _check_out
from .commands.loading import load as _load
from .commands.output import DataOutput, check_format
from .commands.output import console as wide_console
from .errors import RthsError
from .results.layout import SELECTION_FILE
from .status import RunStatus

_AS_COMMAND = False  # set by main(): the process is the ``rths`` command (rths.run.engine)

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="Design, compare and regression-test RTHS tracking controllers.")

ConfigArg = Annotated[Path, typer.Argument(help="study config (YAML), or example:NAME (rths examples)",
                                           show_default=False)]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", help="override a config value: dotted.key=value (repeatable); in a file with studies:, "
                  "NAME.dotted.key=value sets study NAME's only")]
StudyOpt = Annotated[list[str] | None, typer.Option(
    "--study", help="only this study of the file, and the studies it reads from (repeatable)")]
OnlyOpt = Annotated[list[str] | None, typer.Option(
    "--only", help="keep only these entries of a mapping: KEY=NAME[,NAME...], e.g. controllers=im,proposed "
                   "or NAME.vrths.records=el_centro (repeatable)")]


def _fmt(v, digits=3):
    try:
        if v != v:  # NaN
            return "-"
        return f"{v:.{digits}f}"
    except (TypeError, ValueError):
        return str(v)


FLOOR1_COLUMNS = ("j4_nrms_floor1_pct", "j5_peak_floor1_pct", "j7_peak_floor1_pct")


def _floor1_columns(df):
    # the floor-1 global indicators when the study has vRTHS runs
    # (the floor-1 peak is J7 in the seed profile, J5 in the benchmark's silva2020 profile)
    return [c for c in FLOOR1_COLUMNS if c in df.columns and (c != "j5_peak_floor1_pct" or df[c].notna().any())]


def _shown(df, axes):
    """The indicator table's rows as ``rths run`` prints them, for ``--format csv|json``: its
    columns under their Parquet names (run_id and study first), every row, every digit."""
    cols = ["run_id", "study", "signal", "controller", *axes, "status", "j1_delay_ms", "j2_nrms_pct",
            "j3_peak_pct", *_floor1_columns(df)]
    return df[[c for c in dict.fromkeys(cols) if c in df.columns]]


def _summary(df, axes, console):
    table = Table(title="indicators", show_lines=False)
    globals_ = _floor1_columns(df)
    heads = {"j4_nrms_floor1_pct": "J4 [%]", "j5_peak_floor1_pct": "J5 [%]", "j7_peak_floor1_pct": "J7 [%]"}
    for col in ["signal", "controller", *axes, "status", "J1 [ms]", "J2 [%]", "J3 [%]", *[heads[c] for c in globals_]]:
        table.add_column(escape(col), justify="right" if col.startswith("J") else "left", no_wrap=True)
    for _, r in df.iterrows():
        table.add_row(str(r["signal"]), str(r["controller"]), *[_fmt(r[a]) for a in axes], str(r["status"]),
                      _fmt(r["j1_delay_ms"], 2), _fmt(r["j2_nrms_pct"]), _fmt(r["j3_peak_pct"]),
                      *[_fmt(r[c]) for c in globals_])
    console.print(table)


@app.command()
def run(
    config: ConfigArg,
    out: Annotated[Path, typer.Option("--out", help="results root; the study writes DIR/<study>/")] = Path("results"),
    jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="worker processes (spawn)")] = 1,
    set_: SetOpt = None,
    study_: StudyOpt = None,
    only_: OnlyOpt = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar or summary")] = False,
    executor: Annotated[str, typer.Option("--executor", help="auto | serial | processes | dask")] = "auto",
    scheduler: Annotated[str | None, typer.Option("--scheduler", help="Dask scheduler address")] = None,
    local_workers: Annotated[int | None, typer.Option(
        "--local-workers", min=1, help="start a Dask LocalCluster of N workers on 127.0.0.1")] = None,
    fresh: Annotated[bool, typer.Option("--fresh", help="recompute every run, whatever is stored")] = False,
    capacity_ok: Annotated[bool, typer.Option(
        "--capacity-ok", help="runs that ended at the actuator's capacity (force_capacity, stroke_capacity, "
                              "velocity_capacity) do not make the exit code 1 (they are counted all the "
                              "same)")] = False,
    format_: Annotated[str, typer.Option(
        "--format", help="table (rich, default) | csv | json: the indicator table's rows on stdout, every "
                         "row and digit; progress, summaries and the last lines on stderr")] = "table",
):
    """Run the studies of a config and write DIR/<study>/; a stored run is reused only if the
    same parameters and code computed it.

    The last line of each study counts reused, computed, recomputed (stale) and failed runs
    (with --fresh: computed fresh).

    A file with several studies (``studies:``) runs them in order, so that a study can use an
    earlier one's results (``{from: study:NAME}``); ``--study NAME`` runs that one (and the ones
    it reads from), ``--set NAME.key=value`` sets its value only, ``--only KEY=NAME,...`` keeps
    only those entries of a mapping (README, "Config reference").

    Exit code: 0 when every run of the invocation ended ok; 1 when any did not (error, diverged,
    or at the actuator's capacity unless --capacity-ok), or an identification fit is not usable,
    or a tune study's best trial has runs not ok; 2 on bad input (the config, --out, a block),
    with nothing run; 130 when interrupted. Every run runs whatever the others do.
    """
    if executor not in ("auto", "serial", "processes", "dask"):
        typer.echo(f"--executor: expected auto, serial, processes or dask, found {executor!r}", err=True)
        raise typer.Exit(code=2)
    if executor != "dask" and (scheduler or local_workers):
        typer.echo("--scheduler and --local-workers need --executor dask", err=True)
        raise typer.Exit(code=2)
    if executor == "dask" and scheduler and local_workers:
        typer.echo("--executor dask: give --scheduler ADDRESS or --local-workers N, not both", err=True)
        raise typer.Exit(code=2)
    data = DataOutput(check_format(format_))
    exec_opts = {"executor": executor, "scheduler": scheduler, "local_workers": local_workers, "fresh": fresh}
    studies = _load(config, set_, out, studies=study_, cuts=only_)
    if _AS_COMMAND:  # before any kernel is imported; a library caller keeps its engine
        from .run.engine import choose_engine

        choose_engine(studies)
    _check_out(out, studies)
    pool = None
    from .study.kinds import KINDS

    if jobs > 1 and executor in ("auto", "processes") and sum(KINDS[s.kind].runs_study for s in studies) > 1:
        from .run.executors import process_pool

        pool = process_pool(jobs)  # one pool for every study of the file: its start-up is paid once
        exec_opts = dict(exec_opts, executor="processes", pool=pool)
    counts, problems = [], []  # every run study's RunCounts; what else did not end ok (fits, tune studies)
    try:
        data.start()  # --format csv|json: stdout holds the rows alone, the rest goes to stderr
        for study in studies:
            if study.deferred:  # its references to earlier studies can be read now
                study = _load(config, set_, out, only=study.index, studies=study_, cuts=only_)[0]
            # each kind executes through its registered object (rths.study.kinds); what is
            # printed of it is the command line's: the fits, the tune's trials, or the runs' table
            if study.kind == "identify":
                problems += _identify(study, out, quiet)
            elif study.kind == "tune":
                from .commands.tune import tune_one

                problems += [p for p in [tune_one(study, out, jobs, quiet, fresh)] if p]
            else:
                counts.append(_run_one(study, out, jobs, quiet, exec_opts, data))
        failed = _closing(studies, counts, problems, capacity_ok)
        data.stop()
        data.emit()
    except KeyboardInterrupt:
        typer.echo(f"interrupted: every finished run is stored under {out}; the same command resumes", err=True)
        raise typer.Exit(code=130) from None
    finally:
        data.stop()
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    if failed:
        raise typer.Exit(code=1)


def _closing(studies, counts, problems, capacity_ok=False) -> bool:
    """Print the invocation's last line when it ran several studies (the runs of all, counted as
    each study's line counts them, then what else did not end ok); whether the exit code is 1."""
    from .run.study import RunCounts

    if len(studies) > 1:
        total = sum(counts, RunCounts())
        wide_console().print(total.line(f"{len(studies)} studies") + "".join(f"; {p}" for p in problems),
                             markup=False, highlight=False)
    return bool(problems) or any(c.not_ok(capacity=not capacity_ok) for c in counts)


MAX_FAILED_SHOWN = 50  # runs not ok printed one per line (a Monte Carlo study may have thousands)


def _run_one(study, out, jobs, quiet, exec_opts=None, data=None):
    from .results.tables import summarize
    from .study.kinds import KINDS

    run_study = KINDS[study.kind].execute  # the runs, and what the kind writes of them
    exec_opts = exec_opts or {}
    err = Console(stderr=True)
    out_console = wide_console()  # not a terminal: every column, never cut at 80
    if quiet:
        outcome = run_study(study, out, jobs, **exec_opts)
    else:
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                      TimeElapsedColumn(), console=err, transient=False) as bar:
            task = bar.add_task(study.name, total=len(study.runs))

            def progress(done, total, row):
                bar.update(task, completed=done)

            outcome = run_study(study, out, jobs, progress, **exec_opts)
    df, counts = outcome.table, outcome.counts
    failed = df[df["status"] != RunStatus.OK]
    axes = study.config.axes
    if data is not None:
        data.add(_shown(df, axes))
    if not quiet:
        if len(df) <= 40 and not (data is not None and data.wanted):  # --format csv|json: those rows are the data
            _summary(df, axes, out_console)
        c = study.config
        from .results.paired import sample_columns, trials_of

        sampled = {*sample_columns(c), *(c.sensitivity.params if study.kind == "sensitivity" else ())}
        shown = [a for a in axes if a not in sampled]  # over the plant samples, not per sample
        frame = df
        if c.perturb is not None and c.perturb.include_nominal:  # the nominal trial apart from the draws
            frame, shown = df.assign(trials=trials_of(df)), [*shown, "trials"]
        summary = summarize(frame, shown)
        if (summary["n_runs"] > 1).any():
            _grouped(summary, shown, out_console)
        out_console.print(f"{len(df)} runs, {len(failed)} not ok -> {out / study.name / 'indicators.parquet'}",
                          markup=False, highlight=False)
        from .commands.robust_view import print_paired, print_sensitivity

        print_paired(out / study.name, out_console)
        print_sensitivity(out / study.name, out_console)
        sel = out / study.name / SELECTION_FILE
        if study.config.select is not None and sel.is_file():
            import json

            s = json.loads(sel.read_text())
            out_console.print(f"selected ({s['metric']} smallest, {s['value']:.4g}): "
                              + ", ".join(f"{k} = {v}" for k, v in s["axes"].items()), markup=False, highlight=False)
    for _, r in failed.head(MAX_FAILED_SHOWN).iterrows():
        err.print(f"run {r['run_id']} ({r['signal']}, {r['controller']}): {r['status']}: {r['message']}",
                  markup=False, highlight=False)
    if len(failed) > MAX_FAILED_SHOWN:
        err.print(f"... and {len(failed) - MAX_FAILED_SHOWN} more runs not ok (status and message in "
                  f"{out / study.name / 'indicators.parquet'})", markup=False, highlight=False)
    for path in counts.unreadable:
        err.print(f"{path}: unreadable or failed its checksum; recomputed", markup=False, highlight=False)
    out_console.print(counts.line(study.name), markup=False, highlight=False)
    return counts


def _grouped(summary, axes, console):
    table = Table(title="mean (standard deviation) over signals and records, ok runs")
    metrics = [("j1_delay_ms", "J1 [ms]", 2), ("j2_nrms_pct", "J2 [%]", 3), ("j3_peak_pct", "J3 [%]", 3),
               ("j4_nrms_floor1_pct", "J4 [%]", 3), ("j5_peak_floor1_pct", "J5 [%]", 3),
               ("j7_peak_floor1_pct", "J7 [%]", 3)]
    metrics = [m for m in metrics if f"{m[0]}_mean" in summary.columns]
    for col in ["controller", *axes, "ok", *[m[1] for m in metrics]]:
        table.add_column(escape(col), justify="right" if col.startswith("J") else "left", no_wrap=True)
    for _, r in summary.iterrows():
        table.add_row(str(r["controller"]), *[_fmt(r[a]) for a in axes], f"{r['n_ok']}/{r['n_runs']}",
                      *[f"{_fmt(r[m + '_mean'], d)} ({_fmt(r[m + '_std'], d)})" for m, _, d in metrics])
    console.print(table)


def _identify(study, out, quiet):
    """Run an identification study and print its fits; returns what did not end ok (a fit that
    is not usable: ``["NAME: order 4 unstable (not usable)"]``), printed last."""
    from .identification.results import USABLE
    from .study.kinds import KINDS

    console = wide_console()
    ident = study.config.identification
    if not quiet:
        what = f"measured data {ident.data.path}" if ident.data is not None else "open-loop chirp"
        Console(stderr=True).print(f"identifying {study.name}: {what}, fits of orders "
                                   f"{ident.orders}", markup=False, highlight=False)
    try:
        fits, summary = KINDS["identify"].execute(study, out)
    except RthsError as exc:  # a measured file that cannot be read
        typer.echo(str(exc), err=True)
        raise typer.Exit(code=2) from None
    bad = [f for f in fits if f.status not in USABLE]
    problems = [f"{study.name}: {len(fits)} fits, " + ", ".join(f"order {f.order} {f.status}" for f in bad)
                + " (not usable)"] if bad else []
    if not quiet:
        _print_identification(study, out, fits, summary, console)
    for problem in problems:
        console.print(problem, markup=False, highlight=False)
    return problems


def _print_identification(study, out, fits, summary, console):
    table = Table(title="nominal models  G0 = b0 / (s^n + ... + a0)")
    for col in ["order", "b0", "denominator", "fit %", "FRF err %", "status"]:
        table.add_column(col, no_wrap=col != "denominator")
    for f in fits:
        table.add_row(str(f.order), f"{f.numerator[0]:.5g}" if f.numerator else "-",
                      ", ".join(f"{c:.5g}" for c in f.denominator) or "-", _fmt(f.fit_pct, 2),
                      _fmt(f.frf_error_pct, 2), f.status)
    console.print(table)
    for f in fits:
        if f.message:
            console.print(f"order {f.order}: {f.status}: {f.message}", markup=False, highlight=False)
    s = summary

    def vec(v):
        return "-" if v is None else "[" + ", ".join(f"{x:.4g}" for x in v) + "]"

    if "input_delay_samples" in s:  # measured data
        console.print(f"input delay removed before the fits: {s['input_delay_samples']} samples "
                      f"({s['input_delay_ms']:.2f} ms, {s['input_delay_estimate']}); "
                      f"record J1 {s['delay_xcorr_ms']:.2f} ms "
                      f"(refined {s['delay_xcorr_refined_ms']:.2f} ms); fits at {s['fit_sample_rate_hz']:g} Hz"
                      + ("" if s["fit_sample_rate_hz"] == study.config.sample_rate_hz else
                         f" (not the study's {study.config.sample_rate_hz:g} Hz: x0 and theta0 are per sample of "
                         f"{s['fit_sample_rate_hz']:g} Hz; set data.resample_hz)"), markup=False, highlight=False)
    console.print(f"delay at {s.get('delay_frequency_hz', 2.0):g} Hz (J1): {s['delay_2hz_ms']:.2f} ms "
                  f"(refined {s['delay_2hz_refined_ms']:.2f} ms)\n"
                  f"x0 (G0,{s['x0_nominal_order']}): LS {vec(s['x0_ls'])}, one KF pass {vec(s['x0_kf'])}\n"
                  f"KF-ADC theta0: {vec(s['kfadc_theta0'])}\n"
                  f"-> {out / study.name}", markup=False, highlight=False)


@app.command()
def identify(
    config: ConfigArg,
    out: Annotated[Path, typer.Option("--out", help="results root; the study writes DIR/<study>/")] = Path("results"),
    set_: SetOpt = None,
    study_: Annotated[str | None, typer.Option(
        "--study", help="the identification study of a multi-study file")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no summary")] = False,
):
    """Identify the plant: nominal models of order 1-4, the 2 Hz delay, x0 and KF-ADC theta0.

    Exit code: 0; 1 when a fit asked for is not usable (a status other than ok or weak: a study that
    takes that order is refused), its orders and statuses in the last line; 2 on bad input."""
    studies = _load(config, set_, out, studies=[study_] if study_ else None)
    if len(studies) != 1:
        typer.echo(f"{config}: expected one identification study, found {len(studies)} studies "
                   f"(name one with --study NAME, or use `rths run` for a multi-study file)", err=True)
        raise typer.Exit(code=2)
    study = studies[0]
    if study.kind != "identify":
        typer.echo(f"{config}: kind: expected identify for `rths identify`, found {study.kind!r} "
                   f"(use `rths run`)", err=True)
        raise typer.Exit(code=2)
    if _identify(study, out, quiet):  # a fit that is not usable
        raise typer.Exit(code=1)


@app.command()
def validate(config: ConfigArg, set_: SetOpt = None, study_: StudyOpt = None, only_: OnlyOpt = None):
    """Check a config and list the runs it expands to; runs nothing.

    A user's block is checked too: its functions' source when the config is loaded, and, for
    each composition of blocks of the study that holds one, its per-tick functions compiled on
    the types of the composition's first run (docs/extending.md). Exit 2 on any problem, each
    named at the block's file and line.
    """
    from .run.block_check import check_study_blocks

    problems = []
    for study in _load(config, set_, studies=study_, cuts=only_, verb="validating"):
        found = check_study_blocks(study)
        if not found:  # a study whose blocks do not compile is not said to be valid
            _validate_one(config, study)
        problems += found
    for problem in problems:
        typer.echo(problem, err=True)
    if problems:
        n = len(problems)
        typer.echo(f"{config}: {n} problem{'s' if n != 1 else ''} in its blocks; nothing was run", err=True)
        raise typer.Exit(code=2)


def _validate_one(config, study):
    from .study.kinds import KINDS

    for line in KINDS[study.kind].describe(study, str(config)):
        typer.echo(line)


@app.command()
def version():
    """Print the rths version."""
    typer.echo(__version__)


# commands that live in their own modules
for _module in (_plots, _report, _check, _measured, _examples, _records, _schema, _tune, _cache):
    _module.register(app)


def main():
    """The ``rths`` command (``python -m rths``): the app, in a process of its own.

    When the command is done and nothing runs beside it, the process leaves without the
    interpreter's teardown of every loaded module (pandas, pyarrow, pydantic, ...), which takes
    0.15-0.2 s and does nothing for the results: every file is written and closed by then, and
    the exit handlers (temporary folders, logging) run first. With another thread or a child
    process still alive, it exits the usual way.
    """
    global _AS_COMMAND
    _AS_COMMAND = True
    try:
        app()
        code = 0
    except SystemExit as exc:
        code = exc.code
    import atexit
    import os
    import threading

    mp = sys.modules.get("multiprocessing")
    if threading.active_count() > 1 or (mp is not None and mp.active_children()):
        sys.exit(code)
    if code is not None and not isinstance(code, int):
        print(code, file=sys.stderr)
        code = 1
    atexit._run_exitfuncs()  # what a normal exit runs, then no module teardown
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
