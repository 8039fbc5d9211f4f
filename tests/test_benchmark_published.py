"""The RTHS benchmark as published (Silva et al. 2020): the protocol and its switches (the partition
from each trial's drawn specimen, the unit-delayed force, no padding, both sensors' noise from one
sequence), the benchmark's criteria, the actuator's capacity limits as statuses, a whole-loop twin,
and Table 3 case 1 reproduced from ``example:benchmark/table3``."""

import math
import textwrap

import naive_benchmark as nb
import numpy as np
import pandas as pd
import pytest
from helpers import TESTS, invoke

from rths.blocks.builtin.sensors import BandLimitedNoiseBlock
from rths.blocks.builtin.substructures import FrameParams, Silva2020PartitionBlock
from rths.blocks.protocol import Context
from rths.blocks.user import UserBlockSpec, resolve_block
from rths.controllers import LeadPiController, NoneController
from rths.ground_motions import BuiltinRecordSpec, resample, synthetic_record
from rths.indicators import IndicatorSettings, global_indicator_names, global_indicators
from rths.plant import PlantParams
from rths.sensors import BandLimitedNoise, Converter
from rths.silva2020 import PartitionSpec, partition
from rths.simulate import simulate_tracking
from rths.structures import benchmark_case
from rths.study.load import load_study
from rths.vrths import FrameRecursion, frame_recursion, prepare_ground_motion, prepare_vrths, simulate_vrths

FS = 4096.0

STUDY = """\
study: pub
sample_rate_hz: 4096
plant: {model: silva2020}
sensors:
  - {type: band_limited_noise}
  - {type: converter}
vrths:
  structure: {benchmark_case: 1}
  partition: PARTITION
  integrator: zoh
  records: {el_centro: {builtin: el_centro}}
  scaling: {factor: [0.4]}
  duration_s: 1
EXTRA
controllers: {none: {}}
"""


def study(tmp_path, partition="silva2020", extra="", text=STUDY):
    path = tmp_path / "s.yaml"
    path.write_text(text.replace("PARTITION", partition).replace("EXTRA", textwrap.indent(extra, "  ")))
    return load_study(path)


# ----------------------------------------------------------------------------------------------
# the protocol: one preset of four switches, each of which a config can set itself


@pytest.mark.parametrize("extra, expected", [
    ("", ("drawn", 1, 0.0, "shared", "published")),
    ("protocol: published", ("drawn", 1, 0.0, "shared", "published")),
    ("protocol: rths", ("nominal", 0, 10.0, "independent", "rths")),
])
def test_the_protocol_sets_each_switch_into_the_runs_parameters(tmp_path, extra, expected):
    s = study(tmp_path, extra=extra)
    (run,) = s.runs
    v = run["params"]["vrths"]
    got = (v["partition"]["specimen"], v["partition"]["force_delay_ticks"], v["pad_s"],
           run["params"]["sensors"][0]["streams"], v["protocol"])
    assert got == expected
    assert run["columns"]["protocol"] == expected[-1] and run["columns"]["benchmark_case"] == 1


def test_a_switch_the_config_sets_is_kept_under_either_protocol(tmp_path):
    s = study(tmp_path, partition="{type: silva2020, force_delay_ticks: 0}", extra="protocol: published\npad_s: 3")
    v = s.runs[0]["params"]["vrths"]
    assert (v["partition"]["specimen"], v["partition"]["force_delay_ticks"], v["pad_s"]) == ("drawn", 0, 3.0)
    text = STUDY.replace("{type: band_limited_noise}", "{type: band_limited_noise, streams: independent}")
    s = study(tmp_path, extra="protocol: published", text=text)
    assert s.runs[0]["params"]["sensors"][0]["streams"] == "independent"
    # a sweep over the protocol: each point gets its own switches
    s = study(tmp_path, text=STUDY + "sweep: {vrths.protocol: [published, rths]}\n")
    assert [r["params"]["vrths"]["partition"]["specimen"] for r in s.runs] == ["drawn", "nominal"]


def test_protocol_and_specimen_errors_name_the_field(tmp_path):
    from rths.errors import ConfigError

    bad_protocol = STUDY.replace("  partition: PARTITION\n", "").replace("EXTRA", "  protocol: rths")
    with pytest.raises(ConfigError, match=r"s.yaml:\d+: vrths.*protocol.*partition"):
        study(tmp_path, text=bad_protocol)
    servo = STUDY.replace("plant: {model: silva2020}", "plant: {model: servo_hydraulic}")
    with pytest.raises(ConfigError, match=r"specimen: drawn.*plant.silva2020.*specimen: nominal"):
        study(tmp_path, text=servo)
    # the nominal specimen works with any plant
    s = study(tmp_path, partition="{type: silva2020, specimen: nominal}", text=servo)
    assert s.runs[0]["params"]["vrths"]["partition"]["specimen"] == "nominal"


# ----------------------------------------------------------------------------------------------
# the partition from the drawn specimen


def test_a_drawn_trials_ns_is_the_structure_less_its_own_specimen():
    frame = benchmark_case(1)
    k_e = 1.262e6  # a perturbed trial (the nominal is 1.19e6)
    plant = PlantParams(model="silva2020", silva2020={"k_e": k_e})
    ag = resample(synthetic_record(3, duration_s=1.0, dt=0.005, pga_g=0.3), FS)
    prepared = prepare_vrths(frame, ag, FS, NoneController(type="none"), plant, 2, "zoh", 1.0,
                             partition=PartitionSpec())
    rec = prepared.ctx.extra["recursion"]
    spec = PartitionSpec(specimen="nominal", m_e=29.13, k_e=k_e, zeta_e=0.0097)
    ns, (ME, CE, KE) = partition(frame, spec)
    # NS + the trial's specimen is the reference structure, entry by entry
    for X, Nn, E in ((frame.M, ns.M, ME), (frame.C, ns.C, CE), (frame.K, ns.K, KE)):
        np.testing.assert_allclose(Nn + E, X, rtol=1e-15, atol=0)
    assert KE[0, 0] == k_e and CE[0, 0] == pytest.approx(2 * 0.0097 * math.sqrt(k_e * 29.13), rel=1e-15)
    expected = frame_recursion(ns, FS, "zoh", float(ag[0]), ground_mass=frame.M)
    np.testing.assert_array_equal(rec.Phi, expected.Phi)
    np.testing.assert_array_equal(rec.gf, expected.gf)
    # the nominal specimen's NS is another one: the switch does what it says
    nominal = prepare_vrths(frame, ag, FS, NoneController(type="none"), plant, 2, "zoh", 1.0,
                            partition=PartitionSpec(specimen="nominal")).ctx.extra["recursion"]
    assert not np.array_equal(nominal.Phi, rec.Phi)


def _ideal_spring_loop(frame, ag, k_e, delay):
    spec = PartitionSpec(specimen="nominal", m_e=0.0, zeta_e=0.0, k_e=k_e, force_delay_ticks=delay)
    ns, _ = partition(frame, spec)
    rec = frame_recursion(ns, FS, "cdm", float(ag[0]), ground_mass=frame.M)
    ctrl = UserBlockSpec.model_validate(resolve_block(
        {"block": "bench_blocks.py:NsPredictor", "Phi": rec.Phi.tolist(), "Psi": rec.Psi.tolist(),
         "ga": rec.ga.tolist(), "gf": rec.gf.tolist(), "y_prev0": rec.y_prev0.tolist(), "ag": ag.tolist()},
        "controller", TESTS))
    plant = PlantParams(block=resolve_block({"block": "bench_blocks.py:IdealSpringPlant", "k_e": k_e}, "plant", TESTS))
    return simulate_vrths(frame, ag, FS, ctrl, plant, 1, "cdm", 1.0, partition=spec)


def test_ns_plus_a_perturbed_specimen_is_the_reference_with_an_ideal_actuator():
    """A trial's specimen (k_e 6 % above the nominal) and its own NS, an ideal actuator and a
    controller that predicts the NS's next floor 1: the hybrid structure's floors are the
    reference's to round-off when the force drives the step from t_k (delay 0); the benchmark's
    unit delay alone moves them by far more."""
    frame = benchmark_case(1)
    ag = resample(synthetic_record(4, duration_s=8.0, dt=0.005, pga_g=0.4), FS)
    exact = _ideal_spring_loop(frame, ag, 1.262e6, 0)
    assert exact.status == "ok"
    scale = np.abs(exact.ref_floors).max()
    err = np.abs(exact.ns_floors - exact.ref_floors).max()
    assert err < 1e-11 * scale, err / scale
    delayed = _ideal_spring_loop(frame, ag, 1.262e6, 1)
    assert np.abs(delayed.ns_floors - delayed.ref_floors).max() > 1e3 * err


# ----------------------------------------------------------------------------------------------
# the unit delay


def _ns_block(delay, n_ticks=12):
    # a recursion that adds the force it is driven by to y[0]: y_k+1 = y_k + f_in
    rec = FrameRecursion(np.eye(1), np.zeros((1, 1)), np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1), -1, 1)
    ctx = Context(FS, n_ticks, extra={"recursion": rec, "ag": np.zeros(n_ticks), "bound": 1.0,
                                      "force_delay_ticks": delay})
    return Silva2020PartitionBlock.setup(FrameParams(), ctx)


@pytest.mark.parametrize("delay", [0, 1, 3])
def test_the_force_measured_at_tk_reaches_the_ns_step_k_plus_delay(delay):
    s = _ns_block(delay)
    k0 = 4
    y_after = []
    for k in range(12):  # step k moves the NS from t_k to t_k+1, driven by the force it is given
        Silva2020PartitionBlock.step(s, k, 1.0 if k == k0 else 0.0)
        y_after.append(s.y[0])
    # the impulse measured at t_k0 first moves the NS in step k0 + delay (its state at t_k0+delay+1)
    first = next(k for k, y in enumerate(y_after) if y != 0.0)
    assert first == k0 + delay and y_after[-1] == 1.0


def test_the_loops_ns_is_its_twin_driven_by_the_force_one_sample_late():
    import naive

    frame = benchmark_case(2)
    ag = resample(synthetic_record(5, duration_s=3.0, dt=0.005, pga_g=0.4), FS)
    plant = PlantParams(model="silva2020", capacity={"force_n": None})  # `none` saturates the force: run on
    for delay in (1, 0):
        spec = PartitionSpec(force_delay_ticks=delay)
        res = simulate_vrths(frame, ag, FS, NoneController(type="none"), plant, 2, "zoh", 1.0, partition=spec)
        assert res.status == "ok"
        ns, _ = partition(frame, spec)
        twin = naive.NaiveFrame(ns.M, ns.C, ns.K, FS, "zoh", ag[0], ground_mass=frame.M)
        floors = []
        for k in range(len(ag)):
            floors.append(twin.displacements())
            twin.advance(ag[k], (res.force[k - delay] if k >= delay else 0.0))
        np.testing.assert_allclose(res.ns_floors, floors, rtol=1e-9, atol=1e-13)


# ----------------------------------------------------------------------------------------------
# the noise as the shipped model draws it


def test_shared_noise_is_one_sequence_scaled_and_independent_noise_is_unchanged():
    ctx = Context(FS, 5000)
    shared = BandLimitedNoiseBlock.setup(BandLimitedNoise(type="band_limited_noise", seed=9, streams="shared"), ctx)
    rd, rf = math.sqrt(6.25e-14 * FS), math.sqrt(1.16e-3 * FS)
    z = np.random.default_rng(9).standard_normal(5000)
    np.testing.assert_array_equal(shared.nd, rd * z)
    np.testing.assert_array_equal(shared.nf, rf * z)
    indep = BandLimitedNoiseBlock.setup(BandLimitedNoise(type="band_limited_noise", seed=9), ctx)
    rng = np.random.default_rng(9)
    np.testing.assert_array_equal(indep.nd, rd * rng.standard_normal(5000))
    np.testing.assert_array_equal(indep.nf, rf * rng.standard_normal(5000))  # the next 5000: as before
    assert abs(np.corrcoef(indep.nd, indep.nf)[0, 1]) < 0.05


# ----------------------------------------------------------------------------------------------
# the benchmark's criteria


def test_silva2020_criteria_numbering_and_floor1_on_the_measured_displacement(rng):
    N = 500
    ref = rng.normal(size=(N, 3)) + np.array([0.3, -0.2, 0.1])
    ns = ref + 0.1 * rng.normal(size=(N, 3))
    dm = ref[:, 0] + 0.2 * rng.normal(size=N)

    def std(e, r):
        return 100 * np.std(e, ddof=1) / np.std(r, ddof=1)

    def peak(e, r):
        return 100 * np.max(np.abs(e)) / np.max(np.abs(r))

    got = global_indicators(ref, ns, FS, IndicatorSettings(profile="silva2020"), dm)
    assert list(got) == ["j4_nrms_floor1_pct", "j5_peak_floor1_pct", "j6_nrms_floor2_pct", "j7_nrms_floor3_pct",
                         "j8_peak_floor2_pct", "j9_peak_floor3_pct"] == global_indicator_names(3, "silva2020")
    expected = [std(dm - ref[:, 0], ref[:, 0]), peak(dm - ref[:, 0], ref[:, 0]), std(ns[:, 1] - ref[:, 1], ref[:, 1]),
                std(ns[:, 2] - ref[:, 2], ref[:, 2]), peak(ns[:, 1] - ref[:, 1], ref[:, 1]),
                peak(ns[:, 2] - ref[:, 2], ref[:, 2])]
    np.testing.assert_allclose(list(got.values()), expected, rtol=1e-12)
    # floor 1 from the substructure instead: the same numbers on ns[:, 0]
    sub = global_indicators(ref, ns, FS, IndicatorSettings(profile="silva2020", floor1="substructure"), dm)
    assert sub["j4_nrms_floor1_pct"] == pytest.approx(std(ns[:, 0] - ref[:, 0], ref[:, 0]), rel=1e-12)
    assert sub["j6_nrms_floor2_pct"] == got["j6_nrms_floor2_pct"]
    # the seed profile keeps its numbering and the substructure's floor 1
    seed = global_indicators(ref, ns, FS, IndicatorSettings(), dm)
    assert list(seed) == global_indicator_names(3) and "j7_peak_floor1_pct" in seed
    rms = 100 * np.sqrt(np.sum((ns[:, 0] - ref[:, 0]) ** 2) / np.sum(ref[:, 0] ** 2))
    assert seed["j4_nrms_floor1_pct"] == pytest.approx(rms, rel=1e-12)
    with pytest.raises(ValueError, match="measured displacement"):
        global_indicators(ref, ns, FS, IndicatorSettings(profile="silva2020"))


# ----------------------------------------------------------------------------------------------
# the actuator's capacity limits


IDEAL = {"model": "ideal", "damper": {"enabled": False}, "stroke_limit": 1.0}


def test_stroke_capacity_on_a_hand_case():
    d = 1e-4 * np.arange(200)  # the ideal actuator's piston reaches d_k-1 at t_k
    res = simulate_tracking(d, FS, plant=PlantParams(**IDEAL, capacity={"stroke_m": 0.00505}))
    k = 52  # the first tick with x = d[k - 1] = 0.0051 >= 0.00505
    assert res.status == "stroke_capacity" and len(res.dm) == k
    assert res.fail_time_s == k / FS and res.capacity_limit == 0.00505
    assert res.capacity_value == pytest.approx(d[k - 1], rel=1e-15)
    # reaching the limit counts: x equal to it ends the run
    exact = simulate_tracking(d, FS, plant=PlantParams(**IDEAL, capacity={"stroke_m": float(d[60])}))
    assert exact.status == "stroke_capacity" and exact.fail_time_s == 61 / FS


def test_velocity_capacity_on_a_hand_case():
    t = np.arange(400) / FS
    d = 20.0 * t ** 2  # velocity over the tick before t_k: (d_k-1 - d_k-2) fs; 0.5 m/s at about 51 ticks
    res = simulate_tracking(d, FS, plant=PlantParams(**IDEAL, capacity={"velocity_m_s": 0.5}))
    v = np.diff(d) * FS  # v[j] = (d[j+1] - d[j]) fs, the velocity at t_{j+2}
    k = int(np.argmax(v >= 0.5)) + 2
    assert res.status == "velocity_capacity" and res.fail_time_s == k / FS
    assert res.capacity_value == pytest.approx(v[k - 2], rel=1e-12) and res.capacity_limit == 0.5


def test_force_capacity_on_a_hand_case_against_the_plants_twin():
    import naive_silva2020 as nv

    d = 0.009 * np.sin(2 * np.pi * 2.0 * np.arange(2048) / FS)
    plant = PlantParams(model="silva2020")
    assert plant.capacity.force_n == 8900.0  # the benchmark's evaluation refuses a run at its force limit
    res = simulate_tracking(d, FS, plant=plant)
    twin = nv.NaiveTransferSystem(plant.silva2020)
    for k in range(len(d)):  # the `none` controller: the command is d
        F = twin.s[2]
        if abs(F) >= 8900.0:
            break
        twin.tick(d[k], 1 / FS, 2)
    assert res.status == "force_capacity" and res.fail_time_s == k / FS
    assert res.capacity_value == pytest.approx(F, rel=1e-9) and abs(F) >= 8900.0
    assert "8900" in res.reason
    off = simulate_tracking(d, FS, plant=PlantParams(model="silva2020", capacity={"force_n": None}))
    assert off.status == "ok"  # the saturation alone keeps the plant bounded


def test_capacity_lanes_equal_single_runs():
    from rths.blocks.ensemble import run_lanes
    from rths.simulate import prepare_tracking

    d = 0.009 * np.sin(2 * np.pi * 2.0 * np.arange(2048) / FS)
    plants = [PlantParams(model="silva2020", capacity=c) for c in
              ({}, {"force_n": None}, {"force_n": None, "stroke_m": 0.006}, {"force_n": None, "velocity_m_s": 0.2},
               {"force_n": 1e7})]
    prepared = [prepare_tracking(d, FS, NoneController(type="none"), p) for p in plants]
    lanes = [pr.finish(loop) for pr, loop in zip(prepared, run_lanes(prepared))]
    assert max(loop.lanes for loop in run_lanes(prepared)) > 1
    for p, lane in zip(plants, lanes):
        alone = simulate_tracking(d, FS, plant=p)
        assert lane.status == alone.status
        np.testing.assert_array_equal([lane.fail_time_s, lane.capacity_limit, lane.capacity_value],
                                      [alone.fail_time_s, alone.capacity_limit, alone.capacity_value])
        np.testing.assert_array_equal(lane.dm, alone.dm)
    assert [r.status for r in lanes] == ["force_capacity", "ok", "stroke_capacity", "velocity_capacity", "ok"]


def test_a_capacity_run_is_a_row_and_the_sweep_goes_on(tmp_path):
    cfg = tmp_path / "cap.yaml"
    cfg.write_text(textwrap.dedent("""\
        study: cap
        sample_rate_hz: 4096
        plant: {model: silva2020}
        signals:
          small: {type: sine, frequency_hz: 2, amplitude_m: 0.002, duration_s: 0.5}
          large: {type: sine, frequency_hz: 2, amplitude_m: 0.009, duration_s: 0.5}
        controllers: {none: {}}
        """))
    out = tmp_path / "res"
    r = invoke("run", cfg, "--out", out, "-q")
    assert r.exit_code == 1, r.output  # a run at the capacity is not ok (--capacity-ok: 0, tests/test_failures.py)
    assert " ".join(r.output.split()).endswith("cap: 2 runs: 0 reused, 2 computed, 0 recomputed (stale), 0 failed, "
                                               "1 at the actuator's capacity"), r.output  # (the console wraps at 80)
    df = pd.read_parquet(out / "cap" / "indicators.parquet").set_index("signal")
    assert df.loc["small", "status"] == "ok" and np.isnan(df.loc["small", "capacity_value"])
    assert df.loc["large", "status"] == "force_capacity"
    assert df.loc["large", "capacity_limit"] == 8900.0 and abs(df.loc["large", "capacity_value"]) >= 8900.0
    assert 0 < df.loc["large", "fail_time_s"] < 0.5 and np.isnan(df.loc["large", "j2_nrms_pct"])


def test_a_force_limit_on_a_plant_that_reports_no_force_is_an_error():
    plant = PlantParams(block=resolve_block({"block": "bench_blocks.py:IdealSpringPlant"}, "plant", TESTS),
                        capacity={"force_n": 100.0})
    with pytest.raises(ValueError, match=r"plant.capacity.force_n.*actuator\(\)"):
        simulate_tracking(np.zeros(10), FS, plant=plant)
    stroke = PlantParams(block=resolve_block({"block": "bench_blocks.py:IdealSpringPlant"}, "plant", TESTS),
                         capacity={"stroke_m": 1e-3})  # the stroke needs only the plant's output
    assert simulate_tracking(1e-4 * np.arange(30), FS, plant=stroke).status == "stroke_capacity"


# ----------------------------------------------------------------------------------------------
# the whole published loop against its twin, and Table 3


def _published_rths(ag, seed, case=1):
    frame = benchmark_case(case)
    sensors = [BandLimitedNoise(type="band_limited_noise", seed=seed, streams="shared"),
               Converter(type="converter", measured=False)]
    return simulate_vrths(frame, ag, FS, LeadPiController(type="lead_pi"), PlantParams(model="silva2020"), 2, "zoh",
                          1.0, sensors=sensors, partition=PartitionSpec())


@pytest.mark.slow
def test_the_published_loop_equals_its_numpy_twin():
    ag, _ = prepare_ground_motion(BuiltinRecordSpec(builtin="el_centro"), ".", FS, "el_centro", factor=0.4,
                                  duration_s=12.0)
    res = _published_rths(ag, 31)
    assert res.status == "ok"
    z = np.random.default_rng(31).standard_normal(len(ag))
    frame = benchmark_case(1)
    twin = nb.published_run(frame.M, frame.C, frame.K, ag, FS, math.sqrt(6.25e-14 * FS) * z,
                            math.sqrt(1.16e-3 * FS) * z)
    assert np.abs(twin["F"]).max() < 8900  # the twin's plant is linear: the saturation never acts here
    peak = np.abs(twin["yn"]).max()
    # RK4 (2 sub-steps) against the exact plant, and a quantum now and then: within a few quanta
    assert np.abs(res.dm - twin["xm"]).max() < 5 * nb.QUANTUM, np.abs(res.dm - twin["xm"]).max()
    assert np.abs(res.ns_floors - twin["ns"]).max() < 1e-3 * peak
    np.testing.assert_allclose(res.ref_floors, twin["ref"], rtol=1e-9, atol=1e-12 * peak)
    ours = global_indicators(res.ref_floors, res.ns_floors, FS, IndicatorSettings(profile="silva2020"), res.dm)
    theirs = nb.benchmark_criteria(twin, FS)
    for j, name in zip(("j4", "j5", "j6", "j7", "j8", "j9"), global_indicator_names(3, "silva2020")):
        assert ours[name] == pytest.approx(theirs[j], rel=2e-3), name


TABLE3_CASE1 = {"j1_delay_ms": 4.6, "j2_nrms_pct": 10.4, "j3_peak_pct": 11.5, "j4_nrms_floor1_pct": 36.1,
                "j5_peak_floor1_pct": 19.0, "j6_nrms_floor2_pct": 32.3, "j7_nrms_floor3_pct": 32.4,
                "j8_peak_floor2_pct": 14.8, "j9_peak_floor3_pct": 14.8}
"""Table 3 of Silva et al. (2020), case 1: the sample controller, El Centro x 0.4, the nominal trial."""


def test_table3_case1_from_the_bundled_example(tmp_path):
    out = tmp_path / "res"
    r = invoke("run", "example:benchmark/table3", "--out", out, "-q",
               "--set", "sweep.vrths.structure.benchmark_case=[1]")
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(out / "table3" / "indicators.parquet")
    (row,) = df.to_dict("records")
    assert row["status"] == "ok" and row["benchmark_case"] == 1 and row["protocol"] == "published"
    # J1 to the 0.1 ms the table prints; J2, J4, J6-J9 within 2 %; the peaks J3, J5 (sensitive to
    # the noise sequence, which MATLAB's generator drew) within 5 %
    assert round(row["j1_delay_ms"], 1) == TABLE3_CASE1["j1_delay_ms"]
    for col in ("j2_nrms_pct", "j4_nrms_floor1_pct", "j6_nrms_floor2_pct", "j7_nrms_floor3_pct", "j8_peak_floor2_pct",
                "j9_peak_floor3_pct"):
        assert row[col] == pytest.approx(TABLE3_CASE1[col], rel=0.02), col
    for col in ("j3_peak_pct", "j5_peak_floor1_pct"):
        assert row[col] == pytest.approx(TABLE3_CASE1[col], rel=0.05), col
