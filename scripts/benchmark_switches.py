"""What each switch of the benchmark's published protocol moves: Table 3's case (the sample
controller, building case 1, El Centro x 0.4, the nominal trial) under the published protocol,
with one switch flipped at a time, and under the ``rths`` protocol.

    python scripts/benchmark_switches.py [--case N] [--out DIR]

Each line is a ``--set`` override of ``example:benchmark/table3``; J1 in ms, the others in %.
"""

import argparse
import tempfile

from rths.bundled import example_path
from rths.run.study import run_study
from rths.study.load import load_study

VARIANTS = [
    ("published", []),
    ("force_delay_ticks: 0", ["vrths.partition={type: silva2020, force_delay_ticks: 0}"]),
    ("streams: independent", ["sensors=[{type: band_limited_noise, streams: independent}, {type: converter, "
                               "measured: false}]"]),
    ("pad_s: 10", ["vrths.pad_s=10"]),
    ("floor1: substructure", ["indicators.floor1=substructure"]),
    ("protocol: rths", ["vrths.protocol=rths"]),
]
COLUMNS = ["j1_delay_ms", "j2_nrms_pct", "j3_peak_pct", "j4_nrms_floor1_pct", "j5_peak_floor1_pct",
           "j6_nrms_floor2_pct", "j7_nrms_floor3_pct", "j8_peak_floor2_pct", "j9_peak_floor3_pct"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, default=1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="benchmark_switches_")
    print(f"{'variant':24s} " + " ".join(f"{c.split('_')[0].upper():>6s}" for c in COLUMNS))
    for label, sets in VARIANTS:
        study = load_study(example_path("benchmark/table3"),
                           [*sets, f"sweep.vrths.structure.benchmark_case=[{args.case}]"])
        row = run_study(study, out, 1).table.iloc[0]
        print(f"{label:24s} " + " ".join(f"{row[c]:6.2f}" for c in COLUMNS))


if __name__ == "__main__":
    main()
