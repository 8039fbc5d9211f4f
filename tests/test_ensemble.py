"""The ensemble (lane) mode of the composed loop: runs that share blocks, length and rate advance
in lock-step in one call; every indicator and history equals the single-run mode's, bit for
bit, for a mixed chunk with diverging runs."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pandas as pd
import pytest
from helpers import rths_process

from rths.blocks.ensemble import run_lanes
from rths.controllers import AemAcController, ProposedController
from rths.plant import PlantParams
from rths.signals import ChirpSignal
from rths.simulate import prepare_tracking

FS = 1024.0
MIXED = """\
study: mixed
signals:
  chirp: {type: chirp, f0_hz: 0.5, f1_hz: 6.0, amplitude_m: 0.005, duration_s: 2.0}
  sine: {type: sine, frequency_hz: 2.0, amplitude_m: 0.005, duration_s: 2.0, ramp_s: 0.2}
save_histories: true
plant:
  sensor_noise: {displacement_rms_m: 2.0e-6, force_rms_n: 1.0}
controllers:
  im: {}
  pi_raw: {type: proposed, integral: raw}
  q3: {type: aem_ac, q: 3}
sweep:
  controllers.pi_raw.ki: [0.0, 0.05, 3.0]      # 3.0 on a raw sum: unstable, leaves the stroke
perturb:
  samples: 3
  params:
    plant.actuator.m: {dist: normal, rel_std: 0.1}
    plant.damper.i: {dist: uniform, low: 0.0, high: 2.0}
"""


def run_cli(cfg, out, ensemble):
    env = dict(os.environ, RTHS_ENSEMBLE="1" if ensemble else "0")
    res = rths_process("run", cfg, "--out", out, "-q", env=env)
    assert res.returncode == 1, res.stderr  # the diverging runs
    return pd.read_parquet(out / "mixed" / "indicators.parquet")


@pytest.mark.slow
def test_a_mixed_chunk_with_diverging_runs_is_bit_identical_to_single_runs(tmp_path):
    cfg = tmp_path / "mixed.yaml"
    cfg.write_text(MIXED)
    lanes = run_cli(cfg, tmp_path / "lanes", True)
    single = run_cli(cfg, tmp_path / "single", False)
    assert len(lanes) == 2 * 3 * (1 + 3 + 1)
    assert (lanes.status == "diverged").sum() >= 3 and (lanes.status == "ok").sum() >= 20
    cols = [c for c in lanes.columns if c not in ("wall_s", "kernel_s", "indicators_s")]
    pd.testing.assert_frame_equal(lanes[cols], single[cols], check_exact=True)
    for rid in lanes.run_id:
        a = pd.read_parquet(tmp_path / "lanes" / "mixed" / "histories" / f"{rid}.parquet")
        b = pd.read_parquet(tmp_path / "single" / "mixed" / "histories" / f"{rid}.parquet")
        pd.testing.assert_frame_equal(a, b, check_exact=True)


def _prepared(specs, plants, seconds=3.0):
    d = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10, amplitude_m=0.005, duration_s=seconds).generate(FS)
    return [prepare_tracking(d, FS, s, p, 2) for s, p in zip(specs, plants)]


def test_lanes_are_grouped_by_state_shape_and_each_run_equals_its_single_loop():
    rng = np.random.default_rng(3)
    plants = [PlantParams(actuator={"m": float(80 * (1 + 0.2 * rng.standard_normal()))}) for _ in range(7)]
    specs = [ProposedController(type="proposed", kp=1.0 + i) for i in range(4)] + \
            [AemAcController(type="aem_ac", q=q) for q in (2, 3, 3)]  # two compositions, three shapes
    prepared = _prepared(specs, plants)
    together = run_lanes(prepared)
    assert [loop.lanes for loop in together] == [4, 4, 4, 4, 1, 2, 2]  # the lane calls ran (no fallback)
    for pr, loop in zip(prepared, together):
        alone = pr.run()
        lane = pr.finish(loop)
        assert (lane.status, lane.n_ticks) == (alone.status, alone.n_ticks)
        for field in ("d", "dc", "dm", "force", "dff", "da", "dfb", "xhat"):
            np.testing.assert_array_equal(getattr(lane, field), getattr(alone, field), err_msg=field)


def test_a_chunk_that_tracks_one_array_reads_it_in_place_and_a_loop_that_writes_d_copies_it():
    """Runs of a chunk that track the same array read it where it is (no copy per lane); runs
    whose arrays are equal but distinct, and a loop whose A/D writes d, take their own copies.
    Each way: every run equals its single run, and the caller's array is never written."""
    from rths.sensors import Converter

    d = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10, amplitude_m=0.005, duration_s=2.0).generate(FS)
    keep = d.copy()
    specs = [ProposedController(type="proposed", kp=1.0 + i) for i in range(3)]
    shared = [prepare_tracking(d, FS, s, PlantParams(), 2) for s in specs]
    own = [prepare_tracking(d if i == 0 else d.copy(), FS, s, PlantParams(), 2) for i, s in enumerate(specs)]
    quantised = [prepare_tracking(d, FS, s, PlantParams(), 2, [Converter(type="converter", quantum=1e-4)])
                 for s in specs]
    for case, prepared in (("shared", shared), ("own", own), ("quantised", quantised)):
        out = run_lanes(prepared)
        assert [loop.lanes for loop in out] == [3, 3, 3], case
        for pr, loop in zip(prepared, out):
            alone, lane = pr.run(), pr.finish(loop)
            for field in ("d", "dc", "dm", "force", "dff", "da", "dfb", "xhat"):
                np.testing.assert_array_equal(getattr(lane, field), getattr(alone, field), err_msg=f"{case} {field}")
            if case == "shared":
                assert loop.d is pr.d  # as a single run's: the array it tracked
        np.testing.assert_array_equal(d, keep, err_msg=case)
    assert not np.array_equal(quantised[0].finish(run_lanes(quantised)[0]).d, d)  # the A/D wrote its copy

def test_runs_with_equal_builtin_parameters_share_one_setup_and_each_equals_its_single_run(monkeypatch):
    """A built-in block's set-up is done once for consecutive runs whose parameters (equal, not
    the same object) and context are equal; a run that then goes alone (here: the only run of its
    plant) sets its blocks up again, since its loop writes the state the others share."""
    from rths.blocks.builtin.controllers import ProposedBlock

    calls = []
    setup = ProposedBlock.setup
    monkeypatch.setattr(ProposedBlock, "setup", staticmethod(lambda p, ctx: calls.append(p) or setup(p, ctx)))
    nominal = {"numerator": [2.7e6], "denominator": [1.0, 275.0, 6.8e4, 2.7e6]}
    specs = [ProposedController(type="proposed", nominal=nominal, kp=1.5) for _ in range(4)]
    # the lone run first: its loop runs before the others' chunk is stacked
    plants = [PlantParams(model="silva2020"), PlantParams(), PlantParams(actuator={"m": 90.0}),
              PlantParams(actuator={"m": 70.0})]
    prepared = _prepared(specs, plants, seconds=1.0)
    out = run_lanes(prepared)
    assert [loop.lanes for loop in out] == [1, 3, 3, 3]
    assert len(calls) == 2  # once for the four runs, once again for the one that ran alone
    for pr, loop in zip(prepared, out):
        alone, lane = pr.run(), pr.finish(loop)
        assert lane.status == alone.status == "ok"
        for field in ("d", "dc", "dm", "force", "dff", "da", "dfb", "xhat"):
            np.testing.assert_array_equal(getattr(lane, field), getattr(alone, field), err_msg=field)
    calls.clear()
    run_lanes(_prepared(specs[:2], plants[2:], seconds=1.0) + _prepared(specs[:1], plants[3:], seconds=0.5))
    assert len(calls) == 2  # another length: another context

def test_a_setup_that_fails_in_a_chunk_names_its_run_and_spares_the_others(tmp_path):
    prepared = _prepared([ProposedController(type="proposed")] * 3, [PlantParams()] * 3)
    bad = prepared[1]
    bad.params = dict(bad.params, controller=None)  # its set-up will fail
    out = run_lanes(prepared)
    assert isinstance(out[1], Exception) and "controller block 'proposed': set-up failed" in str(out[1])
    assert not isinstance(out[0], Exception) and not isinstance(out[2], Exception)
    np.testing.assert_array_equal(out[0].dm, out[2].dm)


def test_a_user_block_without_annotations_runs_alone(tmp_path):
    blocks = tmp_path / "plain.py"
    blocks.write_text(textwrap.dedent('''\
        from collections import namedtuple
        from rths.blocks import ControllerBlock

        class Gain(ControllerBlock):
            name = "gain"
            State = namedtuple("State", "g")     # no annotations: no lanes for this block

            @staticmethod
            def setup(p, ctx):
                return Gain.State(1.0)

            @staticmethod
            def step(s, k, d, dm, f):
                return s.g * d[k]
        '''))
    from rths.blocks.builtin import BUILTIN
    from rths.blocks.compose import Composition, lanes_possible
    from rths.blocks.loader import load_block_module

    Gain = load_block_module(blocks).Gain
    assert not lanes_possible(Composition(BUILTIN["plant"]["servo_hydraulic"], Gain))
    assert lanes_possible(Composition(BUILTIN["plant"]["servo_hydraulic"], BUILTIN["controller"]["proposed"]))


@pytest.mark.slow
def test_the_composed_loops_run_as_plain_python_too_and_give_the_same_numbers(tmp_path):
    # NUMBA_DISABLE_JIT=1 runs the very source numba compiles: single and ensemble loops alike
    script = textwrap.dedent("""
        import json, sys
        import numpy as np
        from rths.blocks.ensemble import run_lanes
        from rths.controllers import ProposedController
        from rths.plant import PlantParams
        from rths.simulate import prepare_tracking
        d = 0.005 * np.sin(2 * np.pi * 2 * np.arange(400) / 1024)
        prep = [prepare_tracking(d, 1024.0, ProposedController(type="proposed", kp=kp), PlantParams(), 2)
                for kp in (1.0, 2.0)]
        # and a full block of the benchmark plant (its block kernel, told on the first tick)
        prep += [prepare_tracking(d, 1024.0, ProposedController(type="proposed", kp=1.0 + 0.25 * i),
                                  PlantParams(model="silva2020"), 2) for i in range(8)]
        single = [p.run().dm.tolist() for p in prep]
        lanes = [p.finish(r).dm.tolist() for p, r in zip(prep, run_lanes(prep))]
        print(json.dumps({"single": single, "lanes": lanes}))
        """)
    runs = {}
    for jit in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT="1" if jit == "0" else "0")
        out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
        runs[jit] = __import__("json").loads(out.stdout.strip().splitlines()[-1])
    assert runs["0"]["single"] == runs["1"]["single"] == runs["0"]["lanes"] == runs["1"]["lanes"]
    assert len(runs["0"]["lanes"]) == 10


@pytest.mark.slow
def test_every_builtin_composition_compiles_its_lane_loop():
    # a lane loop that does not compile falls back to single runs with the same numbers, which
    # no bit-for-bit test can see: check that the built-ins never take that path
    import rths.blocks.ensemble as ensemble
    from rths.controllers import AtsController, ImController, KfAdcController, NoneController, PeController

    specs = [NoneController(type="none"), ImController(type="im"), PeController(type="pe", delay_ms=20.0),
             KfAdcController(type="kf_adc", theta0=[2.0, -1.5, 0.8, -0.3]), AemAcController(type="aem_ac"),
             ProposedController(type="proposed"), AtsController(type="ats")]
    plants = [PlantParams(), PlantParams(model="ideal"), PlantParams(model="silva2020")]
    for spec in specs:
        for plant in plants:
            prepared = _prepared([spec] * 2, [plant] * 2, seconds=0.1)
            for pr, loop in zip(prepared, run_lanes(prepared)):
                assert loop.lanes == 2, (spec.type, plant.model)  # not run alone after a failure
                np.testing.assert_array_equal(pr.finish(loop).dm, pr.run().dm)
    assert not ensemble.NO_LANES


def test_a_lane_loop_that_does_not_compile_is_tried_once_and_said(monkeypatch):
    import warnings

    from numba.core.errors import TypingError

    import rths.blocks.ensemble as ensemble

    calls, compiled = [], ensemble.composed_loop

    def broken(comp, lanes=False, variant=None):  # the lane loop alone does not compile
        if not lanes:
            return compiled(comp)
        calls.append(comp)
        raise TypingError("Failed in nopython mode pipeline (step: nopython frontend)")

    monkeypatch.setattr(ensemble, "composed_loop", broken)
    monkeypatch.setattr(ensemble, "NO_LANES", {})
    prepared = _prepared([ProposedController(type="proposed", kp=1.0 + i) for i in range(12)], [PlantParams()] * 12,
                         seconds=0.2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = run_lanes(prepared)  # two chunks: 8 + 4 lanes
    assert len(calls) == 1 and len(ensemble.NO_LANES) == 1
    assert [str(w.message) for w in caught if "ensemble mode off" in str(w.message)] == [
        "ensemble mode off for plant servo_hydraulic, controller proposed: its lane loop does not compile "
        "(Failed in nopython mode pipeline (step: nopython frontend)); its runs go one at a time (the same numbers)"]
    monkeypatch.undo()
    for pr, loop in zip(prepared, out):
        np.testing.assert_array_equal(pr.finish(loop).dm, pr.run().dm)


@pytest.mark.slow
def test_an_ensemble_allocates_the_histories_once_and_a_setup_that_writes_them_still_runs(tmp_path):
    # Context.zeros gives an ensemble's set-up placeholders (no memory); the chunk allocates them.
    # A user's set-up that writes into what Context.zeros returned still runs (set up again as
    # for a single run), with the same numbers as alone.
    from rths.blocks.protocol import Context, is_placeholder

    assert is_placeholder(Context(1024.0, 10, lanes=True).zeros(10))
    assert not is_placeholder(Context(1024.0, 10).zeros(10)) and Context(1024.0, 10).zeros((10, 2)).shape == (10, 2)
    assert not is_placeholder(np.broadcast_to(0.0, 10))  # a block's own read-only zeros are not ours to allocate
    blocks = tmp_path / "writer.py"
    blocks.write_text(textwrap.dedent('''\
        from typing import NamedTuple
        import numpy as np
        from rths.blocks import ControllerBlock

        class State(NamedTuple):
            g: float
            trace: np.ndarray

        class Writer(ControllerBlock):
            name = "writer"
            State = State
            histories = {"trace": "trace"}

            @staticmethod
            def setup(p, ctx):
                trace = ctx.zeros(ctx.n_ticks)
                trace[0] = 1.0            # writes into it: not what Context.zeros is for
                return State(0.9, trace)

            @staticmethod
            def step(s, k, d, dm, f):
                s.trace[k] = s.trace[k] + d[k]
                return s.g * d[k]
        '''))
    from rths.blocks.user import UserBlockSpec, resolve_block

    spec = UserBlockSpec.model_validate(resolve_block({"block": "writer.py:Writer"}, "controller", tmp_path))
    prepared = _prepared([spec] * 3, [PlantParams()] * 3, seconds=0.2)
    for pr, loop in zip(prepared, run_lanes(prepared)):
        lane, alone = pr.finish(loop), pr.run()
        np.testing.assert_array_equal(lane.dm, alone.dm)
        np.testing.assert_array_equal(lane.histories["trace"], alone.histories["trace"])
        assert lane.histories["trace"][0] == 1.0 + prepared[0].d[0]


def test_no_builtin_block_reads_memory_it_has_not_written(monkeypatch):
    """Context.history's memory is not zeroed in an ensemble: with every fresh arena full of NaN
    and nothing reused, every built-in controller on every built-in plant, a diverging lane
    among them, must give its single run's result in every field."""
    import rths.blocks.ensemble as ensemble
    from rths.controllers import AtsController, ImController, KfAdcController, NoneController, PeController

    monkeypatch.setattr(ensemble, "_POOL", [])
    monkeypatch.setattr(ensemble, "_fresh_memory", lambda n: np.full(n, np.nan))
    monkeypatch.setattr(ensemble, "ARENA_POOL_BYTES", 0)
    specs = [NoneController(type="none"), ImController(type="im"), PeController(type="pe", delay_ms=20.0),
             KfAdcController(type="kf_adc", theta0=[2.0, -1.5, 0.8, -0.3]), AemAcController(type="aem_ac"),
             AemAcController(type="aem_ac", regressor="causal"), ProposedController(type="proposed"),
             AtsController(type="ats")]
    plants = [PlantParams(), PlantParams(model="ideal"), PlantParams(model="silva2020")]
    unstable = ProposedController(type="proposed", integral="raw", ki=3.0)
    diverged = 0
    for spec in specs:
        for plant in plants:
            other = PlantParams(**{**plant.model_dump(), "damper": {"i": 1.5}})
            prepared = _prepared([spec, spec, unstable if plant.model != "ideal" else spec], [plant, other, plant],
                                 seconds=0.5)
            prepared = prepared[:2] if spec.type != "proposed" else prepared
            for pr, loop in zip(prepared, run_lanes(prepared)):
                lane, alone = pr.finish(loop), pr.run()
                diverged += alone.status != "ok"
                for name in ("d", "dc", "dm", "force", "dff", "da", "dfb", "xhat"):
                    np.testing.assert_array_equal(getattr(lane, name), getattr(alone, name),
                                                  err_msg=f"{spec.type} {name}")
                assert lane.status == alone.status
                assert lane.fail_time_s == alone.fail_time_s or np.isnan(alone.fail_time_s)
                assert lane.histories.keys() == alone.histories.keys()
                for name in lane.histories:
                    np.testing.assert_array_equal(lane.histories[name], alone.histories[name])
    assert diverged >= 1


def test_an_arena_is_reused_only_when_nothing_refers_to_it(monkeypatch):
    import rths.blocks.ensemble as ensemble

    monkeypatch.setattr(ensemble, "_POOL", [])
    a, b = ensemble._arena([(2, 3), (4,)], [False, True])
    assert not b.any() and len(ensemble._POOL) == 1
    a[:] = 7.0
    c, d = ensemble._arena([(2, 3), (4,)], [False, True])  # a and b are alive: fresh memory
    assert len(ensemble._POOL) == 2 and not np.shares_memory(a, c)
    first = ensemble._POOL[0].ctypes.data  # its address (a reference would keep it in use)
    del a, b
    e, f = ensemble._arena([(2, 3), (4,)], [False, True])  # the first arena is free again
    assert e.ctypes.data == first and (e == 7.0).all() and not f.any()  # history memory kept, zeros zeroed
    assert not np.shares_memory(e, c)
    monkeypatch.setattr(ensemble, "ARENA_POOL_BYTES", 0)
    ensemble._arena([(5,)], [True])
    assert len(ensemble._POOL) <= 2  # the pool does not grow beyond its bytes


def test_the_additive_error_lanes_step_equals_each_runs_own_step_in_a_mixed_block(monkeypatch):
    """aem_ac and proposed step their lanes at once, lane-innermost (kernels.aem_lanes): a block
    of fewer lanes than LANE_BLOCK that mixes the regressor modes, the tap spacings L and the
    initial covariance, with a lane that diverges, gives every run its single run's numbers;
    so does a block whose lanes share L and the mode, which takes the step generated for its
    sizes (aem_lanes.step_source)."""
    import rths.blocks.ensemble as ensemble
    from rths.blocks.builtin.controllers import AemState
    from rths.blocks.kernels import LANE_BLOCK, aem_lanes
    from rths.controllers import REGRESSOR_AHEAD, REGRESSOR_CAUSAL

    assert (aem_lanes.CAUSAL, aem_lanes.AHEAD) == (REGRESSOR_CAUSAL, REGRESSOR_AHEAD)
    assert aem_lanes.FIELDS == AemState._fields
    variants, composed = [], ensemble.composed_loop

    def spy(comp, lanes=False, variant=None):
        if lanes:
            variants.append(variant)
        return composed(comp, lanes, variant)

    monkeypatch.setattr(ensemble, "composed_loop", spy)
    specs = [AemAcController(type="aem_ac"), AemAcController(type="aem_ac", regressor="causal"),
             AemAcController(type="aem_ac", spacing=3), AemAcController(type="aem_ac", regressor="causal", spacing=2,
                                                                         P0=10.0)]
    plants = [PlantParams(actuator={"m": m}) for m in (80.0, 70.0, 90.0, 85.0)]
    proposed = [ProposedController(type="proposed", spacing=2), ProposedController(type="proposed", regressor="causal"),
                ProposedController(type="proposed", integral="raw", ki=3.0)]  # the last one diverges
    shared = [ProposedController(type="proposed", kp=1.5), ProposedController(type="proposed", P0=10.0),
              ProposedController(type="proposed", integral="raw", ki=3.0)]  # L and the mode shared
    causal = [AemAcController(type="aem_ac", regressor="causal", spacing=2, q=q0) for q0 in (3, 3)]
    for group, ps, n_diverged in ((specs, plants, 0), (proposed, plants[:3], 1), (shared, plants[:3], 1),
                                  (causal, plants[:2], 0)):
        assert len(group) < LANE_BLOCK
        prepared = _prepared(group, ps, seconds=1.5)
        statuses = _each_lane_is_its_single_run(prepared, run_lanes(prepared))
        assert statuses.count("diverged") == n_diverged
    generated = [v and v[0] for v in variants]
    assert generated == [None, None, "rths_aem_lanes_q4_n2_t3_ahead_ring", "rths_aem_lanes_q3_n2_t3_causal"]


@pytest.mark.slow
def test_the_generated_lanes_step_holds_the_bits_at_the_edges_of_its_sizes():
    """The step generated per (q, nominal order, taps, mode, L = 1 or not): the smallest and the
    largest parameter count, the first- and the fourth-order nominal models, both regressor
    modes, with the past values kept in W (L = 1) and copied in (L > 1), a diverging lane among
    them; every history and the final state equal each run's single run.
    (All 12 combinations of q 2/5, Table 4 models 1/3/4 and both modes passed once by hand.)"""
    from rths.blocks.builtin.controllers import ProposedBlock

    # (q, Table 4 model, mode, tap spacing L): the generated module (L = 1: the past values kept
    # in W, "ring"), and whether the raw-integral lane diverges in 1 s
    cases = {(2, 1, "causal", 1): ("rths_aem_lanes_q2_n1_t2_causal_ring", True),
             (5, 4, "ahead", 1): ("rths_aem_lanes_q5_n4_t5_ahead_ring", False),
             (2, 1, "ahead", 2): ("rths_aem_lanes_q2_n1_t2_ahead", True),
             (5, 4, "causal", 3): ("rths_aem_lanes_q5_n4_t5_causal", True)}
    for (q, model, mode, spacing), (name, diverges) in cases.items():
        common = {"type": "proposed", "q": q, "regressor": mode, "nominal": {"paper_table4": model}, "spacing": spacing}
        specs = [ProposedController(**common, kp=1.0 + i) for i in range(2)]
        specs.append(ProposedController(**common, integral="raw", ki=3.0))
        prepared = _prepared(specs, [PlantParams(actuator={"m": m}) for m in (80.0, 75.0, 85.0)], seconds=1.0)
        loops = run_lanes(prepared)
        assert ProposedBlock.lanes_variant(_stacked_controller(prepared))[0] == name
        statuses = _each_lane_is_its_single_run(prepared, loops)
        assert (statuses[-1] == "diverged") == diverges


def _each_lane_is_its_single_run(prepared, loops):
    """Every history of each lane, and the controller state it ends with (a lane that stopped
    keeps its own; scratch arrays aside), equal its single run's; the runs' statuses."""
    statuses = []
    for pr, loop in zip(prepared, loops):
        assert loop.lanes == len(prepared)  # one lane call: not each run alone after a failure
        lane, alone = pr.finish(loop), pr.run()
        assert (lane.status, lane.n_ticks) == (alone.status, alone.n_ticks)
        for field in ("dc", "dm", "force", "dff", "da", "dfb", "xhat"):
            np.testing.assert_array_equal(getattr(lane, field), getattr(alone, field), err_msg=field)
        single = run_lanes([pr])[0].states[1]
        for field in ("z", "xhat", "P", "S"):
            np.testing.assert_array_equal(getattr(loop.states[1], field), getattr(single, field), err_msg=field)
        statuses.append(alone.status)
    return statuses


def _stacked_controller(prepared):
    """The controller state of ``prepared`` stacked as an ensemble stacks it."""
    from dataclasses import replace

    from rths.blocks.ensemble import _stack
    from rths.blocks.run import _roles, _setup

    states = []
    for pr in prepared:
        role, block, params = _roles(pr.comp, pr.params)[1]
        states.append(_setup(role, block, params, replace(pr.ctx, lanes=False)))
    return _stack(block, states)
