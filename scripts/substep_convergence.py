"""Sub-step convergence study for the plant's RK4 integration (model-spec Defaults table).

For each sub-step count n, every quickstart run (2 Hz sine 30 s, 0.1-10 Hz chirp 60 s, 5 mm,
and a virtual RTHS of the 3-story frame, each through none / im / aem_ac / proposed, 1024 Hz)
is simulated with n and with 4n sub-steps, through the runner's own path (the same parameters
but ``substeps``); the default is the smallest n whose J2 changes by less than 0.1 % (relative)
in every run.

    python scripts/substep_convergence.py [--config CONFIG]   (default: the bundled example:quickstart)
"""

import argparse

from rths.bundled import example_path, resolve_config
from rths.run.execute import execute_run
from rths.study import load_study


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(example_path("quickstart")))
    ap.add_argument("--counts", default="2,4,8,16,32")
    args = ap.parse_args()
    study = load_study(resolve_config(args.config))  # a file or example:NAME
    counts = [int(c) for c in args.counts.split(",")]
    cache = {}

    def j2(run, n):
        key = (run["run_id"], n)
        if key not in cache:
            row = execute_run(dict(run, params=dict(run["params"], substeps=n)), str(study.base_dir), None)
            if row["status"] != "ok":
                raise SystemExit(f"{run['signal']}/{run['controller']} at {n} sub-steps: "
                                 f"{row['status']}: {row['message']}")
            cache[key] = row["j2_nrms_pct"]
        return cache[key]

    print(f"{'n_sub':>6} {'vs':>4}  " + "  ".join(f"{r['signal'][:8]}/{r['controller'][:8]:<8}" for r in study.runs)
          + "   max |dJ2|/J2")
    chosen = None
    for n in counts:
        rel = [abs(j2(r, n) - j2(r, 4 * n)) / j2(r, 4 * n) for r in study.runs]
        print(f"{n:>6} {4 * n:>4}  " + "  ".join(f"{100 * x:>17.4f}%" for x in rel) + f"   {100 * max(rel):.4f}%")
        if chosen is None and max(rel) < 1e-3:
            chosen = n
    print(f"smallest sub-step count with every |dJ2|/J2 < 0.1 %: {chosen}")


if __name__ == "__main__":
    main()
