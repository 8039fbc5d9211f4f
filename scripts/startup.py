"""Start-up of the command line, paired in one measurement (issue "Open blocks", item 6).

Times, interleaved and repeated (medians; this machine is noisy), each in a new process:

* ``python -c "import numpy, scipy, pandas, pyarrow"``: the yardstick;
* ``rths --help`` and ``rths validate`` of a one-run config (0.5 s of a 2 Hz sine, ``proposed``);
* ``rths run`` of that config into a new folder: the engine rths chooses for it (plain Python,
  rths.run.engine), and the same run with ``RTHS_JIT=1`` (numba, from a warm cache).

Every command is run once before the timing (numba's cache, the stored matrix exponential and
Python's bytecode are warm, as for a user's second run). The interpreter and ``rths`` are called
by path (``sys.executable`` and the ``rths`` script beside it), not through a shim.

    python scripts/startup.py [--repeats 9]
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CONFIG = """study: tiny
sample_rate_hz: 1024
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
controllers:
  proposed: {kp: 2.0, ki: 1.0}
"""


def _rths():
    script = Path(sys.executable).with_name("rths")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "rths"]


def _timed(cmd, env):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=9, help="timings of each command (default 9)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="rths-startup-"))
    try:
        cfg = tmp / "one.yaml"
        cfg.write_text(CONFIG)
        env = {k: v for k, v in os.environ.items() if k != "RTHS_JIT"}
        numba_env = dict(env, RTHS_JIT="1")
        rths = _rths()
        counter = iter(range(10**6))

        def run_command():  # a fresh output folder each time
            return [*rths, "run", str(cfg), "--out", str(tmp / f"o{next(counter)}")]

        commands = {
            "import numpy, scipy, pandas, pyarrow": (
                lambda: [sys.executable, "-c", "import numpy, scipy, pandas, pyarrow"], env),
            "rths --help": (lambda: [*rths, "--help"], env),
            "rths validate": (lambda: [*rths, "validate", str(cfg)], env),
            "rths run (auto: plain Python)": (run_command, env),
            "rths run, RTHS_JIT=1 (numba)": (run_command, numba_env),
        }
        for make, e in commands.values():  # warm every cache once
            _timed(make(), e)
        times = {name: [] for name in commands}
        for _ in range(args.repeats):
            for name, (make, e) in commands.items():
                times[name].append(_timed(make(), e))
        base = statistics.median(times["import numpy, scipy, pandas, pyarrow"])
        print(f"{'command':40s} {'median s':>9s} {'min s':>7s} {'/ imports':>10s}")
        for name, ts in times.items():
            med = statistics.median(ts)
            print(f"{name:40s} {med:9.3f} {min(ts):7.3f} {med / base:9.2f}x")
        print(f"({args.repeats} interleaved timings each, {sys.executable})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
