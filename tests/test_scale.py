"""Sweeps at scale: identical tables whichever executor ran them, resume after SIGKILL,
failures as rows, a Dask worker lost mid-sweep, and the paper's parameter-study configs."""

import os
import random
import signal
import subprocess
import sys
import textwrap
import time

import pandas as pd
import pytest
from helpers import indicators, invoke, rths_process, write

from rths.columns import MEASUREMENT_COLUMNS
from rths.run import execute as execute_mod
from rths.study import load_study

MEASURED = MEASUREMENT_COLUMNS  # timings differ between executions; every other column must not

SWEEP = """\
study: scale
seed: 7
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0, ramp_s: 0.2}
  chirp: {type: chirp, f0_hz: 0.5, f1_hz: 6.0, amplitude_m: 0.005, duration_s: 1.0}
controllers:
  im: {}
  proposed: {}
sweep:
  controllers.proposed.kp: {start: 0.5, stop: 2.0, step: 0.5}
  zip:
    controllers.proposed.qf_P0: [0.8, 1.2]
    controllers.proposed.qf_R: [5.0, 10.0]
perturb:
  samples: 2
  params:
    plant.actuator.m: {dist: normal, rel_std: 0.05}
"""


def table(out):
    df = indicators(out, "scale")
    return df[[c for c in df.columns if c not in MEASURED]]


def run(cfg, out, *extra, exit_code=0):
    res = invoke("run", cfg, "--out", out, "-q", *extra)
    assert res.exit_code == exit_code, res.output
    return table(out)


def run_subprocess(cfg, out, *extra):
    # Dask's event loops are kept out of the test process (one LocalCluster per process)
    proc = rths_process("run", cfg, "--out", out, "-q", *extra)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return table(out)


# a longer sweep for the tests that interrupt one: 2 signals x (1 + 4 x 2) x 10 draws = 180 runs
LONG = SWEEP.replace("samples: 2", "samples: 10").replace("duration_s: 1.0", "duration_s: 4.0")


def test_expansion_and_seeds(tmp_path):
    study = load_study(write(tmp_path, SWEEP))
    # 2 signals x (im + proposed x 4 kp x 2 zip) x 2 draws
    assert len(study.runs) == 2 * (1 + 4 * 2) * 2
    seeds = {r["params"]["seed"] for r in study.runs}
    assert len(seeds) == 2
    # same study seed, same draws; another seed, other draws
    again = load_study(write(tmp_path, SWEEP))
    assert [r["run_id"] for r in again.runs] == [r["run_id"] for r in study.runs]
    other = load_study(write(tmp_path, SWEEP.replace("seed: 7", "seed: 8")))
    assert {r["params"]["seed"] for r in other.runs}.isdisjoint(seeds)


@pytest.mark.slow
def test_serial_processes_and_dask_give_identical_tables(tmp_path):
    cfg = write(tmp_path, SWEEP)
    serial = run(cfg, tmp_path / "serial", "--executor", "serial")
    pool = run(cfg, tmp_path / "pool", "--jobs", "2")
    dask = run_subprocess(cfg, tmp_path / "dask", "--executor", "dask", "--local-workers", "2")
    assert len(serial) == 36 and (serial.status == "ok").all()
    pd.testing.assert_frame_equal(serial, pool, check_exact=True)
    pd.testing.assert_frame_equal(serial, dask, check_exact=True)
    assert serial["seed"].nunique() == 2 and serial["plant.actuator.m"].nunique() == 2


@pytest.mark.slow
def test_sigkill_at_a_random_moment_then_resume_gives_the_same_table(tmp_path):
    cfg = write(tmp_path, LONG)
    reference = run(cfg, tmp_path / "ref", "--executor", "serial")
    total = len(reference)
    out = tmp_path / "killed"
    runs_dir = out / "scale" / "runs"
    cmd = [sys.executable, "-m", "rths", "run", str(cfg), "--out", str(out), "-q", "--jobs", "2"]
    proc = subprocess.Popen(cmd, start_new_session=True)
    # once runs are being stored, kill the whole process group at a random moment
    target = random.randint(1, total // 2)
    deadline = time.time() + 300
    while time.time() < deadline and len(list(runs_dir.glob("*.json"))) < target and proc.poll() is None:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = len(list(runs_dir.glob("*.json")))
    assert 0 < partial < total, f"killed after {partial} of {total} runs"
    resumed = run(cfg, out, "--jobs", "2")
    pd.testing.assert_frame_equal(reference, resumed, check_exact=True)


def test_a_run_that_raises_leaves_the_others_intact(tmp_path, monkeypatch):
    cfg = write(tmp_path, SWEEP)
    real = execute_mod.prepare_run

    def flaky(p, base_dir, row):
        if row["signal"] == "chirp" and p["params"]["controller"]["type"] == "im":
            raise RuntimeError("forced failure")
        return real(p, base_dir, row)

    monkeypatch.setattr(execute_mod, "prepare_run", flaky)
    df = run(cfg, tmp_path / "out", "--executor", "serial", exit_code=1)  # the 2 error rows: exit 1
    bad = df[df.status == "error"]
    assert len(bad) == 2 and set(bad.signal) == {"chirp"} and set(bad.controller) == {"im"}
    assert bad.message.str.contains("forced failure").all()
    assert (df[df.status != "error"].status == "ok").all() and len(df) == 36


@pytest.mark.slow
def test_a_dask_worker_killed_mid_sweep_loses_no_run(tmp_path):
    cfg = write(tmp_path, LONG)
    reference = run(cfg, tmp_path / "ref", "--executor", "serial")
    script = textwrap.dedent(f"""
        import os, signal, subprocess, sys, threading, time
        from pathlib import Path
        from dask.distributed import Client, LocalCluster
        if __name__ == "__main__":
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                              dashboard_address=None) as cluster, Client(cluster) as client:
                pids = list(client.run(os.getpid).values())
                runs_dir = Path({str(tmp_path / "dask" / "scale" / "runs")!r})
                proc = subprocess.Popen([sys.executable, "-m", "rths", "run", {str(cfg)!r}, "--out",
                                         {str(tmp_path / "dask")!r}, "-q", "--executor", "dask",
                                         "--scheduler", cluster.scheduler_address])
                while len(list(runs_dir.glob("*.json"))) < 5 and proc.poll() is None:
                    time.sleep(0.01)
                killed = proc.poll() is None
                os.kill(pids[0], signal.SIGKILL)   # a worker dies mid-sweep
                print("killed mid-sweep" if killed else "sweep already done")
                sys.exit(proc.wait())
        """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "killed mid-sweep" in done.stdout
    pd.testing.assert_frame_equal(reference, table(tmp_path / "dask"), check_exact=True)


def test_executor_options_are_checked(tmp_path):
    cfg = write(tmp_path, SWEEP)
    res = invoke("run", cfg, "--out", tmp_path, "--local-workers", "2")
    assert res.exit_code == 2 and "--executor dask" in res.output
    res = invoke("run", cfg, "--out", tmp_path, "--executor", "mpi")
    assert res.exit_code == 2 and "expected auto, serial, processes or dask" in res.output


def test_bad_perturbation(tmp_path):
    cfg = write(tmp_path, SWEEP.replace("{dist: normal, rel_std: 0.05}", "{dist: normal}"))
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and "perturb.params.plant.actuator.m" in res.output and "std or rel_std" in res.output
    cfg = write(tmp_path, SWEEP.replace("plant.actuator.m:", "plant.model:"))
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and "expected a numeric parameter" in res.output


@pytest.mark.parametrize("name, runs", [("kf_initial", 33 + 39 + 30), ("im_order", 24), ("error_model_size", 12)])
def test_paper_parameter_study_configs_validate(name, runs):
    res = invoke("validate", f"example:paper/{name}")
    assert res.exit_code == 0, res.output
    counts = [int(w) for line in res.output.splitlines() for w, nxt in zip(line.split(), line.split()[1:])
              if nxt == "runs"]
    assert sum(counts) == runs
