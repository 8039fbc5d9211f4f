"""Table 3 of the RTHS benchmark, case 1, over many noise sequences: how much of J1-J9's distance
from the published values is the noise sequence (MATLAB's generator drew another one than numpy's).

    python scripts/table3_noise.py [N_SEEDS] [--out DIR]

Runs ``example:benchmark/table3`` case 1 with the study seeds 1..N (each a noise sequence of the
shared LVDT / load-cell noise) and prints each criterion's mean, standard deviation, range and the
fraction of seeds at or above the published value.
"""

import argparse
import tempfile

import pandas as pd

from rths.bundled import example_path
from rths.run.study import run_study
from rths.study.load import load_study

PUBLISHED = {"j1_delay_ms": 4.6, "j2_nrms_pct": 10.4, "j3_peak_pct": 11.5, "j4_nrms_floor1_pct": 36.1,
             "j5_peak_floor1_pct": 19.0, "j6_nrms_floor2_pct": 32.3, "j7_nrms_floor3_pct": 32.4,
             "j8_peak_floor2_pct": 14.8, "j9_peak_floor3_pct": 14.8}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("n_seeds", nargs="?", type=int, default=40)
    ap.add_argument("--out", default=None, help="results folder (default: a temporary one)")
    args = ap.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="table3_noise_")
    rows = []
    for seed in range(1, args.n_seeds + 1):
        study = load_study(example_path("benchmark/table3"),
                           [f"seed={seed}", "sweep.vrths.structure.benchmark_case=[1]"])
        rows.append(run_study(study, out, 1).table.iloc[0])
    d = pd.DataFrame(rows)
    print(f"Table 3 case 1 over {len(d)} noise sequences (study seeds 1..{args.n_seeds}), published protocol")
    print(f"{'criterion':22s} {'published':>9s} {'mean':>8s} {'std':>7s} {'min':>8s} {'max':>8s} {'mean/pub-1':>10s} "
          f"{'>= pub':>6s}")
    for col, pub in PUBLISHED.items():
        v = d[col]
        print(f"{col:22s} {pub:9.2f} {v.mean():8.3f} {v.std():7.3f} {v.min():8.3f} {v.max():8.3f} "
              f"{v.mean() / pub - 1:+10.2%} {(v >= pub).mean():6.2f}")


if __name__ == "__main__":
    main()
