"""``rths report RESULTS_DIR``: one self-contained HTML page of a results folder.

The worker is :func:`write_report`; :func:`register` adds the ``report`` command to a typer app.
The page holds, per study: the summary table (mean and standard deviation per controller and
sweep point), the indicator table (one row per run), the selection, the figures of
:mod:`rths.figures` embedded as base64 PNG data URIs, the resolved config (pretty JSON
from the ``rths.config`` metadata) and the provenance (rths version, libraries, config source);
for an identification study the nominal-model table and the identified numbers instead of the
indicator tables. No external resource (script, style sheet, font, image) is referenced, so the
file opens in a browser without a server or a network. Numbers are rounded for display only;
every text is escaped with :func:`html.escape`.
"""

from __future__ import annotations

import base64
import json
import os
import tempfile
from datetime import UTC, datetime
from html import escape
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from .. import __version__, figures
from ..errors import RthsError
from ..figures.common import (
    DEFAULT_MAX_RUNS,
    FRF_FILE,
    INDICATORS_FILE,
    MODELS_FILE,
    SUMMARY_FILE,
    ResultsError,
    axis_columns,
    find_studies,
    indicator_label,
    metadata_json,
    read_parquet,
    safe_name,
    study_kind,
)
from ..results.layout import BEST_FILE, PAIRED_FILE, SELECTION_FILE, SENSITIVITY_FILE, TRIALS_FILE
from ..status import RunStatus

DIGITS = 4  # significant digits shown in tables

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; margin: 1.5em auto;
       max-width: 1400px; padding: 0 1em; color: #1a1a1a; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 2px solid #ccd; padding-bottom: 0.2em;
     margin-top: 2em; } h3 { margin-top: 1.4em; }
.meta { color: #555; font-size: 0.9em; }
.scroll { overflow-x: auto; max-width: 100%; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #d4d4dc; padding: 0.25em 0.55em; vertical-align: top; }
th { background: #eef0f6; text-align: left; white-space: nowrap; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr:nth-child(even) td { background: #fafafd; }
tr.notok td { background: #fdecec; }
figure { margin: 1em 0 1.8em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #e2e2ea; }
figcaption { font-size: 0.85em; color: #444; }
pre { background: #f6f7fb; border: 1px solid #e2e2ea; padding: 0.8em; overflow-x: auto; font-size: 0.8em; }
nav ul { columns: 2; } code { font-size: 0.95em; }
"""


# ----------------------------------------------------------------------------------------------
# formatting
# ----------------------------------------------------------------------------------------------

def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def fmt(v) -> str:
    """A cell value for display: numbers to DIGITS significant digits, NaN/None as '-'."""
    if v is None:
        return "-"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(fmt(x) for x in v) + "]"
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        if v != v:
            return "-"
        if v == 0:
            return "0"
        return f"{float(v):.{DIGITS}g}"
    if isinstance(v, dict):
        return json.dumps(v, sort_keys=True)
    return str(v)


def _cell(v) -> str:
    text = escape(fmt(v))
    return f'<td class="num">{text}</td>' if _is_number(v) else f"<td>{text}</td>"


def html_table(columns: list[tuple[str, str]], rows: list[dict], row_class=None) -> str:
    """``columns``: [(key, header)]; header text is escaped, keys index the row dicts."""
    head = "".join(f'<th title="{escape(k)}">{escape(h)}</th>' for k, h in columns)
    body = []
    for r in rows:
        cls = row_class(r) if row_class else None
        tr = f'<tr class="{escape(cls)}">' if cls else "<tr>"
        body.append(tr + "".join(_cell(r.get(k)) for k, _ in columns) + "</tr>")
    return f'<div class="scroll"><table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n' + "\n".join(body) + \
        "\n</tbody></table></div>"


def _header(col: str) -> str:
    if col.endswith(("_mean", "_std")):
        base, stat = col.rsplit("_", 1)
        label = indicator_label(base)
        if label != base:
            return f"{label} {stat}"
    label = indicator_label(col)
    return {"pga_g": "PGA [g]", "fail_time_s": "fail time [s]", "wall_s": "wall [s]", "kernel_s": "kernel [s]",
            "n_runs": "runs", "n_ok": "ok", "run_id": "run id", "fit_pct": "fit [%]"}.get(col, label)


def _records(df) -> list[dict]:
    return [{k: (None if (isinstance(v, float) and v != v) else v) for k, v in r.items()}
            for r in df.to_dict(orient="records")]


def _kv_table(items: dict) -> str:
    rows = [{"key": k, "value": v} for k, v in items.items()]
    return html_table([("key", "name"), ("value", "value")], rows)


def _informative(df, always=()) -> list[str]:
    """Columns that hold at least one value (all-NaN / all-empty columns are dropped)."""
    keep = []
    for c in df.columns:
        if c in always:
            keep.append(c)
            continue
        s = df[c]
        if s.dtype == object or str(s.dtype).startswith(("string", "str")):
            if s.dropna().astype(str).str.len().gt(0).any():
                keep.append(c)
        elif s.notna().any():
            keep.append(c)
    return keep


def _figure_html(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    cap = escape(f"{caption} ({path.name})")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{escape(caption)}">'
            f"<figcaption>{cap}</figcaption></figure>")


def _provenance(meta: dict, extra_libs=None) -> str:
    libs = metadata_json(meta, "rths.libraries") or extra_libs or {}
    items = {"rths version (results)": meta.get("rths.version", "-"), "config source": meta.get("rths.source", "-")}
    items.update({f"library: {k}": v for k, v in sorted(libs.items())})
    return _kv_table(items)


def _config_html(meta: dict, fallback=None) -> str:
    cfg = metadata_json(meta, "rths.config")
    if cfg is None:
        cfg = fallback
    if cfg is None:
        return "<p>no resolved config in the results' metadata</p>"
    return ("<details open><summary>resolved config (JSON, from the <code>rths.config</code> metadata)</summary>"
            f"<pre>{escape(json.dumps(cfg, indent=2, sort_keys=True))}</pre></details>")


# ----------------------------------------------------------------------------------------------
# sections
# ----------------------------------------------------------------------------------------------

def _tracking_section(folder: Path, figures: list[tuple[Path, str]]) -> tuple[str, str]:
    df, meta = read_parquet(folder / INDICATORS_FILE)
    cfg = metadata_json(meta, "rths.config") or {}
    name = str(cfg.get("study") or folder.name)
    parts = []
    if cfg.get("description"):
        parts.append(f"<p>{escape(str(cfg['description']))}</p>")
    n_ok = int((df["status"] == RunStatus.OK).sum()) if "status" in df.columns else 0
    parts.append(f'<p class="meta">folder <code>{escape(str(folder))}</code>; {len(df)} runs, {n_ok} ok</p>')

    sampled = [*((cfg.get("perturb") or {}).get("params") or {}), *((cfg.get("sensitivity") or {}).get("params") or {})]
    if sampled:  # over the plant samples, not one row per sample
        from ..results.tables import summarize

        summary = summarize(df, [a for a in axis_columns(df, cfg) if a not in sampled and a != "seed"])
        cols = _informative(summary, always=("controller", "n_runs", "n_ok"))
        parts.append("<h3>Summary: mean and standard deviation over signals, records and plant samples (ok runs)</h3>")
        parts.append(html_table([(c, _header(c)) for c in cols], _records(summary[cols])))
    elif (folder / SUMMARY_FILE).is_file():
        summary, _ = read_parquet(folder / SUMMARY_FILE)
        cols = _informative(summary, always=("controller", "n_runs", "n_ok"))
        parts.append("<h3>Summary: mean and standard deviation over signals and records (ok runs)</h3>")
        parts.append(_capped(summary, cols, SUMMARY_FILE))
    parts += _robust_tables(folder)

    sel = folder / SELECTION_FILE
    if sel.is_file():
        try:
            s = json.loads(sel.read_text())
            items = {"metric (smallest mean)": s.get("metric"), "controller": s.get("controller"),
                     "value": s.get("value")}
            items.update({f"axis {k}": v for k, v in (s.get("axes") or {}).items()})
            parts.append("<h3>Selected sweep point (selection.json)</h3>" + _kv_table(items))
        except (OSError, ValueError, AttributeError):
            parts.append("<h3>Selected sweep point</h3><p>selection.json is unreadable</p>")

    drop = {"study", "traceback"}
    cols = [c for c in _informative(df, always=("run_id", "signal", "controller", "status")) if c not in drop]
    parts.append(f"<h3>Indicators: one row per run ({escape(INDICATORS_FILE)})</h3>")
    parts.append(_capped(df, cols, INDICATORS_FILE,
                         row_class=lambda r: None if r.get("status") == RunStatus.OK else "notok"))
    axes = axis_columns(df, cfg)
    if axes:
        parts.append('<p class="meta">sweep axes: ' + ", ".join(f"<code>{escape(a)}</code>" for a in axes) + "</p>")

    parts.append(_figures_html(figures, folder))
    parts.append("<h3>Configuration</h3>" + _config_html(meta))
    parts.append("<h3>Provenance</h3>" + _provenance(meta))
    return name, "\n".join(parts)


MAX_TABLE_ROWS = 500  # rows of a table shown on the page (a Monte Carlo study has tens of thousands)


def _capped(df, cols, file, row_class=None) -> str:
    """The table of ``df[cols]``, its first MAX_TABLE_ROWS rows, saying where the rest is."""
    html = html_table([(c, _header(c)) for c in cols], _records(df[cols].head(MAX_TABLE_ROWS)), row_class=row_class)
    if len(df) > MAX_TABLE_ROWS:
        html += (f'<p class="meta">the first {MAX_TABLE_ROWS} of {len(df)} rows; all of them are in '
                 f"<code>{escape(file)}</code></p>")
    return html


def _robust_tables(folder: Path) -> list[str]:
    """The paired comparison (paired.parquet) and the Sobol indices (sensitivity.parquet)."""
    parts = []
    if (folder / PAIRED_FILE).is_file():
        paired, _ = read_parquet(folder / PAIRED_FILE)
        parts.append("<h3>Paired comparison over the plant samples (paired.parquet)</h3>"
                     '<p class="meta">every controller sees the same plant samples, records and noise seeds; mean '
                     "over ok runs, quantiles with failures (diverged, error) as inf, win rate: the fraction of "
                     "paired runs where the row's controller has the smaller value (ties half, a failure loses); "
                     "_lo, _hi: percentile bootstrap interval over the samples</p>")
        parts.append(html_table([(c, _header(c)) for c in paired.columns], _records(paired)))
    if (folder / SENSITIVITY_FILE).is_file():
        sens, _ = read_parquet(folder / SENSITIVITY_FILE)
        parts.append("<h3>Sobol indices (sensitivity.parquet)</h3>"
                     '<p class="meta">S1 first order, ST total (SALib), _conf: half-width of the bootstrap '
                     "interval</p>")
        parts.append(html_table([(c, _header(c)) for c in sens.columns], _records(sens)))
    return parts


def _tune_section(folder: Path, figures: list[tuple[Path, str]]) -> tuple[str, str]:
    trials, meta = read_parquet(folder / TRIALS_FILE)
    cfg = metadata_json(meta, "rths.config") or {}
    name = str(cfg.get("study") or folder.name)
    parts = [f'<p class="meta">folder <code>{escape(str(folder))}</code>; tune of '
             f"{escape(str((cfg.get('tune') or {}).get('controller', '?')))}, {int((trials['role'] == 'trial').sum())} "
             "trials</p>"]
    best = folder / BEST_FILE
    if best.is_file():
        try:
            b = json.loads(best.read_text())
            for label in ("baseline", "best"):
                rec = b.get(label)
                if rec:
                    items = {"statistic": b.get("statistic"), "objective": rec.get("objective"),
                             "interval": [rec.get("objective_lo"), rec.get("objective_hi")],
                             "failed runs": f"{rec.get('n_failed')}/{rec.get('n_runs')}", "trial": rec.get("trial"),
                             **{f"param {k}": v for k, v in (rec.get("params") or {}).items()}}
                    parts.append(f"<h3>{'Configured values' if label == 'baseline' else 'Best trial'} (best.json)</h3>"
                                 + _kv_table(items))
        except (OSError, ValueError, AttributeError):
            parts.append("<h3>Best trial</h3><p>best.json is unreadable</p>")
    parts.append("<h3>Trials (trials.parquet)</h3>")
    parts.append(_capped(trials, list(trials.columns), TRIALS_FILE,
                         row_class=lambda r: None if r.get("status") == "ok" else "notok"))
    parts.append(_figures_html(figures, folder))
    parts.append("<h3>Configuration</h3>" + _config_html(meta))
    return name, "\n".join(parts)


def _identify_section(folder: Path, figures: list[tuple[Path, str]]) -> tuple[str, str]:
    models, meta = read_parquet(folder / MODELS_FILE)
    summary = {}
    sfile = folder / "summary.json"
    if sfile.is_file():
        try:
            summary = json.loads(sfile.read_text())
        except (OSError, ValueError):
            summary = {}
    prov = summary.get("provenance") or {}
    cfg = metadata_json(meta, "rths.config") or prov.get("config") or {}
    name = str(cfg.get("study") or folder.name)
    parts = []
    if cfg.get("description"):
        parts.append(f"<p>{escape(str(cfg['description']))}</p>")
    parts.append(f'<p class="meta">folder <code>{escape(str(folder))}</code>; identification study, '
                 f"{len(models)} nominal models G0 = b0 / (s^n + ... + a0)</p>")
    parts.append(f"<h3>Nominal models ({escape(MODELS_FILE)})</h3>")
    cols = _informative(models, always=("order", "numerator", "denominator", "status"))
    parts.append(html_table([(c, _header(c)) for c in cols], _records(models[cols]),
                            row_class=lambda r: None if r.get("status") in ("ok", "weak") else "notok"))
    scalars = {k: v for k, v in summary.items() if k not in ("provenance", "fits")}
    if scalars:
        parts.append("<h3>Identified numbers (summary.json)</h3>" + _kv_table(scalars))
    if not (folder / FRF_FILE).is_file():
        parts.append(f"<p>no {escape(FRF_FILE)}: the measured frequency response is not shown</p>")
    parts.append(_figures_html(figures, folder))
    parts.append("<h3>Configuration</h3>" + _config_html(meta, prov.get("config")))
    if "rths.version" not in meta and prov:
        meta = {"rths.version": str(prov.get("version", "-")), "rths.source": str(prov.get("source", "-"))}
    parts.append("<h3>Provenance</h3>" + _provenance(meta, prov.get("libraries")))
    return name, "\n".join(parts)


def _figures_html(figures, folder) -> str:
    if not figures:
        return ("<h3>Figures</h3><p>no figures: the folder has no data to plot "
                "(run with <code>save_histories: true</code> for time histories)</p>")
    return f"<h3>Figures ({len(figures)})</h3>\n" + "\n".join(_figure_html(p, c) for p, c in figures)


# ----------------------------------------------------------------------------------------------
# worker and command
# ----------------------------------------------------------------------------------------------

def write_report(results_dir, out_file=None, max_runs: int = DEFAULT_MAX_RUNS) -> Path:
    """Write one self-contained HTML page for the results folder; return its path.

    ``results_dir``: a study folder or a root with several (one section each). ``out_file``
    None: ``results_dir/report.html``. ``max_runs``: as in :func:`rths.figures.make_figures`.
    """
    root = Path(results_dir)
    studies = find_studies(root)
    out = Path(out_file) if out_file is not None else root / "report.html"
    sections = []
    with tempfile.TemporaryDirectory(prefix="rths-report-") as tmp:
        for i, folder in enumerate(studies):
            figs = figures.study_figures(folder, Path(tmp) / f"{i}", max_runs)
            if study_kind(folder) == "tracking":
                sections.append(_tracking_section(folder, figs))
            elif study_kind(folder) == "tune":
                sections.append(_tune_section(folder, figs))
            else:
                sections.append(_identify_section(folder, figs))
    names = [n for n, _ in sections]
    ids = []
    for n in names:
        base = "study-" + safe_name(n)
        sid, k = base, 2
        while sid in ids:
            sid, k = f"{base}-{k}", k + 1
        ids.append(sid)
    now = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    title = "rths report: " + ", ".join(names)
    doc = [
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(title)}</title>", f"<style>{_CSS}</style>", "</head>", "<body>",
        f"<h1>{escape(title)}</h1>",
        f'<p class="meta">results <code>{escape(str(root))}</code>; written {escape(now)} by rths '
        f"{escape(__version__)}; self-contained (figures embedded, no external resources)</p>",
    ]
    if len(sections) > 1:
        doc.append("<nav><ul>" + "".join(f'<li><a href="#{escape(i)}">{escape(n)}</a></li>'
                                         for i, n in zip(ids, names)) + "</ul></nav>")
    for sid, (name, body) in zip(ids, sections):
        doc.append(f'<section id="{escape(sid)}">\n<h2>{escape(name)}</h2>\n{body}\n</section>')
    doc += ["</body>", "</html>", ""]
    partial = out.with_name(f".{out.name}.tmp")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        partial.write_bytes("\n".join(doc).encode("utf-8"))  # then rename: never half a page
        os.replace(partial, out)
    except OSError as exc:
        if partial.exists():
            partial.unlink()
        raise ResultsError(out, f"cannot write the report ({exc.strerror or exc})") from None
    return out


def register(app: typer.Typer) -> None:
    """Add ``report`` to a typer app."""

    @app.command("report")
    def report(
        results_dir: Annotated[Path, typer.Argument(help="a study's results folder, or a root holding several",
                                                    show_default=False)],
        out: Annotated[Path | None, typer.Option("--out", help="HTML file (default RESULTS_DIR/report.html)",
                                                    show_default=False)] = None,
        max_runs: Annotated[int, typer.Option("--max-runs", min=0, help="at most this many runs' histories "
                                              "plotted per study")] = DEFAULT_MAX_RUNS,
    ):
        """One self-contained HTML page: tables, embedded figures, config and provenance."""
        try:
            path = write_report(results_dir, out, max_runs)
        except RthsError as exc:
            typer.echo(str(exc), err=True)
            raise typer.Exit(code=2) from None
        typer.echo(str(path))
