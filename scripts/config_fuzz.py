"""Fuzz the config loader: mutants of every bundled example and of feature-rich seeds, loaded as
``rths validate`` loads them, with the loader's catch-all off; prints how many raised a raw
(internal) exception and where.

    python scripts/config_fuzz.py                 # 10^4 mutants, seed 0
    python scripts/config_fuzz.py -n 2000 --seed 3 --keep /tmp/fuzz   # the corpus and each site's mutant kept

The corpus and the mutations are tests/config_mutants.py's (values and structure of the parsed
file, its bytes, and ``--set``/``--only``/``--study`` items made from its own keys, list elements
included); tests/test_config_fuzz.py runs a few hundred of the same mutants. Outcomes: ``loaded``,
``refused`` (rths's own error, naming the file or the command line), and the defects: ``raw`` (an
exception that is not rths's: with the catch-all on, "rths could not check this config ... please
report it"), ``catch-all`` (that message, with --catch-all), ``unplaced`` (an issue naming no file or
command-line item), ``slow`` (more than 20 s). The exit code is 1 when there is a defect.
"""

import argparse
import difflib
import os
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import config_mutants  # noqa: E402 - tests/ is on sys.path from the line above


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("-n", "--mutants", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--show", type=int, default=1, help="tracebacks shown per site (0: none)")
    ap.add_argument("--catch-all", action="store_true", help="leave the loader's catch-all on")
    ap.add_argument("--keep", type=Path, metavar="DIR",
                    help="build the corpus in DIR and keep it, with each site's first mutant beside its seed "
                         "(NAME.siteK.yaml), so that the commands printed can be run again")
    ap.add_argument("--max-runs", type=int, default=5000,
                    help="a study expands to at most this many runs (the real cap is 10^6; this bounds each load)")
    args = ap.parse_args(argv)
    if not args.catch_all:
        os.environ[config_mutants.CATCH_ALL_SWITCH] = "1"
        os.environ["RTHS_DEBUG"] = "1"  # the same switch's earlier name (a checkout before RTHS_NO_CATCH_ALL)
    import rths.study.expand as expand

    expand.MAX_RUNS = args.max_runs
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="rths-fuzz-") as tmp:
        folder = Path(tmp) if args.keep is None else args.keep
        folder.mkdir(parents=True, exist_ok=True)
        corpus = config_mutants.build_corpus(folder)
        print(f"{len(corpus)} seeds: {', '.join(sorted(corpus))}")
        for name, text in corpus.items():  # every seed is a valid config
            out = config_mutants.check(folder, config_mutants.Mutant(name, text))
            if out.kind != "loaded":
                print(f"seed {name} does not load: {out.kind}: {out.detail}")
                return 2

        def report(i, counts):
            if i % 500 == 0:
                print(f"  {i} mutants, {time.perf_counter() - t0:.0f} s: {dict(sorted(counts.items()))}", flush=True)

        counts, sites = config_mutants.run(folder, corpus, args.mutants, args.seed, report)
        for name, text in corpus.items():
            (folder / name).write_bytes(text)  # the seeds as they were
        if args.keep is not None:
            for k, (_, mutant, _) in enumerate(sites.values(), start=1):
                saved = Path(mutant.name).with_suffix(f".site{k}.yaml").as_posix()
                (folder / saved).write_bytes(mutant.data)
                mutant.name = saved
    raw = counts.get("raw", 0) + counts.get("catch-all", 0)
    print(f"\n{args.mutants} mutants (seed {args.seed}) in {time.perf_counter() - t0:.0f} s: "
          + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    print(f"raw exceptions (internal errors reaching the catch-all): {raw}; distinct sites: "
          f"{sum(k.startswith(('raw', 'catch-all')) for k in sites)}")
    for key, (count, mutant, out) in sorted(sites.items(), key=lambda kv: -kv[1][0]):
        seed_name = re.sub(r"\.site\d+\.yaml$", ".yaml", mutant.name)
        print(f"\n{count:6d}  {key}\n        {mutant.how} mutant of {seed_name}: "
              f"{mutant.command(args.keep if args.keep is not None else 'DIR')}")
        if args.show:  # the mutant, as a diff of its seed, and what it raised
            seed = config_mutants.seed_as_written(config_mutants.Mutant(seed_name, b"", how=mutant.how), corpus)
            diff = list(difflib.unified_diff(seed.decode("utf-8", "replace").splitlines(),
                                             mutant.data.decode("utf-8", "replace").splitlines(),
                                             f"seed/{mutant.name}", f"mutant/{mutant.name}", n=1, lineterm=""))
            print("        " + "\n        ".join(diff[:40] + (["..."] if len(diff) > 40 else [])))
            print("        " + out.detail.strip().replace("\n", "\n        ")[-3000:])
    return 1 if sites else 0


if __name__ == "__main__":
    sys.exit(main())
