"""Figures of the robustness studies: indicator distributions of a perturbed study (ECDF per
controller), Sobol indices of a sensitivity study, and a tune's trials."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..results.layout import PAIRED_FILE, SENSITIVITY_FILE, TRIALS_FILE
from ..status import RunStatus
from .common import _figure, _Writer, indicator_label, read_parquet, safe_name


def _ecdf(values):
    """(x, F) of the empirical distribution of finite ``values`` over ``n_total`` runs: the
    curve stops at 1 - failure fraction (failures are +inf, beyond any x)."""
    finite = np.sort(values[np.isfinite(values)])
    n = len(values)
    return finite, np.arange(1, len(finite) + 1) / max(n, 1)


def distribution_figure(w: _Writer, folder: Path, df, cfg: dict, study: str):
    """``j_distribution_<study>.png``: the ECDF of each paired indicator per controller over the
    plant samples and cases, failures counted as beyond every value (the curve ends below 1)."""
    paired = None
    if (folder / PAIRED_FILE).is_file():
        paired, _ = read_parquet(folder / PAIRED_FILE)
    indicators = list(dict.fromkeys(paired["indicator"])) if paired is not None and len(paired) else \
        [c for c in ("j2_nrms_pct", "j3_peak_pct") if c in df.columns]
    indicators = [c for c in indicators if c in df.columns]
    if not indicators:
        return
    controllers = list(dict.fromkeys(df["controller"]))
    n = len(indicators)
    ncols = min(n, 2)
    nrows = -(-n // ncols)
    fig = _figure(6.0 * ncols, 3.6 * nrows + 0.8)
    failed = (df["status"] != RunStatus.OK).to_numpy()
    for i, ind in enumerate(indicators):
        ax = fig.add_subplot(nrows, ncols, i + 1)
        for j, ctrl in enumerate(controllers):
            sel = (df["controller"] == ctrl).to_numpy()
            v = df[ind].to_numpy(float)[sel].copy()
            v[failed[sel]] = np.inf
            x, f = _ecdf(v)
            nf = int(failed[sel].sum())
            label = f"{ctrl} (n = {sel.sum()}" + (f", {nf} failed" if nf else "") + ")"
            if len(x):
                ax.step(x, f, where="post", color=f"C{j}", label=label)
                med = np.quantile(x, 0.5 / max(f[-1], 1e-12)) if f[-1] >= 0.5 else np.nan
                if med == med:
                    ax.axvline(med, color=f"C{j}", lw=0.8, ls=":")
            else:
                ax.plot([], [], color=f"C{j}", label=label)
        for q in (0.5, 0.9):
            ax.axhline(q, color="0.6", lw=0.6, ls="--")
        vals = df[ind].to_numpy(float)[~failed]
        vals = vals[np.isfinite(vals)]
        if len(vals) > 1 and vals.min() > 0 and vals.max() / vals.min() > 30:
            ax.set_xscale("log")  # a heavy tail (a few plants near instability) would flatten the rest
        ax.set_xlabel(indicator_label(ind))
        ax.set_ylabel("fraction of runs <= x")
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    samples = (cfg.get("perturb") or {}).get("samples")
    fig.suptitle(f"{study}: distributions over {samples or 'the'} plant samples (paired: the same plants, "
                 f"records and noise for every controller)", fontsize=10)
    w.save(fig, f"j_distribution_{safe_name(study)}",
           "empirical distribution (ECDF) of each indicator per controller over the plant samples and cases; "
           "failures (diverged, error) count as beyond every value, so a curve ends at 1 - failure rate; "
           "dotted lines: medians")


def sensitivity_figure(w: _Writer, folder: Path, study: str):
    """``sobol_<study>.png``: first-order and total Sobol indices with their confidence intervals."""
    if not (folder / SENSITIVITY_FILE).is_file():
        return
    table, _ = read_parquet(folder / SENSITIVITY_FILE)
    groups = list(table.groupby(["controller", "signal"], sort=False))
    if not groups:
        return
    fig = _figure(max(6.0, 1.1 * table["parameter"].nunique() + 3), 3.4 * len(groups) + 0.8)
    for i, ((ctrl, sig), part) in enumerate(groups):
        ax = fig.add_subplot(len(groups), 1, i + 1)
        x = np.arange(len(part))
        ax.bar(x - 0.2, part["S1"].to_numpy(float), 0.4, yerr=part["S1_conf"].to_numpy(float), capsize=3,
               label="first order S1")
        ax.bar(x + 0.2, part["ST"].to_numpy(float), 0.4, yerr=part["ST_conf"].to_numpy(float), capsize=3,
               label="total ST")
        ax.set_xticks(x, [p.replace("plant.", "") for p in part["parameter"]], rotation=20, ha="right", fontsize=8)
        ax.set_ylabel("Sobol index")
        ax.axhline(0, color="0.3", lw=0.6)
        r0 = part.iloc[0]
        ax.set_title(f"{indicator_label(r0['indicator'])}: {ctrl}, {sig} ({r0['n_runs']} runs, "
                     f"{r0['n_failed']} failed)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        if i == 0:
            ax.legend(fontsize=8)
    fig.suptitle(f"{study}: Sobol indices (SALib; bars: confidence intervals)", fontsize=10)
    w.save(fig, f"sobol_{safe_name(study)}", f"Sobol first-order and total indices per parameter ({SENSITIVITY_FILE})")


def tune_figures(w: _Writer, folder: Path):
    """``tune_<study>.png``: each trial's objective with its interval, the best so far and the
    baseline (configured values); beside it the objective against each tuned parameter."""
    import json

    df, meta = read_parquet(folder / TRIALS_FILE)
    cfg = json.loads(meta.get("rths.config", "{}") or "{}")
    study = str(cfg.get("study") or folder.name)
    tune = cfg.get("tune") or {}
    cols = list(df.columns)
    params = cols[cols.index("status") + 1:cols.index("objective")]  # in the config's order
    trials = df[df["role"] == "trial"]
    base = df[df["role"] == "baseline"]
    npan = 1 + len(params)
    fig = _figure(min(4.2 * npan + 2, 20), 4.2)
    ax = fig.add_subplot(1, npan, 1)
    y = trials["objective"].to_numpy(float)
    lo, hi = trials["objective_lo"].to_numpy(float), trials["objective_hi"].to_numpy(float)
    finite = np.isfinite(y)
    ax.errorbar(trials["trial"].to_numpy()[finite], y[finite],
                yerr=[np.clip(y - lo, 0, None)[finite], np.clip(hi - y, 0, None)[finite]],
                fmt="o", ms=3, lw=0.6, label="trial (95 % interval)")
    ax.step(trials["trial"], trials["best_so_far"], where="post", color="k", lw=1.2, label="best so far")
    if len(base):
        b = base.iloc[0]
        ax.axhline(b["objective"], color="tab:red", lw=1, label="configured values")
        if np.isfinite(b["objective_lo"]):
            ax.axhspan(b["objective_lo"], b["objective_hi"], color="tab:red", alpha=0.15)
    obj = tune.get("objective") or {}
    stat = obj.get("statistic", "mean")
    stat = f"q{obj.get('q'):g}" if stat == "quantile" and obj.get("q") else stat
    pos = y[finite & (y > 0)]
    if len(pos) > 1 and pos.max() / pos.min() > 30:  # a few unstable trials would flatten the rest
        ax.set_yscale("log")
    ax.set_xlabel("trial")
    ax.set_ylabel(f"{stat} {indicator_label(obj.get('indicator', 'j2_nrms_pct'))}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    for i, p in enumerate(params):
        axp = fig.add_subplot(1, npan, i + 2, sharey=ax)
        vals = trials[p]
        try:
            xv = vals.to_numpy(float)
        except (TypeError, ValueError):
            xv = np.asarray(vals.astype(str).astype("category").cat.codes, float)
        axp.scatter(xv[finite], y[finite], s=10, c=trials["trial"].to_numpy()[finite], cmap="viridis")
        if (tune.get("params") or {}).get(p, {}).get("log"):
            axp.set_xscale("log")
        if len(base):
            axp.axhline(base.iloc[0]["objective"], color="tab:red", lw=1)
        axp.set_xlabel(p)
        axp.grid(alpha=0.3)
    fig.suptitle(f"{study}: tune of {tune.get('controller', '?')} ({len(trials)} trials, "
                 f"{(tune.get('optimiser') or {}).get('name', '?')})", fontsize=10)
    w.save(fig, f"tune_{safe_name(study)}", f"objective per trial and against each tuned parameter ({TRIALS_FILE})")
