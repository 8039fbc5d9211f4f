"""Helpers shared by the test modules (tests/ is on sys.path, tests/conftest.py: ``from helpers
import ...``): the checkout's folders, the command line in this process (typer's CliRunner) and in
a new one (``python -m rths``), config files written from a test's text, a results table.

Light on purpose: rths is imported inside the functions that need it, so tests/config_mutants.py
(which scripts/config_fuzz.py imports too) and tests/conftest.py can import this module before
rths is."""

import subprocess
import sys
import textwrap
from pathlib import Path

from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parents[1]  # the checkout
TESTS = ROOT / "tests"  # this folder: naive twins, bench_blocks.py, data/
DOC_EXAMPLES = ROOT / "docs" / "examples"  # extending.yaml, phase_lead_pi.py, ...

cli = CliRunner()


def invoke(*args, app=None):
    """``rths ARGS`` in this process (each argument str()-ed); ``app``: another typer app than rths's."""
    if app is None:
        from rths.cli import app
    return cli.invoke(app, [str(a) for a in args])


def group_app(*registers, **typer_kw):
    """A typer app with a no-op callback (a group, so that commands are called by name as in rths's
    CLI) and the commands that ``registers`` (functions of the app) add."""
    import typer

    app = typer.Typer(**typer_kw)

    @app.callback()
    def _main():
        """the commands, as the main CLI registers them"""

    for register in registers:
        register(app)
    return app


def rths_process(*args, env=None, timeout=600, **kw):
    """``python -m rths ARGS`` in a new process (each argument str()-ed), its output captured as
    text; the CompletedProcess. ``env``: the process's whole environment (None: this one's)."""
    return subprocess.run([sys.executable, "-m", "rths", *map(str, args)], env=env, capture_output=True, text=True,
                          timeout=timeout, **kw)


UNSTABLE_STUDY = """\
study: unstable
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 3.0}
controllers:
  im: {}
  proposed: {kp: 2.0, ki: 1.0, integral: raw}
"""
"""Two runs, one diverging: K_I = 1 on a raw sum is unstable at 1024 Hz (model-spec 3.4); ``im`` stays ok."""


def write(folder, text, name="study.yaml"):
    """``folder/name`` holding ``text``, dedented (textwrap.dedent: a literal may be indented with
    the code); its path."""
    path = Path(folder) / name
    path.write_text(textwrap.dedent(text))
    return path


def last_line(res):
    """The last line of a CliRunner result's output."""
    return res.output.strip().splitlines()[-1]


def indicators(out, study):
    """``OUT/STUDY/indicators.parquet``, a study's results table."""
    import pandas as pd

    return pd.read_parquet(Path(out) / study / "indicators.parquet")


def fuzz_settings(examples):
    """hypothesis's settings of the property tests: ``RTHS_FUZZ_EXAMPLES`` examples (else ``examples``),
    derandomized (seeded from each test) unless ``RTHS_FUZZ_RANDOM`` is set, no example database, no
    deadline and no health check."""
    import os

    from hypothesis import HealthCheck, settings

    return settings(max_examples=int(os.environ.get("RTHS_FUZZ_EXAMPLES", str(examples))), deadline=None,
                    derandomize=not os.environ.get("RTHS_FUZZ_RANDOM"), database=None,
                    suppress_health_check=list(HealthCheck))


def key_paths(node, path=()):
    """Every path (a tuple of keys and list indices) into a parsed YAML document, the root's () first."""
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from key_paths(v, path + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from key_paths(v, path + (i,))


def replay_loop(block, spec, fs, d, dm):
    """``block`` (a controller) on a plant that replays ``dm`` as the measurement, in rths's composed
    (compiled) loop, commanded ``d``; the finished loop (every step run)."""
    import math

    import numpy as np
    from bench_blocks import ReplayPlant

    from rths.blocks.compose import Composition
    from rths.blocks.protocol import Context
    from rths.blocks.run import run_composition

    loop = run_composition(Composition(ReplayPlant, block), {"plant": dm, "controller": spec},
                           Context(float(fs), len(d)), np.ascontiguousarray(d), math.inf, math.inf)
    assert loop.ok and loop.k_stop == len(d)
    return loop
