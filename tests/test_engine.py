"""The two engines of the kernels: numba (compiled) and the same functions as plain Python,
which ``rths run`` takes for an invocation of a few ticks (rths.run.engine). They must give the
same tables and histories, bit for bit, for every built-in block."""

import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from helpers import DOC_EXAMPLES, ROOT, TESTS, rths_process

from rths.run.engine import PLAIN_PYTHON_TICKS, choose_engine, plain_python_is_faster
from rths.run.study import run_study
from rths.study import load_studies

EVERY_BLOCK = TESTS / "data" / "every_builtin_block.yaml"
TIMINGS = {"indicators_s", "kernel_s", "wall_s"}


def _rths(args, env_extra=None, cwd=ROOT, prelude="", exit_code=0):
    """``rths ARGS`` in a new process, as the command runs (rths.cli.main), which must exit with
    ``exit_code``; its stdout, and whether numba was imported."""
    code = (f"import atexit, sys\n{prelude}\nfrom rths.cli import main\n"
            f"sys.argv = ['rths', *{list(map(str, args))!r}]\n"
            "atexit.register(lambda: print('numba imported:', 'numba' in sys.modules))\nmain()\n")
    env = {k: v for k, v in os.environ.items() if k != "RTHS_JIT"}
    env.update(env_extra or {})
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=cwd)
    assert out.returncode == exit_code, out.stderr[-3000:]
    return out.stdout, "numba imported: True" in out.stdout


def _same_frames(a: pd.DataFrame, b: pd.DataFrame, where):
    assert list(a.columns) == list(b.columns), where
    for col in a.columns:
        if col in TIMINGS:
            continue
        x, y = a[col].to_numpy(), b[col].to_numpy()
        if x.dtype.kind == "f":
            assert np.array_equal(x, y, equal_nan=True), f"{where}: {col}"
        else:
            assert list(x) == list(y), f"{where}: {col}"


@pytest.mark.slow
def test_plain_python_gives_the_compiled_numbers_for_every_builtin_block(tmp_path):
    """Every built-in controller on the servo, ideal and benchmark plants, the sensors, both
    vRTHS integrators, sweeps (the ensemble loops) and diverging runs: compiled in this process,
    as plain Python in a process with RTHS_JIT=0; every indicator and history identical."""
    compiled = tmp_path / "numba"
    studies = load_studies(EVERY_BLOCK, [], compiled)
    for study in studies:
        run_study(study, compiled)
    # exit 1: the file has diverging runs
    _, numba_imported = _rths(["run", EVERY_BLOCK, "--out", tmp_path / "python", "-q"], {"RTHS_JIT": "0"},
                              exit_code=1)
    assert not numba_imported
    statuses = set()
    for study in studies:
        a = pd.read_parquet(compiled / study.name / "indicators.parquet")
        b = pd.read_parquet(tmp_path / "python" / study.name / "indicators.parquet")
        _same_frames(a, b, study.name)
        statuses |= set(a["status"])
        histories = compiled / study.name / "histories"
        python_histories = tmp_path / "python" / study.name / "histories"
        files = sorted(p.name for p in histories.glob("*.parquet"))
        assert files and files == sorted(p.name for p in python_histories.glob("*.parquet"))
        for name in files:
            _same_frames(pd.read_parquet(histories / name), pd.read_parquet(python_histories / name),
                         f"{study.name}/{name}")
    assert statuses == {"ok", "diverged"}  # the divergence checks are compared too


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text("study: tiny\nsample_rate_hz: 1024\nsignals:\n"
                    "  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}\n"
                    "controllers:\n  proposed: {kp: 2.0, ki: 1.0}\n")
    return path


@pytest.mark.slow
def test_a_tiny_run_of_the_command_does_not_import_numba(tiny, tmp_path):
    _, numba_imported = _rths(["run", tiny, "--out", tmp_path / "a", "-q"])
    assert not numba_imported
    # the same run over the threshold, or with RTHS_JIT=1, compiles: and gives the same table
    _, numba_imported = _rths(["run", tiny, "--out", tmp_path / "b", "-q"],
                              prelude="import rths.run.engine as e; e.PLAIN_PYTHON_TICKS = 100")
    assert numba_imported
    _, numba_imported = _rths(["run", tiny, "--out", tmp_path / "c", "-q"], {"RTHS_JIT": "1"})
    assert numba_imported
    a, b, c = (pd.read_parquet(tmp_path / x / "tiny" / "indicators.parquet") for x in "abc")
    _same_frames(a, b, "python/numba")
    _same_frames(a, c, "python/RTHS_JIT=1")


def test_the_engine_is_numba_for_long_user_block_tune_and_identify_studies(tiny, tmp_path):
    assert plain_python_is_faster(load_studies(tiny, [], tmp_path))
    # 2048 ticks in all: two runs of 1 s at 1024 Hz are the limit, a third is over it
    two = load_studies(tiny, ["signals.sine.duration_s=1.0"], tmp_path)
    assert sum(r["ticks"] for r in two[0].runs) == PLAIN_PYTHON_TICKS // 2
    assert not plain_python_is_faster(load_studies(tiny, ["signals.sine.duration_s=2.5"], tmp_path))
    user = tmp_path / "user.yaml"
    (tmp_path / "phase_lead_pi.py").write_text((DOC_EXAMPLES / "phase_lead_pi.py").read_text())
    user.write_text(tiny.read_text().replace("proposed: {kp: 2.0, ki: 1.0}",
                                             "mine: {block: phase_lead_pi.py:PhaseLeadPI}"))
    assert not plain_python_is_faster(load_studies(user, [], tmp_path))
    for example in ("paper/identification.yaml", "tune/proposed_gains.yaml"):
        assert not plain_python_is_faster(load_studies(ROOT / "rths" / "examples" / example, [], tmp_path)[:1])


def test_an_explicit_rths_jit_wins_and_a_process_with_kernels_keeps_numba(tiny, tmp_path, monkeypatch):
    studies = load_studies(tiny, [], tmp_path)
    monkeypatch.setenv("RTHS_JIT", "1")
    assert choose_engine(studies) == "numba"
    monkeypatch.setenv("RTHS_JIT", "0")
    assert choose_engine(studies) == "python"
    monkeypatch.delenv("RTHS_JIT")
    import rths.blocks.kernels.plant  # noqa: F401 - this process has compiled kernels

    assert choose_engine(studies) == "numba" and "RTHS_JIT" not in os.environ


def test_the_command_leaves_with_its_exit_code_and_all_its_output(tiny, tmp_path):
    """rths.cli.main ends the process without the interpreter's teardown: the exit code, the
    output and the files must be those of a normal exit."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("study: [\n")
    out = rths_process("validate", bad, cwd=ROOT)
    assert out.returncode == 2 and "1 problem; nothing was run" in out.stderr
    out = rths_process("run", tiny, "--out", tmp_path / "r", cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.rstrip().endswith("tiny: 1 runs: 0 reused, 1 computed, 0 recomputed (stale), 0 failed")
    assert len(pd.read_parquet(tmp_path / "r" / "tiny" / "indicators.parquet")) == 1
    assert rths_process("nosuch", cwd=ROOT).returncode == 2
