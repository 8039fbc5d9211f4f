"""The README's tables of the RTHS benchmark study, from its indicator table.

    python scripts/benchmark_tables.py [RESULTS_DIR/benchmark] [--case 1] [--record el_centro] [--profile silva2020]

Prints, as Markdown: J1-J9 mean +/- standard deviation (ddof 1) per controller over the trials whose
run is ``ok`` (case and record given; the benchmark's criteria by default), the nominal trial alone,
the statuses per controller (over every case, record and trial of the profile), and the rankings
(by J2, by J4, and by the mean rank over J1-J9 of the trial means; controllers with fewer than half
their trials ok are ranked after the others, by their ok fraction).
"""

import argparse
import sys
from pathlib import Path

import pandas as pd

J = {"silva2020": ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct", "j4_nrms_floor1_pct", "j5_peak_floor1_pct",
                   "j6_nrms_floor2_pct", "j7_nrms_floor3_pct", "j8_peak_floor2_pct", "j9_peak_floor3_pct"],
     "seed": ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct", "j4_nrms_floor1_pct", "j5_nrms_floor2_pct",
              "j6_nrms_floor3_pct", "j7_peak_floor1_pct", "j8_peak_floor2_pct", "j9_peak_floor3_pct"]}


def fmt(v):
    if v != v:
        return "-"
    a = abs(v)
    return f"{v:.4g}" if a >= 100 else f"{v:.2f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", nargs="?", default="results/benchmark")
    ap.add_argument("--case", type=int, default=1)
    ap.add_argument("--record", default="el_centro")
    ap.add_argument("--profile", default="silva2020", choices=list(J))
    args = ap.parse_args()
    df = pd.read_parquet(Path(args.study) / "indicators.parquet")
    df = df[df["indicators.profile"] == args.profile]
    cols = J[args.profile]
    order = list(dict.fromkeys(df["controller"]))
    sel = df[(df["benchmark_case"] == args.case) & (df["record"] == args.record)]
    n_trials = sel["trial"].nunique()

    print(f"### case {args.case}, {args.record}, {n_trials} trials, profile {args.profile}: "
          "mean ± std over the ok trials\n")
    print("| controller | ok | " + " | ".join(c.split("_")[0].upper() for c in cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    means = {}
    for ctrl in order:
        g = sel[sel["controller"] == ctrl]
        ok = g[g["status"] == "ok"]
        means[ctrl] = (len(ok) / len(g), ok[cols].mean())
        cells = [f"{fmt(ok[c].mean())} ± {fmt(ok[c].std())}" if len(ok) > 1 else fmt(ok[c].mean()) if len(ok) else "-"
                 for c in cols]
        print(f"| `{ctrl}` | {len(ok)}/{len(g)} | " + " | ".join(cells) + " |")

    print("\n### the nominal trial alone\n")
    print("| controller | status | " + " | ".join(c.split("_")[0].upper() for c in cols) + " |")
    print("|---|---|" + "---|" * len(cols))
    for ctrl in order:
        r = sel[(sel["controller"] == ctrl) & (sel["trial"] == 0)].iloc[0]
        extra = f" ({fmt(r['fail_time_s'])} s)" if r["status"] != "ok" else ""
        print(f"| `{ctrl}` | {r['status']}{extra} | " + " | ".join(fmt(r[c]) for c in cols) + " |")

    print(f"\n### statuses per controller: every case, record and trial ({df['benchmark_case'].nunique()} x "
          f"{df['record'].nunique()} x {df['trial'].nunique()} runs each)\n")
    statuses = sorted(df["status"].unique(), key=lambda s: (s != "ok", s))
    print("| controller | " + " | ".join(statuses)
          + " | first capacity time [s]: median (min) | force at it [N]: median |")
    print("|---|" + "---|" * (len(statuses) + 2))
    for ctrl in order:
        g = df[df["controller"] == ctrl]
        counts = g["status"].value_counts()
        cap = g[g["status"].str.endswith("_capacity")]
        t = f"{cap['fail_time_s'].median():.2f} ({cap['fail_time_s'].min():.2f})" if len(cap) else "-"
        f = f"{cap['capacity_value'].abs().median():.0f}" if len(cap) and "capacity_value" in cap else "-"
        print(f"| `{ctrl}` | " + " | ".join(str(int(counts.get(s, 0))) for s in statuses) + f" | {t} | {f} |")

    print(f"\n### rankings (case {args.case}, {args.record}; trial means of the ok runs)\n")
    ranked = [c for c in order if means[c][0] >= 0.5]
    rest = sorted([c for c in order if means[c][0] < 0.5], key=lambda c: -means[c][0])
    for name, col in (("J2 (tracking)", "j2_nrms_pct"), ("J4 (floor 1 against the reference)", "j4_nrms_floor1_pct")):
        best = sorted(ranked, key=lambda c: means[c][1][col])
        print(f"- by {name}: " + ", ".join(f"`{c}` {fmt(means[c][1][col])}" for c in best)
              + ("; then, most trials not ok: " + ", ".join(f"`{c}` ({means[c][0]:.0%} ok)" for c in rest)
                 if rest else ""))
    ranks = pd.DataFrame({c: means[c][1] for c in ranked}).T[cols].rank(axis=0).mean(axis=1).sort_values()
    print("- by the mean rank over J1-J9: " + ", ".join(f"`{c}` {v:.1f}" for c, v in ranks.items())
          + ("; then " + ", ".join(f"`{c}`" for c in rest) if rest else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
