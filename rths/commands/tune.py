"""``rths tune CONFIG``: robust calibration of a controller's parameters (``kind: tune``,
:mod:`rths.robust.tune`), with a progress bar over the trials and the runs of the current one."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer


def _fmt(v, digits=4):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float):
        return "inf" if math.isinf(v) else f"{v:.{digits}g}"
    return str(v)


def _ci(rec):
    return f"{_fmt(rec['objective'])} [{_fmt(rec['objective_lo'])}, {_fmt(rec['objective_hi'])}]"


def tune_one(study, out: Path, jobs: int = 1, quiet: bool = False, fresh: bool = False):
    """Run or resume one tune study and print its result (the worker is :func:`rths.robust.tune.run_tune`); returns
    what did not end ok (no trial with a finite objective, or a best trial with runs not ok: the
    parameters it selects fail runs), also said in the last line, else None."""
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ..study.kinds import KINDS

    def run_tune(study, out, jobs, progress, fresh):
        return KINDS["tune"].execute(study, out, jobs, progress, fresh=fresh)

    tune = study.config.tune
    from .output import console as wide_console

    err, console = Console(stderr=True), wide_console()  # not a terminal: no line wrapped at 80
    total = tune.optimiser.trials + (1 if tune.baseline else 0)
    if quiet:
        outcome = run_tune(study, out, jobs, None, fresh)
    else:
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                      TextColumn("{task.fields[info]}"), TimeElapsedColumn(), console=err) as bar:
            trials = bar.add_task(f"{study.name} trials", total=total, info="")
            runs = bar.add_task("runs", total=1, info="")
            best = [math.inf]

            def progress(kind, info):
                if kind == "trial":
                    label = "baseline" if info["number"] < 0 else f"trial {info['number']}"
                    bar.update(runs, completed=0, description=f"{label} runs",
                               info=", ".join(f"{k}={_fmt(v)}" for k, v in info["params"].items()))
                elif kind == "runs":
                    bar.update(runs, completed=info["done"], total=max(info["total"], 1))
                else:
                    if info["role"] == "trial":
                        best[0] = min(best[0], info["objective"])
                    bar.update(trials, advance=1, info=f"best {_fmt(best[0])}")

            outcome = run_tune(study, out, jobs, progress, fresh)
    b = outcome.best
    if not quiet:
        failure = tune.objective.failure
        console.print(f"{study.name}: {tune.objective.describe()} of {tune.controller} "
                      f"(failure counts as {failure if failure == 'inf' else failure.penalty}), "
                      f"{int(tune.objective.level * 100)} % bootstrap interval over the plant samples",
                      markup=False, highlight=False)
        for label, rec in (("baseline (configured)", b.get("baseline")), ("best", b.get("best"))):
            if rec:
                console.print(f"  {label:22s} {_ci(rec)}  failed {rec['n_failed']}/{rec['n_runs']}  "
                              + ", ".join(f"{k} = {_fmt(v, 6)}" for k, v in rec["params"].items())
                              + ("" if rec["trial"] < 0 else f"  (trial {rec['trial']})"),
                              markup=False, highlight=False)
    problem = _not_ok(study.name, b)
    console.print(f"{study.name}: {b['trials']} trials" + (" + baseline" if tune.baseline else "")
                  + f": {outcome.replayed} read back, {outcome.computed} computed "
                  f"-> {out / study.name / 'trials.parquet'}, best.json" + (f"; {problem}" if problem else ""),
                  markup=False, highlight=False)
    return problem


def _not_ok(name, best):
    """What makes a tune study's exit code 1: a best trial (the parameters it selects) with runs
    that did not end ok, or none with a finite objective. Trials that fail are the search's results."""
    rec = best.get("best")
    if rec is None:
        return None
    if rec["status"] != "ok":
        return f"{name}: no trial has a finite objective (best trial {rec['trial']}: {rec['n_failed']} of " \
               f"{rec['n_runs']} runs not ok)"
    if rec["n_failed"]:
        return f"{name}: the best trial ({rec['trial']}) has {rec['n_failed']} of {rec['n_runs']} runs not ok"
    return None


def register(app: typer.Typer) -> None:
    """Add ``tune`` to a typer app."""

    @app.command("tune")
    def tune(
        config: Annotated[Path, typer.Argument(help="a config with a kind: tune study (or example:NAME)",
                                               show_default=False)],
        out: Annotated[Path, typer.Option(
            "--out", help="results root; the study writes DIR/<study>/")] = Path("results"),
        jobs: Annotated[int, typer.Option("--jobs", "-j", min=1, help="worker processes (spawn)")] = 1,
        set_: Annotated[list[str] | None, typer.Option("--set", help="override a config value: dotted.key=value; "
                                                                  "NAME.dotted.key=value: study NAME's only")] = None,
        study_: Annotated[list[str] | None, typer.Option(
            "--study", help="only this study of the file (and the ones it reads from; repeatable)")] = None,
        only_: Annotated[list[str] | None, typer.Option(
            "--only", help="keep only these entries of a mapping: KEY=NAME[,NAME...] (repeatable)")] = None,
        quiet: Annotated[bool, typer.Option("--quiet", "-q", help="no progress bar or summary")] = False,
        fresh: Annotated[bool, typer.Option(
            "--fresh", help="recompute every trial and run, whatever is stored")] = False,
    ):
        """Tune a controller's parameters robustly: a seeded optimiser minimises a statistic of an
        indicator over the study's records x plant samples x noise seeds; resumable; writes
        trials.parquet, best.json and selection.json.

        Exit code: 0; 1 when a study's best trial has runs that did not end ok, or no trial has a
        finite objective (said in its last line); 2 on bad input; 130 when interrupted."""
        from .loading import check_out as _check_out
        from .loading import load as _load

        studies = _load(config, set_, out, studies=study_, cuts=only_, verb="loading")
        tunes = [i for i, s in enumerate(studies) if s.kind == "tune"]
        if not tunes:
            typer.echo(f"{config}: expected a study with kind: tune, found "
                       f"{', '.join(repr(s.kind) for s in studies)} (use `rths run`)", err=True)
            raise typer.Exit(code=2)
        _check_out(out, studies)
        failed = None
        try:
            for i in tunes:
                study = studies[i]
                if study.deferred:
                    study = _load(config, set_, out, only=study.index, studies=study_, cuts=only_)[0]
                failed = tune_one(study, out, jobs, quiet, fresh) or failed
        except KeyboardInterrupt:
            typer.echo(f"interrupted: every finished trial and run is stored under {out}; the same command resumes",
                       err=True)
            raise typer.Exit(code=130) from None
        if failed:
            raise typer.Exit(code=1)
