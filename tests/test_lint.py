"""The code's habits, checked with the tests: ruff (``[tool.ruff]`` in pyproject.toml) finds
nothing in the package, the tests and the scripts, and mypy (``[tool.mypy]``: the package, its
core modules as ``--strict`` checks them) finds no error. Each runs as a developer runs it, from
the repository's root; its report is the failure's message."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> tuple[int, str]:
    proc = subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True)
    return proc.returncode, proc.stdout + proc.stderr


def test_ruff_finds_nothing():
    code, out = _run("ruff", "check", "rths", "tests", "scripts")
    assert code == 0, f"ruff check rths tests scripts (exit {code}):\n{out}"


def test_mypy_finds_nothing():
    code, out = _run("mypy")
    assert code == 0, f"mypy (exit {code}):\n{out}"
