"""``rths evaluate``, ``rths replay``, ``rths fit-damper``: commands on a lab's measured files.

Thin: each command gathers its flags into the dotted keys of its config
(:mod:`rths.commands.measured_settings`), calls one worker of :mod:`rths.measured` and prints a table.
Bad input (a config, a flag, a file) is reported as ``FILE:LINE: ...`` with exit code 2.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, NoReturn

import typer

from ..errors import ConfigError, RthsError
from ..status import RunStatus
from .output import DataOutput, check_format, console

FilesArg = Annotated[list[Path], typer.Argument(help="measured files (CSV / text, .mat, .parquet)", show_default=False)]
ConfigOpt = Annotated[Path | None, typer.Option("--config", "-c", help="settings (YAML); flags win over it",
                                                   show_default=False)]
OutOpt = Annotated[Path, typer.Option("--out", help="results root; writes DIR/<name>/")]
NameOpt = Annotated[str | None, typer.Option("--name", help="results folder name (the config's `study`)",
                                                show_default=False)]
ColumnOpt = Annotated[list[str] | None, typer.Option(
    "--column", help="ROLE=NAME (or ROLE=NUMBER): time, desired, command, measured, force, ns_floor<l>, "
                     "ref_floor<l>; repeatable")]
UnitsOpt = Annotated[str | None, typer.Option("--units", help="displacement unit: m or mm (default: from the "
                                                                 "file's header)", show_default=False)]
ForceUnitsOpt = Annotated[str | None, typer.Option("--force-units", help="N or kN", show_default=False)]
TimeUnitsOpt = Annotated[str | None, typer.Option("--time-units", help="s or ms", show_default=False)]
RateOpt = Annotated[float | None, typer.Option("--sample-rate", help="the files' sample rate [Hz] (default: "
                                                                        "header or time column)", show_default=False)]
ResampleOpt = Annotated[float | None, typer.Option("--resample", help="resample the files to this rate [Hz]",
                                                      show_default=False)]
SetOpt = Annotated[list[str] | None, typer.Option("--set", help="any config key: dotted.key=value (repeatable)")]
QuietOpt = Annotated[bool, typer.Option("--quiet", "-q", help="no table")]


def _data_flags(column, units, force_units, time_units, sample_rate, resample, prefix=("data",)):
    flags = []
    for item in column or []:
        if "=" not in item:
            _fail([("--column " + item, "expected ROLE=NAME")])
        role, name = (s.strip() for s in item.split("=", 1))
        value = int(name) if name.isdigit() else name
        flags.append(((*prefix, "columns", role), value, f"--column {role}"))
    for key, value, flag in (("units", units, "--units"), ("force_units", force_units, "--force-units"),
                             ("time_units", time_units, "--time-units"),
                             ("sample_rate_hz", sample_rate, "--sample-rate"), ("resample_hz", resample, "--resample")):
        if value is not None:
            flags.append(((*prefix, key), value, flag))
    return flags


def _fail(issues: Iterable[tuple[str | None, str]]) -> NoReturn:
    for loc, msg in issues:
        typer.echo(f"{loc}: {msg}" if loc else msg, err=True)
    raise typer.Exit(code=2)


def _load(model, config, flags, sets):
    from .measured_settings import load_settings

    try:
        return load_settings(model, config, flags, sets or [])
    except ConfigError as exc:
        _fail(exc.issues)


def _fmt(v, digits=3):
    try:
        return "-" if v != v else f"{v:.{digits}f}"
    except (TypeError, ValueError):
        return str(v)


def _table(title, columns, rows):
    from rich.markup import escape
    from rich.table import Table

    t = Table(title=title)
    for c in columns:
        t.add_column(escape(c), justify="left" if c in ("file", "signal", "profile", "current [A]") else "right",
                     no_wrap=True)
    for r in rows:
        t.add_row(*[escape(str(x)) for x in r])
    console(highlight=False).print(t)  # logs and pipes: as wide as the table, no truncated cells


def register(app: typer.Typer) -> None:
    """Add ``evaluate``, ``replay`` and ``fit-damper`` to a typer app."""
    _register_damper(app)

    @app.command("evaluate")
    def evaluate(files: FilesArg, config: ConfigOpt = None, out: OutOpt = Path("results"), name: NameOpt = None,
                 column: ColumnOpt = None, units: UnitsOpt = None, force_units: ForceUnitsOpt = None,
                 time_units: TimeUnitsOpt = None, sample_rate: RateOpt = None, resample: ResampleOpt = None,
                 profile: Annotated[list[str] | None, typer.Option(
                     "--profile", help="seed and/or silva2020 (repeatable; default both)")] = None,
                 set_: SetOpt = None, quiet: QuietOpt = False,
                 format_: Annotated[str, typer.Option(
                     "--format", help="table (rich, default) | csv | json: the table's rows on stdout, every "
                                      "digit; the other lines on stderr")] = "table"):
        """Indicators of measured tests (J1-J9, ATE, both profiles) as a simulation's indicator table.

        Writes DIR/<name>/indicators.parquet (one row per file and profile, the profile in the column
        indicators.profile), summary.parquet, runs/ and histories/, so that `rths check`, `rths plot` and
        `rths report` work on tests.
        """
        from ..measured.evaluate import EvaluateConfig, evaluate_files

        data = DataOutput(check_format(format_))
        flags = _data_flags(column, units, force_units, time_units, sample_rate, resample)
        if name is not None:
            flags.append((("study",), name, "--name"))
        if profile:
            flags.append((("indicators", "profiles"), list(profile), "--profile"))
        cfg, base = _load(EvaluateConfig, config, flags, set_)
        try:
            df = evaluate_files(files, cfg, out, source=str(config) if config else "command line")
        except RthsError as exc:
            _fail([(None, str(exc))])
        floors = [c for c in ("j4_nrms_floor1_pct", "j5_peak_floor1_pct", "j7_peak_floor1_pct")
                  if c in df.columns and df[c].notna().any()]
        done = (f"{len(files)} file{'s' if len(files) != 1 else ''}, {len(df)} rows -> "
                f"{Path(out) / cfg.study / 'indicators.parquet'}")
        if data.wanted:  # the table's rows under their Parquet names, with every digit; the rest on stderr
            shown = ["run_id", "study", "signal", "indicators.profile", "j1_delay_ms", "j2_nrms_pct", "j3_peak_pct",
                     "ate_max_mm", "ate_mean_mm", *floors]
            data.add(df[[c for c in shown if c in df.columns]])
            data.emit()
            if not quiet:
                typer.echo(done, err=True)
            return
        if quiet:
            return
        rows = [[r["signal"], r["indicators.profile"], _fmt(r["j1_delay_ms"], 2), _fmt(r["j2_nrms_pct"]),
                 _fmt(r["j3_peak_pct"]), _fmt(r["ate_max_mm"], 4), _fmt(r["ate_mean_mm"], 4),
                 *[_fmt(r[c]) for c in floors]]
                for _, r in df.iterrows()]
        _table("indicators of the measured tests", ["signal", "profile", "J1 [ms]", "J2 [%]", "J3 [%]", "ATE max [mm]",
                                                    "ATE mean [mm]",
                                                    *[c.split("_")[0].upper() + " [%]" for c in floors]],
               rows)
        typer.echo(done)

    @app.command("replay")
    def replay_cmd(files: FilesArg, config: ConfigOpt = None, out: OutOpt = Path("results"), name: NameOpt = None,
                   study: Annotated[Path | None, typer.Option(
                       "--study", help="take the plant (and its RK4 step) from this study config's plant: section "
                                   "(a file or example:NAME)",
                       show_default=False)] = None,
                   study_name: Annotated[str | None, typer.Option(
                       "--study-name", help="which study of a multi-study --study file", show_default=False)] = None,
                   substeps: Annotated[int | None, typer.Option(
                       "--substeps", min=1, help="RK4 sub-steps per sample of the file (default: the study's step, "
                                                 "else at most 1/2048 s)", show_default=False)] = None,
                   column: ColumnOpt = None, units: UnitsOpt = None, force_units: ForceUnitsOpt = None,
                   time_units: TimeUnitsOpt = None, sample_rate: RateOpt = None, resample: ResampleOpt = None,
                   set_: SetOpt = None, quiet: QuietOpt = False):
        """Model validation: replay each file's measured command through a plant; fit %, delay difference, FRF error.

        The plant is the config's plant: section or a study's (--study). Writes DIR/<name>/validation.parquet,
        validation.json, replay/, frequency_response/ and figures/.
        """
        from ..measured.validation import MAX_SUBSTEP_S, ReplayConfig, replay_files

        flags = _data_flags(column, units, force_units, time_units, sample_rate, resample)
        if name is not None:
            flags.append((("study",), name, "--name"))
        if substeps is not None:
            flags.append((("substeps",), substeps, "--substeps"))
        max_step = MAX_SUBSTEP_S
        if study is not None:
            st = _study_plant(study, study_name)
            flags.append((("plant",), st.config.plant.model_dump(mode="json"), "--study"))
            max_step = 1.0 / (st.config.sample_rate_hz * st.config.substeps)
        cfg, base = _load(ReplayConfig, config, flags, set_)
        try:
            rows = replay_files(files, cfg, out, source=str(study or config or "command line"), max_step_s=max_step)
        except RthsError as exc:
            _fail([(None, str(exc))])
        if not quiet:
            _table("measured vs replayed", ["file", "status", "fit [%]", "delay meas. [ms]", "delay model [ms]",
                                            "diff. [ms]", "FRF err. [%]", "peak err. [mm]"],
                   [[r["file"], r["status"], _fmt(r["fit_pct"], 2), _fmt(r["delay_measured_ms"], 2),
                     _fmt(r["delay_model_ms"], 2), _fmt(r["delay_difference_ms"], 2), _fmt(r["frf_error_pct"], 2),
                     _fmt(r["peak_error_mm"], 4)] for r in rows])
            for r in rows:
                if r["status"] != RunStatus.OK:
                    typer.echo(f"{r['file']}: {r['message']}", err=True)
            typer.echo(f"-> {Path(out) / cfg.study}")


def _study_plant(path, name):
    """The study of ``path`` (the one, or the one named) whose plant replays the files."""
    from ..bundled import resolve_config
    from ..study import load_studies

    try:
        studies = load_studies(resolve_config(path))  # a file or example:NAME
    except ConfigError as exc:
        _fail(exc.issues)
    except RthsError as exc:
        _fail([(None, str(exc))])
    if name is not None:
        hit = [s for s in studies if s.name == name]
        if not hit:
            _fail([(f"--study-name {name}", f"no study of that name in {path} (has: "
                                            f"{', '.join(s.name for s in studies)})")])
        return hit[0]
    if len(studies) != 1:
        _fail([(f"--study {path}", f"{len(studies)} studies in the file; name one with --study-name "
                                   f"({', '.join(s.name for s in studies)})")])
    return studies[0]


def _register_damper(app: typer.Typer) -> None:
    @app.command("fit-damper")
    def fit_damper_cmd(files: Annotated[list[Path] | None, typer.Argument(
                           help="displacement-force tests (or the config's tests:)", show_default=False)] = None,
                       current: Annotated[list[float] | None, typer.Option(
                           "--current",
                           help="the damper current of the files [A]: once for all, or once per file")] = None,
                       config: ConfigOpt = None, out: OutOpt = Path("results"), name: NameOpt = None,
                       mode: Annotated[str | None, typer.Option(
                           "--mode", help="per_level (default) or current_dependent", show_default=False)] = None,
                       column: ColumnOpt = None, units: UnitsOpt = None, force_units: ForceUnitsOpt = None,
                       time_units: TimeUnitsOpt = None, sample_rate: RateOpt = None, resample: ResampleOpt = None,
                       set_: SetOpt = None, quiet: QuietOpt = False):
        """Fit the Bouc-Wen MR-damper model to measured displacement-force tests (per current, or current-dependent).

        Writes DIR/<name>/damper_fit.json (the parameters, also as plant.damper blocks), damper_tests.parquet
        (fit % of the force per test), model/ and figures/hysteresis.png.
        """
        from ..measured.damper_fit import DamperFitConfig, fit_damper_files

        flags = _data_flags(column, units, force_units, time_units, sample_rate, resample)
        if name is not None:
            flags.append((("study",), name, "--name"))
        if mode is not None:
            flags.append((("mode",), mode, "--mode"))
        if files:
            if not current or len(current) not in (1, len(files)):
                _fail([("--current", f"expected one current for all {len(files)} files or one per file, "
                                     f"found {len(current or [])}")])
            cur = list(current) * len(files) if len(current) == 1 else list(current)
            flags.append((("tests",), [{"path": str(Path(f).resolve()), "current_a": c} for f, c in zip(files, cur)],
                          "FILE"))
        elif current:
            _fail([("--current", "given without files")])
        cfg, base = _load(DamperFitConfig, config, flags, set_)
        try:
            params, rows = fit_damper_files(cfg, out, base, source=str(config or "command line"))
        except RthsError as exc:
            _fail([(None, str(exc))])
        if quiet:
            return
        keys = (["zeta", "lambda"] if cfg.mode == "per_level" else ["zeta_a", "zeta_b", "lambda_a", "lambda_b"])
        _table(f"Bouc-Wen parameters ({cfg.mode}; C fixed at {cfg.C:g} 1/m)",
               ["current [A]", "beta [1/m]", "gamma [1/m]", "n", *keys],
               [[p.get("current_a", "all"), f"{p['beta']:.5g}", f"{p['gamma']:.5g}", f"{p['n']:.4g}",
                 *[f"{p[k]:.5g}" for k in keys]] for p in params.values()])
        _table("fit of the force per test", ["file", "current [A]", "amplitude [mm]", "frequency [Hz]",
                                             "peak force [kN]", "fit [%]"],
               [[r["test"], f"{r['current_a']:g}", f"{r['amplitude_mm']:.4g}", f"{r['frequency_hz']:.4g}",
                 f"{r['peak_force_kn']:.4g}", f"{r['fit_pct']:.2f}"] for r in rows])
        typer.echo(f"-> {Path(out) / cfg.study}")
