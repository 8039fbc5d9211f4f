"""Printing the robustness tables of a study: the paired summary (``paired.parquet``) and the
Sobol indices (``sensitivity.parquet``), as ``rths run`` shows them."""

from __future__ import annotations

import math
from pathlib import Path


def _num(v, digits=4):
    try:
        v = float(v)
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(v):
        return "-"
    if math.isinf(v):
        return "inf"
    return f"{v:.{digits}g}"


def _ci(r, name, digits=4):
    lo, hi = r.get(name + "_lo"), r.get(name + "_hi")
    if _num(lo) == "-" and _num(hi) == "-":  # no interval (one plant: the nominal trial)
        return _num(r[name], digits)
    return f"{_num(r[name], digits)} [{_num(lo, digits)}, {_num(hi, digits)}]"


def paired_lines(table) -> list[str]:
    """The paired summary as text lines (one block per indicator); the nominal trial's rows
    (``trials`` = ``nominal``) are marked and have no interval."""
    qs = [c for c in table.columns if c.startswith("q") and not c.endswith(("_lo", "_hi"))]
    wins = [c for c in table.columns if c.startswith("win_vs_") and not c.endswith(("_lo", "_hi"))]
    extra = [c for c in table.columns[:list(table.columns).index("controller")] if c != "trials"]
    lines = []
    for ind, part in table.groupby("indicator", sort=False):
        lines.append(f"{ind}: mean over ok runs, quantiles with failures as inf, [95 % bootstrap interval over the "
                     f"drawn plant samples]" + ("; nominal: the nominal trial alone, paired on its cases"
                                               if "trials" in part and (part["trials"] == "nominal").any() else ""))
        for _, r in part.iterrows():
            head = "".join(f"{k}={_num(r[k])} " for k in extra) + str(r["controller"])
            if r.get("trials") == "nominal":
                head = "nominal " + head
            cells = [f"fail {r['n_failed']}/{r['n_runs']}", f"mean {_ci(r, 'mean')}",
                     *[f"{q} {_ci(r, q)}" for q in qs],
                     *[f"wins vs {w[len('win_vs_'):]} {_ci(r, w, 3)}" for w in wins if r[w] == r[w]]]
            lines.append(f"  {head:14s} " + "  ".join(cells))
    return lines


def print_paired(root: Path, console) -> None:
    """Print ``root/paired.parquet`` when it exists."""
    import pandas as pd

    from ..results.layout import PAIRED_FILE

    path = Path(root) / PAIRED_FILE
    if not path.is_file():
        return
    console.print("paired comparison (same plant samples, records and noise seeds for every controller):",
                  markup=False, highlight=False)
    for line in paired_lines(pd.read_parquet(path)):
        console.print(line, markup=False, highlight=False, soft_wrap=True)


def print_sensitivity(root: Path, console) -> None:
    """Print ``root/sensitivity.parquet`` when it exists."""
    import pandas as pd

    from ..results.layout import SENSITIVITY_FILE

    path = Path(root) / SENSITIVITY_FILE
    if not path.is_file():
        return
    table = pd.read_parquet(path)
    for (ctrl, sig), part in table.groupby(["controller", "signal"], sort=False):
        r0 = part.iloc[0]
        console.print(f"Sobol indices of {r0['indicator']} ({ctrl}, {sig}; {r0['n_runs']} runs, "
                      f"{r0['n_failed']} failed): S1 [+- conf], ST [+- conf]", markup=False, highlight=False)
        for _, r in part.iterrows():
            console.print(f"  {r['parameter']:28s} S1 {_num(r['S1'], 3):>7s} +- {_num(r['S1_conf'], 2):<6s} "
                          f"ST {_num(r['ST'], 3):>7s} +- {_num(r['ST_conf'], 2)}", markup=False, highlight=False)
