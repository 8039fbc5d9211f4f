"""Open blocks: a user's controller, plant and sensor from YAML, compiled into the composed
loop; their errors as config errors (file, line) or as rows naming the block."""

import json
import re
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest
from helpers import DOC_EXAMPLES, indicators, invoke, write

from rths.blocks.builtin import BUILTIN
from rths.blocks.compose import Composition, loop_source
from rths.blocks.inline import BlockSourceError, inline_function


def test_the_extending_example_runs_and_its_controller_is_the_twin_of_plain_python(tmp_path):
    res = invoke("run", DOC_EXAMPLES / "extending.yaml", "--out", tmp_path, "-q", "--set", "save_histories=true",
                 "--set", "signals.chirp.duration_s=10")
    assert res.exit_code == 0, res.output
    df = indicators(tmp_path, "extending").set_index("controller")
    assert (df.status == "ok").all()
    # the paper's ordering of the built-ins holds beside the user's controller
    assert df.loc["proposed", "j2_nrms_pct"] < df.loc["aem_ac", "j2_nrms_pct"] < df.loc["im", "j2_nrms_pct"]
    assert df.loc["lead_pi", "j2_nrms_pct"] < df.loc["none", "j2_nrms_pct"] / 3
    h = pd.read_parquet(tmp_path / "extending" / "histories" / f"{df.loc['lead_pi', 'run_id']}.parquet")
    assert "lead_m" in h.columns  # the block's declared history
    # the plain-Python twin of the controller, fed the same d and d^m, gives the same commands
    fs, T, alpha, kp, ki = 1024.0, 20e-3, 0.05, 2.0, 5.0
    dt, c = 1 / fs, 2 * fs
    den = alpha * T * c + 1
    b0, b1, a1 = (T * c + 1) / den, (1 - T * c) / den, (1 - alpha * T * c) / den
    u1 = y1 = e1 = S = 0.0
    dc = []
    for u, m in zip(h.d_m, h.dm_m):
        y = b0 * u + b1 * u1 - a1 * y1
        e = u - m
        S += 0.5 * ki * dt * (e + e1)
        dc.append(y + kp * e + S)
        u1, y1, e1 = u, y, e
    np.testing.assert_allclose(h.dc_m, dc, rtol=0, atol=1e-15)


BAD_FUNCTIONS = {
    "two_returns": ("if k > 1:\n    return 0.0\nreturn d[k]", "only one return"),
    "writes_state": ("s.gain = 2.0\nreturn d[k]", "read only"),
    "nested": ("def g():\n    return 1.0\nreturn d[k]", "no nested functions"),
    "no_return": ("x = d[k]", "expected a final `return`"),
    "unknown_field": ("return s.nope", "no field 'nope'"),
    "passes_state": ("return helper(s)", "not s itself"),
}


def _block_file(folder, body, params="d, dm, f", extra=""):
    body = textwrap.indent(body, " " * 16)  # the template is dedented by 8
    return write(folder, f'''\
        from typing import NamedTuple
        import numpy as np
        from rths.blocks import BlockParams, ControllerBlock


        class Bad(ControllerBlock):
            name = "bad"

            class State(NamedTuple):
                gain: float
                out: np.ndarray

            @staticmethod
            def setup(p, ctx):
                return Bad.State(1.0, np.zeros(ctx.n_ticks))

            @staticmethod
            def step(s, k, {params}):
{body}
        {extra}
        ''', "bad_blocks.py")


STUDY = """\
study: users
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
controllers:
  im: {}
  mine: {block: bad_blocks.py:Bad}
"""


@pytest.mark.parametrize("case", sorted(BAD_FUNCTIONS))
def test_a_step_that_cannot_be_inlined_is_a_config_error_naming_its_line(tmp_path, case):
    body, message = BAD_FUNCTIONS[case]
    _block_file(tmp_path, body)
    cfg = write(tmp_path, STUDY, "s.yaml")
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and message in res.output, res.output
    assert f"{cfg}:6: controllers.mine.block" in res.output and "bad_blocks.py:" in res.output


def test_wrong_parameter_count_and_plain_inline(tmp_path):
    _block_file(tmp_path, "return d[k]", params="d")
    res = invoke("validate", write(tmp_path, STUDY, "s.yaml"))
    assert res.exit_code == 2 and "expected 5 parameters" in res.output

    def step(s, k, d, dm, f):
        acc = 0.0
        for i in range(3):
            acc += s.w[i] * d[k]
        return acc + helper(dm)  # noqa: F821 - never run: only its source is inlined

    lines = inline_function(step, "c_", {"k": "k", "d": "d", "dm": "x_meas", "f": "f_meas"}, "dc", "_m1", ("w",))
    assert lines == ["c__acc = 0.0", "for c__i in range(3):", "    c__acc += c_w[c__i] * d[k]",
                     "dc = c__acc + _m1.helper(x_meas)"]
    with pytest.raises(BlockSourceError):
        inline_function(step, "c_", {"k": "k", "d": "d"}, "dc", "_m1", ("w",))


def _good_block(folder):
    return write(folder, '''\
        from typing import NamedTuple
        import numpy as np
        from pydantic import Field
        from rths.blocks import BlockParams, ControllerBlock


        class Gain(ControllerBlock):
            """d^c = g d, raising or blowing up on request (for the tests)."""

            name = "gain"

            class Params(BlockParams):
                g: float = Field(1.0, gt=0)
                raise_at: int = -1
                nan_at: int = -1
                setup_fails: bool = False

            class State(NamedTuple):
                g: float
                raise_at: int
                nan_at: int

            @staticmethod
            def setup(p, ctx):
                if p.setup_fails:
                    raise RuntimeError("the rig is not calibrated")
                return Gain.State(p.g, p.raise_at, p.nan_at)

            @staticmethod
            def step(s, k, d, dm, f):
                if k == s.raise_at:
                    raise ValueError("gain block asked to fail")
                out = s.g * d[k]
                if k == s.nan_at:
                    out = np.nan
                return out
        ''', "gain_block.py")


GOOD = """\
study: users
signals:
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 0.5}
controllers:
  im: {}
  mine: {block: gain_block.py:Gain, g: 1.0}
"""


@pytest.mark.parametrize("override, message, line", [
    ("controllers.mine.g=-1", "greater than 0", 6),
    ("controllers.mine.gg=1", "unknown key", None),
    ("controllers.mine.block=gain_block.py:Gian", "no class 'Gian' (blocks in the file: Gain)", None),
    ("controllers.mine.block=nope.py:Gain", "block file not found", None),
    ("controllers.mine.block=no_such_entry_point", "no block 'no_such_entry_point'", None),
])
def test_a_bad_block_parameter_or_reference_exits_2_naming_it(tmp_path, override, message, line):
    _good_block(tmp_path)
    cfg = write(tmp_path, GOOD, "s.yaml")
    res = invoke("validate", cfg, "--set", override)
    assert res.exit_code == 2 and message in res.output, res.output
    assert "controllers.mine" in res.output
    # and in the file, with the line of the field
    res = invoke("validate", write(tmp_path, GOOD.replace("g: 1.0}", "g: -1.0}"), "f.yaml"))
    assert res.exit_code == 2 and f"{tmp_path / 'f.yaml'}:6: controllers.mine.g" in res.output


def test_a_plant_block_in_the_controller_slot_is_refused(tmp_path):
    write(tmp_path, PLANT_FILE, "lag.py")
    cfg = write(tmp_path, GOOD.replace("gain_block.py:Gain, g: 1.0", "lag.py:FirstOrderLag"), "s.yaml")
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and "FirstOrderLag is a plant, expected a controller" in res.output


@pytest.mark.parametrize("params, status, message", [
    ("raise_at: 100", "error", "gain block asked to fail"),
    ("nan_at: 50", "diverged", "controller block 'gain'"),
    ("setup_fails: true", "error", "controller block 'gain': set-up failed: RuntimeError: the rig is not calibrated"),
])
def test_a_block_that_fails_mid_run_is_a_row_naming_it_and_the_others_stay(tmp_path, params, status, message):
    _good_block(tmp_path)
    cfg = write(tmp_path, GOOD.replace("g: 1.0}", f"g: 1.0, {params}}}"), "s.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 1, res.output  # the run not ok
    df = indicators(tmp_path / "out", "users").set_index("controller")
    assert df.loc["im", "status"] == "ok" and df.loc["im", "j2_nrms_pct"] > 0
    assert df.loc["mine", "status"] == status and message in df.loc["mine", "message"], df.loc["mine", "message"]
    if status == "diverged":
        assert df.loc["mine", "fail_time_s"] == pytest.approx(50 / 1024)


def test_an_edited_block_file_recomputes_its_runs(tmp_path):
    f = _good_block(tmp_path)
    cfg = write(tmp_path, GOOD, "s.yaml")
    out = tmp_path / "out"
    assert invoke("run", cfg, "--out", out, "-q").exit_code == 0
    f.write_text(f.read_text().replace("out = s.g * d[k]", "out = 0.5 * s.g * d[k]"))
    res = invoke("run", cfg, "--out", out, "-q")
    assert res.output.strip().endswith("2 runs: 1 reused, 0 computed, 1 recomputed (stale), 0 failed"), res.output


PLANT_FILE = '''\
from typing import NamedTuple
import numpy as np
from pydantic import Field
from rths.blocks import BlockParams, PlantBlock, SensorBlock


class FirstOrderLag(PlantBlock):
    """x' = (x_c - x) / tau, exact for a held command; no force."""

    name = "first_order_lag"

    class Params(BlockParams):
        tau_ms: float = Field(10.0, gt=0)

    class State(NamedTuple):
        a: float
        x: np.ndarray

    @staticmethod
    def setup(p, ctx):
        return FirstOrderLag.State(np.exp(-1.0 / (ctx.fs * p.tau_ms * 1e-3)), np.zeros(1))

    @staticmethod
    def output(s):
        return s.x[0], 0.0

    @staticmethod
    def step(s, k, dc):
        s.x[0] = dc + s.a * (s.x[0] - dc)


class Quantiser(SensorBlock):
    """An ADC on d^m: steps of `lsb_m`."""

    name = "quantiser"
    role = "measurement"

    class Params(BlockParams):
        lsb_m: float = Field(1e-6, gt=0)

    class State(NamedTuple):
        lsb: float

    @staticmethod
    def setup(p, ctx):
        return Quantiser.State(p.lsb_m)

    @staticmethod
    def measure(s, k, x, f):
        return s.lsb * np.round(x / s.lsb), f
'''


def test_a_user_plant_and_sensor_from_yaml(tmp_path):
    write(tmp_path, PLANT_FILE, "lag.py")
    cfg = write(tmp_path, """\
        study: lag
        plant:
          block: lag.py:FirstOrderLag
          params: {tau_ms: 5}
        sensors:
          - {block: lag.py:Quantiser, lsb_m: 1.0e-5}
        signals:
          sine: {type: sine, frequency_hz: 1.0, amplitude_m: 0.005, duration_s: 1.0}
        controllers:
          none: {}
        save_histories: true
        """, "p.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 0, res.output
    df = indicators(tmp_path / "out", "lag")
    h = pd.read_parquet(tmp_path / "out" / "lag" / "histories" / f"{df.run_id[0]}.parquet")
    # the measured displacement is the exact first-order response, quantised
    a = np.exp(-1 / (1024 * 5e-3))
    x, xs = 0.0, []
    for u in h.d_m:
        xs.append(x)
        x = u + a * (x - u)
    np.testing.assert_allclose(h.dm_m, 1e-5 * np.round(np.asarray(xs) / 1e-5), rtol=0, atol=1e-18)
    # 6 samples: the 5 ms lag at 1 Hz (5.1 samples) and the tick the command waits for the plant
    assert df.j1_delay_ms[0] == pytest.approx(6 * 1000 / 1024)
    res = invoke("validate", write(tmp_path, cfg.read_text().replace("tau_ms: 5", "tau_ms: 0"), "q.yaml"))
    assert res.exit_code == 2 and f"{tmp_path / 'q.yaml'}:4: plant.params.tau_ms" in res.output, res.output


@pytest.mark.slow
def test_a_second_process_loads_the_composed_loop_from_the_cache(tmp_path):
    _good_block(tmp_path)
    script = textwrap.dedent(f"""
        import json, sys
        import numpy as np
        from rths.blocks.user import resolve_block, block_of
        from rths.simulate import simulate_tracking, compose
        from rths.blocks.compose import composed_loop
        spec = resolve_block({{"block": "gain_block.py:Gain", "g": 2.0}}, "controller", {str(tmp_path)!r})
        from rths.blocks.user import UserBlockSpec
        spec = UserBlockSpec.model_validate(spec)
        res = simulate_tracking(np.sin(np.arange(200) / 50.0) * 1e-3, 1024.0, spec)
        from rths.plant import PlantParams
        loop = composed_loop(compose(spec, PlantParams())[0])
        print(json.dumps({{"status": res.status, "hits": sum(loop.stats.cache_hits.values()),
                           "misses": sum(loop.stats.cache_misses.values())}}))
        """)
    env = {"RTHS_NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PATH": "/usr/bin:/bin"}
    import os

    env = dict(os.environ, RTHS_NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    first, second = (json.loads(subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                                               check=True, env=env, cwd=tmp_path).stdout.strip().splitlines()[-1])
                     for _ in range(2))
    assert first["status"] == second["status"] == "ok"
    assert first["misses"] >= 1 and second["misses"] == 0 and second["hits"] >= 1


def test_an_installed_entry_point_block(tmp_path, monkeypatch):
    pkg = tmp_path / "site" / "acme_rths"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(_good_block(tmp_path).read_text())
    dist = tmp_path / "site" / "acme_rths-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: acme-rths\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[rths.blocks]\nacme_gain = acme_rths:Gain\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    cfg = write(tmp_path, GOOD.replace("gain_block.py:Gain", "acme_gain"), "e.yaml")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 0, res.output
    df = indicators(tmp_path / "out", "users").set_index("controller")
    assert (df.status == "ok").all()


def test_the_generated_loop_names_its_blocks_and_their_files():
    comp = Composition(BUILTIN["plant"]["servo_hydraulic"], BUILTIN["controller"]["proposed"],
                       [BUILTIN["sensor"]["white_noise"]])
    src = loop_source(comp)
    assert "plant servo_hydraulic, controller proposed, sensor white_noise" in src
    assert "sha256" in src and "@njit(cache=True)" in src and "def loop(" in src
    compile(src, "loop", "exec")


def test_a_setups_state_is_checked_field_by_field_and_signed_by_what_lanes_must_share():
    """state_signature: check_state's test (each wrong field named) and, for a good state, each
    field's dtype and shape, record type and length, or number kind."""
    from typing import NamedTuple

    from rths.blocks.protocol import ControllerBlock, check_state, state_signature, zeros_placeholder

    class Rec(NamedTuple):
        a: float
        b: float

    class S(NamedTuple):
        x: np.ndarray
        n: int
        g: float
        r: Rec

    class Block(ControllerBlock):
        name = "probe"
        State = S

    good = S(np.zeros((2, 3)), 3, 0.5, Rec(1.0, 2))
    sig = state_signature(Block, good)
    assert sig == (("a", np.dtype(np.float64), (2, 3)), ("n", "i"), ("n", "f"), ("r", Rec.__qualname__, 2))
    assert check_state(Block, good) is good
    # numpy's scalars and int64 arrays are numbers and arrays too; a placeholder is not tested
    assert state_signature(Block, S(np.zeros(4, np.int64), np.int64(3), np.float64(0.5), Rec(1, 2)))[:3] == \
        (("a", np.dtype(np.int64), (4,)), ("n", "i"), ("n", "f"))
    assert state_signature(Block, good._replace(x=zeros_placeholder((5,))))[0] == ("a", np.dtype(np.float64), (5,))
    assert state_signature(Block, good._replace(x=np.zeros(3)))[0] != sig[0]  # another shape: another lane key
    for bad, message in [
        ((1, 2, 3, 4), "probe: setup returned tuple, expected its State"),
        (good._replace(x=np.zeros(3, np.float32)),
         "field 'x': expected a C-contiguous float64 or int64 array, found float32"),
        (good._replace(x=np.zeros((3, 4))[:, ::2]), "field 'x': expected a C-contiguous float64 or int64 array"),
        (good._replace(r=Rec(1.0, "2")), "field 'r': a NamedTuple of numbers only"),
        (good._replace(r=Rec(1.0, True)), "field 'r': a NamedTuple of numbers only"),
        (good._replace(n="3"), "field 'n': expected an array, a number or a NamedTuple of numbers, found str"),
        (good._replace(n=True), "field 'n': expected an array, a number or a NamedTuple of numbers, found bool"),
        (good._replace(g=[0.5]), "found list"),
    ]:
        with pytest.raises(TypeError, match=re.escape(message)):
            state_signature(Block, bad)
        with pytest.raises(TypeError, match=re.escape(message)):
            check_state(Block, bad)


SEEDED = '''\
from typing import NamedTuple
import numpy as np
from rths.blocks import ControllerBlock


class SeedState(NamedTuple):
    seen: np.ndarray  # (N,) the set-up's ctx.seed (-1: none), kept as a history


class Seeded(ControllerBlock):
    """d^c = d; its set-up records the seed its context gives it."""

    name = "seeded"
    State = SeedState
    histories = {"seed_seen": "seen"}

    @staticmethod
    def setup(p, ctx):
        return SeedState(np.full(ctx.n_ticks, -1.0 if ctx.seed is None else float(ctx.seed)))

    @staticmethod
    def step(s, k, d, dm, f):
        return d[k]
'''


def test_a_blocks_context_carries_the_runs_sample_seed(tmp_path):
    """``ctx.seed`` is the run's sample seed in a perturbed study (each sample its own), None in a
    run without one."""
    (tmp_path / "seeded.py").write_text(SEEDED)
    cfg = write(tmp_path, """\
        study: seeded
        seed: 11
        signals: {s: {type: sine, frequency_hz: 1, amplitude_m: 0.002, duration_s: 0.25}}
        controllers: {mine: {block: seeded.py:Seeded}}
        save_histories: true
        perturb:
          samples: 2
          params:
            plant.actuator.m: {dist: normal, rel_std: 0.01}
        """)
    r = invoke("run", cfg, "--out", tmp_path / "o", "-q")
    assert r.exit_code == 0, r.output
    rows = pd.read_parquet(tmp_path / "o" / "seeded" / "indicators.parquet")
    seen = {row.seed: pd.read_parquet(tmp_path / "o" / "seeded" / "histories" / f"{row.run_id}.parquet")
            .seed_seen.unique().tolist() for row in rows.itertuples()}
    assert len(seen) == 2 and all(v == [float(s)] for s, v in seen.items()), seen
    from rths.blocks.user import UserBlockSpec, resolve_block
    from rths.simulate import simulate_tracking

    spec = UserBlockSpec.model_validate(resolve_block({"block": "seeded.py:Seeded"}, "controller", tmp_path))
    assert (simulate_tracking(np.zeros(64), 1024.0, spec).histories["seed_seen"] == -1.0).all()
