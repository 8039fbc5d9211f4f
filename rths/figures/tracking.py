"""Figures of a tracking or vRTHS study: J bars, tracking with zooms, D-M, x-hat, hysteresis, floors, ATE."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..results.layout import HISTORIES_FOLDER, SELECTION_FILE
from ..status import RunStatus
from .common import (
    _J,
    INDICATORS_FILE,
    SUMMARY_FILE,
    ResultsError,
    _axis_short,
    _bars_mean_std,
    _bars_per_signal,
    _figure,
    _fmt_axis_value,
    _is_missing,
    _Writer,
    axis_columns,
    metadata_json,
    read_parquet,
    safe_name,
)

# ----------------------------------------------------------------------------------------------
# history figures
# ----------------------------------------------------------------------------------------------

def _crossings(d):
    """Indices k where d changes sign between k and k + 1."""
    return np.nonzero(d[:-1] * d[1:] < 0)[0]


def _zoom_windows(t, d):
    """[(title, t0, t1)] around the peak of |d| and the zero crossing nearest it.

    Where the peak is not unique (a constant-amplitude sine or chirp) the peak nearest the middle
    of the record is taken, away from the start-up. Each window spans 0.2 local periods (from
    the spacing of the nearby zero crossings).
    """
    n = len(d)
    if n < 8:
        return []
    T = t[-1] - t[0]
    dt = T / (n - 1)
    a = np.abs(d)
    top = np.nonzero(a >= 0.999 * a.max())[0]
    kp = int(top[np.argmin(np.abs(t[top] - (t[0] + T / 2)))])
    zc = _crossings(d)

    def period_near(k):
        if len(zc) < 2:
            return T / 5
        near = np.sort(zc[np.argsort(np.abs(zc - k))[:5]])
        return 2.0 * float(np.median(np.diff(t[near])))

    def window(k):
        half = float(np.clip(0.1 * period_near(k), 10 * dt, max(T / 10, 10 * dt)))
        return max(t[0], t[k] - half), min(t[-1], t[k] + half)

    out = []
    if len(zc):
        kz = int(zc[np.argmin(np.abs(zc - kp))])
        out.append(("zoom at a zero crossing", *window(kz)))
    out.append(("zoom at the peak", *window(kp)))
    return out


def _plot_zoomed(fig, t, series, title, ylabel):
    """Full history on top, two zoom panels below; ``series`` is [(y, label, style)]."""
    gs = fig.add_gridspec(2, 2, height_ratios=[1.25, 1])
    top = fig.add_subplot(gs[0, :])
    for y, label, style in series:
        top.plot(t, y, label=label, **style)
    top.set_xlabel("time t [s]")
    top.set_ylabel(ylabel)
    top.set_title(title, fontsize=10)
    top.grid(alpha=0.3)
    top.set_xlim(t[0], t[-1])
    windows = _zoom_windows(t, series[0][0])
    if not windows:
        top.legend(fontsize=8, loc="upper right")
    for i, (name, t0, t1) in enumerate(windows):
        top.axvspan(t0, t1, color=f"C{i + 2}", alpha=0.25)
        ax = fig.add_subplot(gs[1, i])
        sel = (t >= t0) & (t <= t1)
        lo = min(float(np.min(y[sel])) for y, _, _ in series)
        hi = max(float(np.max(y[sel])) for y, _, _ in series)
        pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1e-9) * 0.1
        for y, label, style in series:
            ax.plot(t[sel], y[sel], label=label, marker="." if sel.sum() < 30 else None, markersize=3, **style)
        ax.set_xlim(t0, t1)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_title(f"{name} ({t0:.3f}-{t1:.3f} s)", fontsize=9)
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        for side in ax.spines.values():
            side.set_edgecolor(f"C{i + 2}")
            side.set_linewidth(1.5)
        if i == 0:  # the legend where it hides least: a zoom has few points, so "best" is cheap
            ax.legend(fontsize=8, loc="best")


def _j_text(row) -> str:
    if row is None or row.get("status") != RunStatus.OK:
        return "" if row is None else f"status {row.get('status')}: {row.get('message', '')}"
    parts = []
    for c, fmt in (("j1_delay_ms", "J1 = {:.2f} ms"), ("j2_nrms_pct", "J2 = {:.3g} %"),
                   ("j3_peak_pct", "J3 = {:.3g} %")):
        v = row.get(c)
        if v is not None and v == v:
            parts.append(fmt.format(v))
    return ", ".join(parts)


def _history_runs(df, hist_dir: Path, max_runs: int, selection, axes) -> list:
    """Rows (dicts) of the runs to plot: one per (signal, controller), at most max_runs."""
    if max_runs <= 0 or not hist_dir.is_dir():
        return []
    have = {p.stem for p in hist_dir.glob("*.parquet")}
    cand = df[df["run_id"].isin(have)]
    if cand.empty:
        return []
    sel_axes = (selection or {}).get("axes", {}) if isinstance(selection, dict) else {}
    sel_ctrl = (selection or {}).get("controller") if isinstance(selection, dict) else None

    def score(r):  # smaller is better
        s = 0 if r["status"] == RunStatus.OK else 2
        if sel_ctrl == r["controller"] and sel_axes:
            match = all(_axis_eq(r.get(a), v) for a, v in sel_axes.items() if a in axes)
            s -= 1 if match else 0
        return s

    groups: dict = {}
    for _, r in cand.iterrows():
        key = (r["signal"], r["controller"])
        rd = r.to_dict()
        if key not in groups or score(rd) < score(groups[key]):
            groups[key] = rd
    # signal order: round-robin over records (vRTHS: every record at the lowest scaling first)
    signals = list(dict.fromkeys(cand["signal"]))
    rank = {}
    per_record: dict = {}
    for s in signals:
        rec_vals = cand.loc[cand["signal"] == s, "record"] if "record" in cand.columns else None
        rec = rec_vals.iloc[0] if rec_vals is not None and not _is_missing(rec_vals.iloc[0]) else f"signal:{s}"
        rank[s] = per_record.get(rec, 0)
        per_record[rec] = rank[s] + 1
    signals.sort(key=lambda s: rank[s])  # stable: keeps the config order within a rank
    controllers = list(dict.fromkeys(cand["controller"]))
    chosen: list[dict[str, Any]] = []
    for s in signals:
        block = [groups[(s, c)] for c in controllers if (s, c) in groups]
        if len(chosen) + len(block) <= max_runs:
            chosen.extend(block)
        elif not chosen:
            chosen.extend(block[:max_runs])
            break
        else:
            break
    return chosen


def _axis_eq(a, b) -> bool:
    if _is_missing(a):
        return False
    try:
        return float(a) == float(b)
    except (TypeError, ValueError):
        return str(a) == str(b)


def _read_history(path: Path):
    df, _ = read_parquet(path)
    need = {"t_s", "d_m", "dm_m"}
    if not need <= set(df.columns):
        raise ResultsError(path, f"history lacks columns {sorted(need - set(df.columns))}")
    return df


def _run_figures(w: _Writer, study, row, h, ate_series, axes=(), ctype=None):
    sig, ctrl = str(row["signal"]), str(row["controller"])
    tag = f"{safe_name(sig)}_{safe_name(ctrl)}"
    point = [f"{_axis_short(a)}={_fmt_axis_value(row[a])}" for a in axes if a in row and not _is_missing(row[a])]
    who = f"{study}: {sig}, {ctrl}" + (f" ({', '.join(point)})" if point else "")
    jt = _j_text(row)
    t = h["t_s"].to_numpy(float)
    d = 1e3 * h["d_m"].to_numpy(float)
    dm = 1e3 * h["dm_m"].to_numpy(float)
    fin = np.isfinite(d) & np.isfinite(dm) & np.isfinite(t)
    if fin.sum() < 8:
        return
    t, d, dm = t[fin], d[fin], dm[fin]
    h = h[fin]

    fig = _figure(10, 6.5)
    _plot_zoomed(fig, t, [(d, "desired d", {"color": "k", "lw": 1.2}),
                          (dm, "measured d$^m$", {"color": "tab:red", "lw": 1.0, "ls": "--"})],
                 "desired vs measured" + (f"  ({jt})" if jt else ""), "displacement [mm]")
    fig.suptitle(who, fontsize=11)
    w.save(fig, f"tracking_{tag}",
           f"{sig}, {ctrl}: desired vs measured displacement, zooms at a zero crossing and at the peak")

    fig = _figure(6.2, 6.0)
    ax = fig.add_subplot(1, 1, 1)
    lim = max(np.max(np.abs(d)), np.max(np.abs(dm))) * 1.05 or 1.0
    ax.plot([-lim, lim], [-lim, lim], color="0.5", lw=1, ls=":", label="d$^m$ = d (perfect tracking)")
    ax.plot(d, dm, color="tab:blue", lw=0.8, label="measured vs desired")
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("desired displacement d [mm]")
    ax.set_ylabel("measured displacement d$^m$ [mm]")
    ax.set_title(f"{who}\nD-M plot" + (f" ({jt})" if jt else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    w.save(fig, f"dm_{tag}", f"{sig}, {ctrl}: D-M plot (measured vs desired displacement)")

    xcols = sorted((c for c in h.columns if re.fullmatch(r"xhat_\d+", c)), key=lambda c: int(c.split("_")[1]))
    if xcols:
        fig = _figure(9, 4.6)
        ax = fig.add_subplot(1, 1, 1)
        for c in xcols:
            j = c.split("_")[1]
            sym = r"\theta" if ctype == "kf_adc" else "x"
            ax.plot(t, h[c].to_numpy(float), lw=1.0, label=rf"$\hat{{{sym}}}_{{{j}}}$")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("estimated parameter [-]")
        what = ("KF-ADC taps $\\hat{\\theta}$ (Kalman filter)" if ctype == "kf_adc"
                else "estimated additive-error parameters $\\hat{x}$ (Kalman filter)")
        ax.set_title(f"{who}\n{what}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncols=min(len(xcols), 5))
        ax.set_xlim(t[0], t[-1])
        w.save(fig, f"xhat_{tag}", f"{sig}, {ctrl}: estimated additive-error parameters x-hat")

    if "force_n" in h.columns:
        f = 1e-3 * h["force_n"].to_numpy(float)
        if np.any(f != 0):
            fig = _figure(7, 5.5)
            ax = fig.add_subplot(1, 1, 1)
            if {"ref_force_n", "ref_floor1_m"} <= set(h.columns):  # underneath: the curves nearly coincide
                rf = 1e-3 * h["ref_force_n"].to_numpy(float)
                rd = 1e3 * h["ref_floor1_m"].to_numpy(float)
                if np.all(np.isfinite(rf)) and np.any(rf != 0):
                    ax.plot(rd, rf, color="tab:orange", lw=2.2, alpha=0.6,
                            label="reference structure's damper (vs floor-1 displacement)")
            ax.plot(dm, f, color="tab:purple", lw=0.7, label="MR damper (physical substructure)")
            ax.set_xlabel("damper displacement d$^m$ [mm]")
            ax.set_ylabel("damper force [kN]")
            ax.set_title(f"{who}\ndamper hysteresis", fontsize=10)
            ax.grid(alpha=0.3)
            fig.legend(loc="outside lower center", fontsize=8, ncols=2)
            w.save(fig, f"hysteresis_{tag}", f"{sig}, {ctrl}: MR damper force vs displacement (hysteresis)")

    floors = sorted(int(m.group(1)) for c in h.columns if (m := re.fullmatch(r"ns_floor(\d+)_m", c)))
    floors = [i for i in floors if f"ref_floor{i}_m" in h.columns]
    if floors:
        fig = _figure(11, 2.3 * len(floors) + 0.9)
        gs = fig.add_gridspec(len(floors), 2, width_ratios=[1.6, 1])
        for r, i in enumerate(floors):
            ns = 1e3 * h[f"ns_floor{i}_m"].to_numpy(float)
            ref = 1e3 * h[f"ref_floor{i}_m"].to_numpy(float)
            ax = fig.add_subplot(gs[r, 0])
            ax.plot(t, ref, color="k", lw=1.1, label="reference $D_R$")
            ax.plot(t, ns, color="tab:green", lw=0.9, ls="--", label="NS (vRTHS) $D_N$")
            ax.set_ylabel(f"floor {i} [mm]")
            ax.grid(alpha=0.3)
            ax.set_xlim(t[0], t[-1])
            if r == 0:
                ax.legend(fontsize=8, loc="upper right", ncols=2)
                ax.set_title("floor displacement", fontsize=10)
            ax2 = fig.add_subplot(gs[r, 1], sharex=ax)
            ax2.plot(t, ref - ns, color="tab:red", lw=0.8)
            ax2.set_ylabel(f"$D_R - D_N$, floor {i} [mm]", fontsize=8)
            ax2.grid(alpha=0.3)
            if r == 0:
                ax2.set_title("difference", fontsize=10)
            if r == len(floors) - 1:
                ax.set_xlabel("time t [s]")
                ax2.set_xlabel("time t [s]")
        fig.suptitle(f"{who}: floor displacements, NS vs reference structure", fontsize=11)
        w.save(fig, f"floors_{tag}", f"{sig}, {ctrl}: floor displacements of the NS vs the reference structure")

    ate_series.setdefault(sig, []).append((ctrl, t, np.abs(d - dm)))


def _ate_figures(w: _Writer, study, ate_series):
    for sig, series in ate_series.items():
        fig = _figure(9, 4.6)
        ax = fig.add_subplot(1, 1, 1)
        for ctrl, t, e in series:
            ax.plot(t, e, lw=0.8, label=f"{ctrl} (max {np.max(e):.3g} mm, mean {np.mean(e):.3g} mm)")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel(r"absolute tracking error $|d - d^m|$ [mm]")
        ax.set_title(f"{study}: {sig}\nabsolute tracking error", fontsize=10)
        ax.set_xlim(min(s[1][0] for s in series), max(s[1][-1] for s in series))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        w.save(fig, f"ate_{safe_name(sig)}", f"{sig}: absolute tracking error |d - d^m| of each plotted controller")


def _tracking_study(w: _Writer, folder: Path, max_runs: int):
    df, meta = read_parquet(folder / INDICATORS_FILE)
    cfg = metadata_json(meta, "rths.config") or {}
    study = str(cfg.get("study") or (df["study"].iloc[0] if len(df) else folder.name))
    sampled = [*((cfg.get("perturb") or {}).get("params") or {}), *((cfg.get("sensitivity") or {}).get("params") or {})]
    if sampled:  # one bar per controller (and other sweep point) over every plant sample, not per sample
        from ..results.tables import summarize

        summary = summarize(df, [a for a in axis_columns(df, cfg) if a not in sampled and a != "seed"])
    elif (folder / SUMMARY_FILE).is_file():
        summary, _ = read_parquet(folder / SUMMARY_FILE)
    else:
        from ..results.tables import summarize

        summary = summarize(df, axis_columns(df, cfg))
    axes = axis_columns(summary)
    if cfg.get("perturb"):
        from .robust import distribution_figure

        distribution_figure(w, folder, df, cfg, study)
    if cfg.get("kind") == "sensitivity":
        from .robust import sensitivity_figure

        sensitivity_figure(w, folder, study)
    ctypes = {k: (v or {}).get("type", k) for k, v in (cfg.get("controllers") or {}).items()}
    _bars_mean_std(w, summary, axes, ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct"], study,
                   f"j_bars_{safe_name(study)}", "J1-J3, mean and standard deviation", df=df)
    _bars_mean_std(w, summary, axes, ["ate_max_mm", "ate_mean_mm"], study,
                   f"ate_bars_{safe_name(study)}", "absolute tracking error, mean and standard deviation",
                   ncols=2, df=df)

    def j_number(name: str) -> int:  # N of an indicator jN_..., -1 for another column
        m = _J.match(name)
        return int(m.group(1)) if m else -1

    gcols = sorted({c[:-5] for c in summary.columns if c.endswith("_mean") and j_number(c[:-5]) >= 4}, key=j_number)
    _bars_mean_std(w, summary, axes, gcols, study, f"jglobal_bars_{safe_name(study)}",
                   "vRTHS global indicators, mean and standard deviation", df=df)
    _bars_per_signal(w, df, study)

    selection = None
    if (folder / SELECTION_FILE).is_file():
        try:
            selection = json.loads((folder / SELECTION_FILE).read_text())
        except (OSError, ValueError):
            selection = None
    ate_series: dict = {}
    for row in _history_runs(df, folder / HISTORIES_FOLDER, max_runs, selection, axes):
        h = _read_history(folder / HISTORIES_FOLDER / f"{row['run_id']}.parquet")
        _run_figures(w, study, row, h, ate_series, axes, ctypes.get(str(row["controller"])))
    _ate_figures(w, study, ate_series)
