"""Honest numbers and clear failures: the exit codes of ``rths run`` (0 all ok, 1 some runs not ok,
2 bad input) with the counts in the last line, and a broken user block refused by ``rths
validate`` (exit 2) at its own file and line, as a run's error row names it too."""

import textwrap
from pathlib import Path

import pandas as pd
import pytest
from helpers import DOC_EXAMPLES, UNSTABLE_STUDY, invoke, last_line, write

from rths.blocks.kernels import CACHE_DIR


def line_of(path, text):
    """The 1-based line of ``path`` that holds ``text`` (stripped)."""
    lines = [ln.strip() for ln in Path(path).read_text().splitlines()]
    return lines.index(text) + 1


def test_a_run_that_diverges_makes_run_exit_1_and_the_last_line_counts_it(tmp_path):
    cfg = write(tmp_path, UNSTABLE_STUDY, "u.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1, res.output
    assert last_line(res) == "unstable: 2 runs: 0 reused, 2 computed, 0 recomputed (stale), 0 failed, 1 diverged"
    # resumed: the stored divergence is reused, and still not ok
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1 and last_line(res).endswith("2 reused, 0 computed, 0 recomputed (stale), 0 failed, "
                                                          "1 diverged"), res.output
    # every run ok: exit 0
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q", "--only", "controllers=im")
    assert res.exit_code == 0 and last_line(res) == "unstable: 1 runs: 1 reused, 0 computed, 0 recomputed (stale), " \
                                                    "0 failed", res.output


def test_several_studies_end_with_a_line_for_the_invocation(tmp_path):
    fine = "study: fine\nsignals:\n  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 1.0}\n" \
           "controllers:\n  im: {}\n"
    cfg = tmp_path / "m.yaml"
    cfg.write_text("studies:\n" + "".join("  - " + textwrap.indent(s, "    ")[4:] for s in (UNSTABLE_STUDY, fine)))
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1, res.output
    lines = res.output.strip().splitlines()
    assert "fine: 1 runs: 0 reused, 1 computed, 0 recomputed (stale), 0 failed" in lines
    assert lines[-1] == "2 studies: 3 runs: 0 reused, 3 computed, 0 recomputed (stale), 0 failed, 1 diverged"
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q", "--study", "fine")
    assert res.exit_code == 0 and last_line(res).startswith("fine: 1 runs: 1 reused"), res.output


GAIN = '''\
from typing import NamedTuple
import numpy as np
from rths.blocks import BlockParams, ControllerBlock


class Gain(ControllerBlock):
    name = "gain"

    class Params(BlockParams):
        raise_at: int = -1

    class State(NamedTuple):
        g: float
        raise_at: int

    @staticmethod
    def setup(p, ctx):
        return Gain.State(1.0, p.raise_at)

    @staticmethod
    def step(s, k, d, dm, f):
        if k == s.raise_at:
            raise ValueError("gain block asked to fail")
        return s.g * d[k]
'''

GAIN_STUDY = """\
study: users
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
controllers:
  im: {}
  mine: {block: gain.py:Gain, raise_at: 100}
"""


def test_a_run_that_raises_makes_run_exit_1_counted_as_failed(tmp_path):
    write(tmp_path, GAIN, "gain.py")
    cfg = write(tmp_path, GAIN_STUDY, "g.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1, res.output
    assert last_line(res) == "users: 2 runs: 0 reused, 2 computed, 0 recomputed (stale), 1 failed"
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q", "--set", "controllers.mine.raise_at=-1")
    assert res.exit_code == 0 and last_line(res).endswith("1 recomputed (stale), 0 failed"), res.output


def test_a_run_at_the_actuators_capacity_exits_1_unless_capacity_ok(tmp_path):
    cfg = write(tmp_path, """\
        study: cap
        sample_rate_hz: 4096
        plant: {model: silva2020}
        signals:
          large: {type: sine, frequency_hz: 2, amplitude_m: 0.009, duration_s: 0.5}
        controllers: {none: {}}
        """, "cap.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1 and last_line(res).endswith("0 failed, 1 at the actuator's capacity"), res.output
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q", "--capacity-ok")
    assert res.exit_code == 0 and last_line(res).endswith("0 failed, 1 at the actuator's capacity"), res.output


# --- rths validate: a block that returns the wrong thing, or reads what it is not given --------------------

HEAD = '''\
from typing import NamedTuple
import numpy as np
from rths.blocks import BlockParams, ControllerBlock, PlantBlock, SensorBlock

'''

CONTROLLER = HEAD + '''
class Broken(ControllerBlock):
    name = "broken"

    class State(NamedTuple):
        gain: float
        mem: np.ndarray

    @staticmethod
    def setup(p, ctx):
        return Broken.State(1.0, np.zeros(2))

    @staticmethod
    def step(s, k, d, dm, f):
        dc = s.gain * d[k]
        {LINE}
'''

PLANT = HEAD + '''
class Lag(PlantBlock):
    name = "lag"

    class State(NamedTuple):
        x: np.ndarray

    @staticmethod
    def setup(p, ctx):
        return Lag.State(np.zeros(2))

    @staticmethod
    def output(s):
        {LINE}

    @staticmethod
    def step(s, k, dc):
        s.x[0] += 0.1 * (dc - s.x[0])
'''

SENSOR = HEAD + '''
class Adc(SensorBlock):
    name = "adc"
    role = "measurement"

    class State(NamedTuple):
        lsb: float

    @staticmethod
    def setup(p, ctx):
        return Adc.State(1e-6)

    @staticmethod
    def measure(s, k, x, f):
        {LINE}
'''

STUDIES = {
    "controller": "controllers:\n  mine: {block: blk.py:Broken}\n",
    "plant": "plant: {block: blk.py:Lag}\ncontrollers:\n  none: {}\n",
    "sensor": "sensors:\n  - {block: blk.py:Adc}\ncontrollers:\n  none: {}\n",
}

SIGNALS = "study: broken\nsignals:\n  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}\n"

BROKEN = {  # case: (kind, the offending line, what the message says)
    "step returns a tuple": ("controller", "return dc, 0.0",
                             "Broken.step returns 2 values (`dc, 0.0`), expected one number: the command"),
    "a tuple in either branch": ("controller", "return (dc, 0.0) if k > 0 else (0.0, dc)",
                                 "Broken.step returns 2 values"),
    "a named tuple, told by the compiler": ("controller", "out = (dc, 0.0); return out",
                                            "Broken.step returns a tuple of 2 (float64, float64), expected one number"),
    "output returns one number": ("plant", "return s.x[0]",
                                  "Lag.output returns one number (float64), expected 2 numbers (x, f)"),
    "output returns a product": ("plant", "return 2.0 * s.x[0]", "Lag.output returns one value (`2.0 * s.x[0]`), "
                                                                 "expected 2 numbers (x, f)"),
    "measure returns three": ("sensor", "return x, f, 0.0", "Adc.measure returns 3 values (`x, f, 0.0`), expected 2"),
    "a missing state field": ("controller", "return s.missing_field * dc", "the state has no field 'missing_field'"),
    "an input the protocol does not give": ("controller", "return dc + x",
                                            "Broken.step reads 'x', which is none of its inputs (k, d, dm, f"),
    "an array for a number": ("controller", "return s.mem", "Broken.step returns an array (float64, 1-D), "
                                                           "expected one number"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_validate_refuses_a_broken_block_at_its_file_and_line(tmp_path, case):
    kind, line, message = BROKEN[case]
    template = {"controller": CONTROLLER, "plant": PLANT, "sensor": SENSOR}[kind]
    first, _, second = line.partition("; ")
    body = first if not second else first + "\n        " + second
    blk = tmp_path / "blk.py"
    blk.write_text(template.replace("{LINE}", body))
    cfg = write(tmp_path, SIGNALS + STUDIES[kind], "b.yaml")
    res = invoke("validate", cfg)
    where = f"{blk}:{line_of(blk, second or first)}: "
    assert res.exit_code == 2 and where + message in res.output, res.output
    assert "is valid" not in res.output and str(CACHE_DIR) not in res.output
    # run: refused as a config error where the source tells (exit 2), else the run is an error row
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    if res.exit_code == 2:
        assert where + message in res.output, res.output
    else:
        assert res.exit_code == 1 and last_line(res).endswith("1 failed"), res.output
        row = pd.read_parquet(tmp_path / "out" / "broken" / "indicators.parquet").iloc[-1]
        assert row["status"] == "error" and where + message in row["message"], row["message"]


def test_validate_accepts_the_docs_example_block():
    res = invoke("validate", DOC_EXAMPLES / "extending.yaml")
    assert res.exit_code == 0, res.output
    assert "study 'extending' is valid: 5 runs" in res.output


INDEXES_A_FLOAT = CONTROLLER.replace("{LINE}", "return s.gain[0] * dc")


def test_a_typing_error_only_numba_finds_is_named_at_the_blocks_line_by_validate_and_run(tmp_path):
    blk = tmp_path / "blk.py"
    blk.write_text(INDEXES_A_FLOAT)
    where = f"{blk}:{line_of(blk, 'return s.gain[0] * dc')}: Broken.step: numba cannot compile it: "
    cfg = write(tmp_path, SIGNALS + "controllers:\n  im: {}\n  mine: {block: blk.py:Broken}\n", "b.yaml")
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and where in res.output and "getitem(float64" in res.output, res.output
    assert str(CACHE_DIR) not in res.output and "rths_probe_" not in res.output, res.output
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1 and last_line(res).endswith("1 failed"), res.output
    df = pd.read_parquet(tmp_path / "out" / "broken" / "indicators.parquet").set_index("controller")
    assert df.loc["im", "status"] == "ok" and df.loc["mine", "status"] == "error"
    message = df.loc["mine", "message"]
    assert where in message and "getitem(float64" in message, message
    assert str(CACHE_DIR) not in message and "rths_loop_" not in message and "composed" not in message, message
