"""What every figure module shares: reading a results folder, labels, the figure writer, bars."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import RthsError
from ..status import RunStatus

DEFAULT_MAX_RUNS = 20
DPI = 110
from ..results.layout import INDICATORS_FILE, SUMMARY_FILE, TRIALS_FILE  # noqa: E402 (re-exported)

MODELS_FILE = "nominal_models.parquet"
FRF_FILE = "frequency_response.parquet"
IDENT_HISTORY_FILE = "identification.parquet"

# indicator column -> (short name, long label with unit)
_J = re.compile(r"^j(\d+)_(delay|nrms|peak)(?:_floor(\d+))?_(ms|pct)$")
_BASE_COLUMNS = {"run_id", "study", "signal", "record", "pga_g", "controller", "status", "fail_time_s",
                 "message", "wall_s", "kernel_s", "indicators_s", "traceback"}



class ResultsError(RthsError, ValueError):
    """A results folder that cannot be plotted or reported; the message names the path."""

    def __init__(self, path, message):
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")


# ----------------------------------------------------------------------------------------------
# reading a results folder
# ----------------------------------------------------------------------------------------------

def study_kind(folder: Path) -> str | None:
    """``"tracking"``, ``"identify"``, ``"tune"`` or None (not a study folder)."""
    if (folder / INDICATORS_FILE).is_file():
        return "tracking"
    if (folder / MODELS_FILE).is_file():
        return "identify"
    if (folder / TRIALS_FILE).is_file():
        return "tune"
    return None


def find_studies(results_dir) -> list[Path]:
    """The study folders of RESULTS_DIR: itself, or its sub-folders that hold results."""
    p = Path(results_dir)
    if not p.exists():
        raise ResultsError(p, "no such folder")
    if not p.is_dir():
        raise ResultsError(p, "not a folder (expected a results folder written by `rths run` or `rths identify`)")
    if study_kind(p):
        return [p]
    found = sorted(c for c in p.iterdir() if c.is_dir() and study_kind(c))
    if not found:
        raise ResultsError(p, f"no rths results in it (expected {INDICATORS_FILE}, {MODELS_FILE} or {TRIALS_FILE} "
                              "in it or in a sub-folder)")
    return found


def read_parquet(path: Path, columns=None):
    """(pandas frame, metadata dict of str) or ResultsError naming the file."""
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path, columns=columns)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is a user-facing error
        raise ResultsError(path, f"cannot read Parquet file ({type(exc).__name__}: {exc})") from None
    meta = {k.decode(errors="replace"): v.decode(errors="replace") for k, v in (table.schema.metadata or {}).items()}
    return table.to_pandas(), meta


def metadata_json(meta: dict, key: str):
    try:
        return json.loads(meta[key])
    except (KeyError, ValueError, TypeError):
        return None


def axis_columns(table, config=None) -> list[str]:
    """Sweep-axis columns: a summary table's grouping columns (those before ``n_runs``, less
    ``controller``); for an indicators table, the sweep keys of its config that are columns."""
    cols = list(table.columns)
    if "n_runs" in cols:
        return [c for c in cols[:cols.index("n_runs")] if c != "controller"]
    if config is not None:
        try:
            from ..sweep import sweep_groups

            return [k for keys, _ in sweep_groups(config.get("sweep") or {}) for k in keys if k in cols]
        except Exception:  # noqa: BLE001 - an unreadable sweep: fall back to the column names
            pass
    return [c for c in cols if c not in _BASE_COLUMNS and not _J.match(c) and not c.startswith("ate_")
            and not c.endswith("_s") and not c.endswith("_mean") and not c.endswith("_std")]


def indicator_label(col: str) -> str:
    """``j2_nrms_pct`` -> ``J2 NRMS [%]``; ``ate_max_mm`` -> ``ATE max [mm]``."""
    m = _J.match(col)
    if m:
        n, kind, floor, unit = m.groups()
        unit = "%" if unit == "pct" else unit
        kind = {"delay": "delay", "nrms": "NRMS", "peak": "peak"}[kind]
        return f"J{n} {kind}{f' floor {floor}' if floor else ''} [{unit}]"
    m = re.match(r"^ate_(max|mean)_mm$", col)
    if m:
        return f"ATE {m.group(1)} [mm]"
    return col


def safe_name(text) -> str:
    """A file-name part: letters, digits, '.', '-' and '_' only."""
    s = re.sub(r"[^A-Za-z0-9.\-]+", "_", str(text)).strip("._")
    return s or "x"


def _axis_short(axis: str) -> str:
    return axis.rsplit(".", 1)[-1]


def _is_missing(v) -> bool:
    if v is None:
        return True
    try:
        return bool(v != v)
    except (TypeError, ValueError):
        return False


def _fmt_axis_value(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def group_label(row, axes) -> str:
    """``proposed`` or ``proposed (kp=1, ki=0.1)`` for a summary row."""
    parts = [f"{_axis_short(a)}={_fmt_axis_value(row[a])}" for a in axes if not _is_missing(row[a])]
    return str(row["controller"]) + (f" ({', '.join(parts)})" if parts else "")


# ----------------------------------------------------------------------------------------------
# matplotlib helpers (object-oriented API only: no pyplot, no global backend switch)
# ----------------------------------------------------------------------------------------------

def _figure(w=9.0, h=6.0):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save_png(fig, path: Path):
    """Render with Agg and store as a 256-colour palette PNG (2-3x smaller than RGBA, same look)."""
    try:
        from PIL import Image

        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        img = Image.fromarray(rgba[..., :3].copy(), "RGB")
        img = img.quantize(colors=256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)
        img.save(path, format="PNG", compress_level=6)
    except ImportError:  # pragma: no cover - Pillow is a matplotlib dependency
        fig.savefig(path, format="png")


class _Writer:
    """Saves figures into ``out_dir`` under unique names and keeps (path, caption) in order."""

    def __init__(self, out_dir: Path):
        self.out_dir = out_dir
        self.items: list[tuple[Path, str]] = []
        self._used: set[str] = set()

    def save(self, fig, stem: str, caption: str) -> Path:
        name = stem
        i = 2
        while name in self._used:
            name = f"{stem}_{i}"
            i += 1
        self._used.add(name)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path = self.out_dir / f"{name}.png"
        _save_png(fig, path)
        fig.clear()
        self.items.append((path, caption))
        return path


# ----------------------------------------------------------------------------------------------
# bar charts
# ----------------------------------------------------------------------------------------------

def _ok_counts(df, summary, axes, cols) -> list[int]:
    """Per summary row: the smallest number of ok runs with a value, over ``cols``."""
    if df is None:
        return [int(n) for n in summary["n_ok"]] if "n_ok" in summary.columns else []
    keys = ["controller", *[a for a in axes if a in df.columns]]
    ok = df[df["status"] == RunStatus.OK]
    counts = {}
    for group, part in ok.groupby(keys, sort=False, dropna=False):
        group = group if isinstance(group, tuple) else (group,)
        key = tuple("<na>" if _is_missing(g) else str(g) for g in group)
        counts[key] = min(int(part[c].notna().sum()) for c in cols)
    out = []
    for _, r in summary.iterrows():
        key = tuple("<na>" if _is_missing(r[k]) else str(r[k]) for k in keys)
        out.append(counts.get(key, 0))
    return out


DWARF_RATIO = 20.0
"""A bar chart's value axis is logarithmic when its largest bar is more than this many times the
median of the others (``none`` against the controllers that track): on a linear axis the others
would be a few pixels high."""


def dwarfs(values) -> bool:
    """Whether the largest of the finite ``values`` (in magnitude) is more than
    :data:`DWARF_RATIO` times the median magnitude of the others (at least two values)."""
    v = np.abs(np.asarray(values, float))
    v = v[np.isfinite(v)]
    if len(v) < 2:
        return False
    k = int(np.argmax(v))
    return bool(v[k] > DWARF_RATIO * float(np.median(np.delete(v, k))))


def value_scale(ax, values) -> str:
    """Set the value axis of ``ax`` by :func:`dwarfs`: ``log`` when one bar dwarfs the rest and
    every bar is > 0; ``symlog`` when it does and one is <= 0 (a J1 of 0 ms: linear up to the
    median of the others' nonzero magnitudes); else linear. Returns the scale set."""
    if not dwarfs(values):
        return "linear"
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    if (v > 0).all():
        ax.set_yscale("log")
        return "log"
    a = np.abs(v)
    rest = np.sort(a)[:-1]
    rest = rest[rest > 0]
    ax.set_yscale("symlog", linthresh=float(np.median(rest)) if len(rest) else float(a.max()) / 100.0)
    return "symlog"


def _mean_std_labels(ax, x, mean, std, fontsize=7):
    """Each bar's ``mean`` (``mean ± std``) above its error bar (below it for a negative mean)."""
    rotation = 90 if len(x) > 4 else 0
    for xi, m, sd in zip(x, mean, std):
        if not np.isfinite(m):
            ax.annotate("n/a", (xi, 0.0), xytext=(0, 2), textcoords="offset points", ha="center", va="bottom",
                        fontsize=fontsize, rotation=rotation)
            continue
        spread = sd if np.isfinite(sd) else 0.0
        up = m >= 0
        ax.annotate(f"{m:.3g}" + (f" ± {sd:.2g}" if np.isfinite(sd) else ""), (xi, m + spread if up else m - spread),
                    xytext=(0, 2 if up else -2), textcoords="offset points", ha="center",
                    va="bottom" if up else "top", fontsize=fontsize, rotation=rotation)


def _bars_mean_std(w: _Writer, summary, axes, cols, study, stem, title, ncols=3, df=None):
    """One panel per indicator: a bar per controller (and sweep point) at the mean of its ok
    runs, the standard deviation over those runs (signals and records, or plant samples) as an
    error bar; the value axis logarithmic where one bar dwarfs the rest (:func:`value_scale`)."""
    cols = [c for c in cols if f"{c}_mean" in summary.columns and summary[f"{c}_mean"].notna().any()]
    if not cols or summary.empty:
        return
    labels = [group_label(r, axes) for _, r in summary.iterrows()]
    n = len(labels)
    ncols = 1 if n > 6 else min(ncols, len(cols))  # many sweep points: one indicator per row
    nrows = -(-len(cols) // ncols)
    width_per = max(3.4, 0.6 * n + 1.2)
    fig = _figure(min(width_per * ncols, 18), 3.2 * nrows + 1.4)
    x = np.arange(n)
    slanted = n > 2 or max(map(len, labels)) > 12
    handles: dict[str, Any] = {}
    for i, c in enumerate(cols):
        ax = fig.add_subplot(nrows, ncols, i + 1)
        mean = summary[f"{c}_mean"].to_numpy(float)
        std = summary[f"{c}_std"].to_numpy(float) if f"{c}_std" in summary.columns else np.full(n, np.nan)
        scale = value_scale(ax, mean)
        bars = ax.bar(x, np.nan_to_num(mean), 0.6, label="mean", color="tab:blue")
        handles.setdefault("mean", bars)
        spread = np.isfinite(mean) & np.isfinite(std)  # no std where a bar is one run
        if spread.any():
            eb = ax.errorbar(x[spread], mean[spread], yerr=std[spread], fmt="none", ecolor="black", elinewidth=1.0,
                             capsize=3, label="± 1 standard deviation over the runs of a bar")
            handles.setdefault("std", eb)
        if n <= 10:
            _mean_std_labels(ax, x, mean, std)
            ax.margins(y=0.18)
        ax.set_title(indicator_label(c) + ("" if scale == "linear" else f" ({scale} scale)"), fontsize=10)
        ax.set_ylabel(indicator_label(c))
        if n <= 60:
            ax.set_xticks(x, labels, rotation=30 if slanted else 0, ha="right" if slanted else "center", fontsize=8)
        else:  # too many sweep points to name: their index in summary.parquet
            ax.set_xlabel(f"row of {SUMMARY_FILE} (controller and sweep point)")
        ax.grid(axis="y", alpha=0.3)
    counts = _ok_counts(df, summary, axes, cols)
    if counts:
        lo, hi = min(counts), max(counts)
        sub = f" (n = {lo} ok run{'s' if lo != 1 else ''} per bar)" if lo == hi else f" (n = {lo}-{hi} ok runs per bar)"
    else:
        sub = ""
    fig.suptitle(f"{study}: {title}{sub}", fontsize=11)
    fig.legend(handles=list(handles.values()), loc="outside lower center", ncols=2, fontsize=8)
    w.save(fig, stem, f"{title} per controller{' and sweep point' if axes else ''}{sub}, standard deviation as "
                      f"error bars ({SUMMARY_FILE})")


def _bars_per_signal(w: _Writer, df, study):
    ok = df[df["status"] == RunStatus.OK]
    cols = [c for c in ("j1_delay_ms", "j2_nrms_pct", "j3_peak_pct") if c in df.columns and ok[c].notna().any()]
    if not cols or ok.empty:
        return
    if df.duplicated(["signal", "controller"]).any():  # a sweep: several runs per pair
        return
    signals = list(dict.fromkeys(df["signal"]))
    controllers = list(dict.fromkeys(df["controller"]))
    if len(signals) < 2 or len(signals) > 20:
        return
    table = df.set_index(["signal", "controller"])
    n, m = len(signals), len(controllers)
    bw = 0.8 / m
    fig = _figure(min(max(8.0, 0.5 * n * m + 2), 18), 2.8 * len(cols) + 0.8)
    x = np.arange(n)
    for i, c in enumerate(cols):
        ax = fig.add_subplot(len(cols), 1, i + 1)
        panel = [[table.loc[(s, ctrl), c] if (s, ctrl) in table.index and table.loc[(s, ctrl), "status"] == RunStatus.OK
                  else np.nan for s in signals] for ctrl in controllers]
        scale = value_scale(ax, np.asarray(panel, float).ravel())  # one controller dwarfing the rest: log
        for j, (ctrl, vals) in enumerate(zip(controllers, panel)):
            ax.bar(x - 0.4 + bw * (j + 0.5), np.nan_to_num(np.asarray(vals, float)), bw, label=ctrl)
        ax.set_ylabel(indicator_label(c) + ("" if scale == "linear" else f"\n({scale} scale)"))
        ax.set_xticks(x, signals if i == len(cols) - 1 else [""] * n, rotation=30 if n > 3 else 0,
                      ha="right" if n > 3 else "center", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
        if i == 0:
            handles = ax.get_legend_handles_labels()
    fig.suptitle(f"{study}: J1-J3 per signal and controller (ok runs)", fontsize=11)
    fig.legend(*handles, loc="outside lower center", ncols=min(m, 6), fontsize=8)
    w.save(fig, f"j_signals_{safe_name(study)}", f"J1-J3 per signal and controller ({INDICATORS_FILE})")
