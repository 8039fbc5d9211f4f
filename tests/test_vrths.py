"""Virtual RTHS: NS + reference integrators, the coupled loop against its twin, J4-J9, configs."""

import textwrap

import naive
import numpy as np
import pandas as pd
import pytest
from helpers import invoke
from scipy import signal as sps

from rths.controllers import AemAcController, ImController, NoneController, ProposedController
from rths.ground_motions import BuiltinRecordSpec, FileRecordSpec, builtin_data, resample, synthetic_record
from rths.indicators import IndicatorSettings, global_indicator_names, global_indicators, tracking_indicators
from rths.plant import PlantParams
from rths.signals import ReferenceResponseSignal
from rths.simulate import simulate_tracking
from rths.structures import paper_3story, state_space
from rths.vrths import prepare_ground_motion, simulate_reference, simulate_vrths

FS = 1024.0
NO_DAMPER_IDEAL = PlantParams(model="ideal", damper={"enabled": False})


def synthetic_ag(seconds=6.0, pga=0.4, seed=3):
    gm = synthetic_record(seed, duration_s=seconds, dt=0.005, pga_g=pga)
    return resample(gm, FS)


@pytest.mark.parametrize("integrator", ["cdm", "zoh"])
def test_no_damper_ideal_actuator_ns_equals_reference_and_lsim(integrator):
    frame = paper_3story()
    ag = synthetic_ag()
    res = simulate_vrths(frame, ag, FS, ImController(type="im"), NO_DAMPER_IDEAL, integrator=integrator)
    assert res.status == "ok"
    # no force in either: the NS and the reference are the same recursion
    np.testing.assert_array_equal(res.ns_floors, res.ref_floors)
    ss = state_space(frame)
    t = np.arange(len(ag)) / FS
    if integrator == "zoh":
        # exact ZOH discretisation: lsim with a held input agrees to round-off
        _, y, _ = sps.lsim((ss.A, ss.B, ss.C, ss.D), np.column_stack([ag, np.zeros_like(ag)]), t, interp=False)
        np.testing.assert_allclose(res.ref_floors, y, rtol=0, atol=1e-10 * np.abs(y).max())
    else:
        # central difference is second order: against lsim (linear input) within O(dt^2)
        _, y, _ = sps.lsim((ss.A, ss.B, ss.C, ss.D), np.column_stack([ag, np.zeros_like(ag)]), t)
        np.testing.assert_allclose(res.ref_floors, y, rtol=0, atol=2e-3 * np.abs(y).max())


@pytest.mark.parametrize("integrator", ["cdm", "zoh"])
def test_reference_kernel_matches_its_twin(integrator):
    frame = paper_3story()
    ag = synthetic_ag(4.0)
    ref = simulate_reference(frame, ag, FS, PlantParams(), integrator, substeps=2)
    nf = naive.NaiveFrame(frame.M, frame.C, frame.K, FS, integrator, ag[0])
    floors, force = naive.naive_reference(nf, ag, 2, naive.NaivePlant(PlantParams()))
    np.testing.assert_allclose(ref.floors, floors, rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(ref.force, force, rtol=1e-8, atol=1e-9)
    assert np.abs(force).max() > 500  # the damper works (about 1 kN at this level)


@pytest.mark.parametrize("spec", [NoneController(type="none"), ImController(type="im"),
                                  ProposedController(type="proposed")], ids=lambda s: s.type)
@pytest.mark.parametrize("integrator", ["cdm", "zoh"])
def test_vrths_loop_matches_its_twin(spec, integrator):
    frame = paper_3story()
    ag = synthetic_ag(1.5)
    res = simulate_vrths(frame, ag, FS, spec, PlantParams(), 2, integrator)
    nf = naive.NaiveFrame(frame.M, frame.C, frame.K, FS, integrator, ag[0])
    d = np.zeros(len(ag))
    tw = naive.naive_tracking(d, FS, 2, PlantParams(), spec, ns=nf, ag=ag)
    assert res.status == tw["status"] == "ok"
    scale = np.abs(tw["dm"]).max()
    np.testing.assert_allclose(res.d, d, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(res.dm, tw["dm"], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(res.dc, tw["dc"], rtol=0, atol=1e-9 * np.abs(tw["dc"]).max())
    np.testing.assert_allclose(res.ns_floors, tw["floors"], rtol=0, atol=1e-9 * np.abs(tw["floors"]).max())


def test_vrths_desired_replayed_as_a_prescribed_signal_gives_the_same_loop():
    # the controller and plant only see d: replaying the NS floor 1 must reproduce d^m exactly
    frame = paper_3story()
    ag = synthetic_ag(3.0)
    spec = ProposedController(type="proposed")
    v = simulate_vrths(frame, ag, FS, spec)
    t = simulate_tracking(v.d, FS, spec)
    np.testing.assert_array_equal(v.dm, t.dm)
    np.testing.assert_array_equal(v.dc, t.dc)


def test_ideal_actuator_follows_the_command_one_tick_later():
    d = np.sin(np.arange(200) / 20) * 0.004
    res = simulate_tracking(d, FS, NoneController(type="none"), PlantParams(model="ideal"))
    np.testing.assert_array_equal(res.dm[1:], d[:-1])
    assert res.force[0] == 0 and np.abs(res.force).max() > 100  # the damper still resists


def test_global_indicators_by_hand():
    ref = np.array([[1.0, 2.0, 4.0], [-1.0, -2.0, -4.0], [0.5, 1.0, 2.0], [0.0, 0.0, 0.0]])
    ns = ref.copy()
    ns[:, 0] += [0.1, 0.0, -0.1, 0.0]  # floor 1 off by 0.1 twice
    out = global_indicators(ref, ns, 1.0, IndicatorSettings())
    # J4 = sqrt(0.02 / 2.25) = 9.428 %, J7 = 0.1 / 1 = 10 %; floors 2-3 exact
    assert out["j4_nrms_floor1_pct"] == pytest.approx(100 * np.sqrt(0.02 / 2.25))
    assert out["j7_peak_floor1_pct"] == pytest.approx(10.0)
    assert out["j5_nrms_floor2_pct"] == 0 and out["j9_peak_floor3_pct"] == 0
    assert list(out) == list(global_indicator_names(3))
    assert global_indicator_names(4)[-2:] == ["j10_nrms_floor4_pct", "j11_peak_floor4_pct"]


def test_el_centro_04g_ordering_and_reference_peaks():
    ag, _ = prepare_ground_motion(BuiltinRecordSpec(builtin="el_centro"), ".", FS, "el_centro", pga_g=0.4)
    frame = paper_3story()
    ref = simulate_reference(frame, ag, FS)
    # model-spec 4.4: peak floor displacements 19.3 / 33.1 / 39.9 mm for this frame at i = 0
    np.testing.assert_allclose(np.abs(ref.floors).max(axis=0) * 1e3, [19.3, 33.1, 39.9], atol=0.1)
    j = {}
    for spec in (ImController(type="im"), AemAcController(type="aem_ac"), ProposedController(type="proposed")):
        r = simulate_vrths(frame, ag, FS, spec, reference=ref)
        j[spec.type] = tracking_indicators(r.d, r.dm, FS)
    assert j["im"]["j2_nrms_pct"] > j["aem_ac"]["j2_nrms_pct"] > j["proposed"]["j2_nrms_pct"]
    assert j["proposed"]["j1_delay_ms"] == 0.0


def test_dis1_is_the_reference_floor1_response(tmp_path):
    """Dis.1 from the built-in El Centro, and the same bytes as a file record: bit-identical."""
    rec = BuiltinRecordSpec(builtin="el_centro")
    d = ReferenceResponseSignal(type="reference_response", record=rec, pga_g=0.4).generate(FS)
    assert np.abs(d).max() * 1e3 == pytest.approx(19.3, abs=0.1)
    (tmp_path / "ec.csv").write_bytes(builtin_data("el_centro"))
    as_file = FileRecordSpec(type="file", path="ec.csv")
    d_file = ReferenceResponseSignal(type="reference_response", record=as_file, pga_g=0.4).generate(FS, tmp_path)
    np.testing.assert_array_equal(d, d_file)


def test_divergence_is_a_row_with_its_time(tmp_path):
    # a huge record: the uncompensated actuator leaves its +/-125 mm stroke
    cfg = tmp_path / "v.yaml"
    cfg.write_text(textwrap.dedent("""\
        study: big
        vrths:
          records:
            syn: {type: synthetic, seed: 2, duration_s: 8.0}
          scaling: {pga_g: [0.3, 6.0]}
        controllers:
          none: {}
        save_histories: true
        """))
    res = invoke("run", cfg, "--out", tmp_path / "out")
    assert res.exit_code == 1, res.output  # the diverged run
    df = pd.read_parquet(tmp_path / "out" / "big" / "indicators.parquet").set_index("pga_g")
    assert df.loc[0.3, "status"] == "ok" and df.loc[6.0, "status"] == "diverged"
    assert 0 < df.loc[6.0, "fail_time_s"] < 8.0 and "stroke" in df.loc[6.0, "message"]
    assert pd.isna(df.loc[6.0, "j4_nrms_floor1_pct"]) and df.loc[0.3, "j4_nrms_floor1_pct"] > 0
    assert list(df.columns[:3]) == ["run_id", "study", "signal"] and "record" in df.columns
    h = pd.read_parquet(tmp_path / "out" / "big" / "histories" / f"{df.loc[0.3, 'run_id']}.parquet")
    assert {"ns_floor1_m", "ns_floor3_m", "ref_floor1_m", "ref_force_n", "force_n"} <= set(h.columns)


def test_paper_vrths_config_expands_to_45_runs():
    res = invoke("validate", "example:paper/vrths")
    assert res.exit_code == 0, res.output
    assert "45 runs" in res.output
    assert "3.039" in res.output and "12.303" in res.output  # natural frequencies [Hz]


def test_missing_record_file_names_path_and_record(tmp_path):
    cfg = tmp_path / "v.yaml"
    cfg.write_text("study: s\nvrths:\n  records:\n    kobe: {type: file, path: nope/kobe.csv}\n"
                   "controllers:\n  im: {}\n")
    res = invoke("validate", cfg)
    assert res.exit_code == 2
    assert f"{cfg}:4: vrths.records.kobe.path" in res.output and "nope/kobe.csv" in res.output
    assert "'kobe'" in res.output


def test_overlong_synthetic_record_is_a_config_error_at_once(tmp_path):
    import time

    cfg = tmp_path / "v.yaml"
    cfg.write_text("study: s\nvrths:\n  records:\n    syn: {type: synthetic, seed: 1, duration_s: 1.0e9}\n"
                   "controllers:\n  im: {}\n")
    t0 = time.perf_counter()
    res = invoke("validate", cfg)
    assert res.exit_code == 2 and time.perf_counter() - t0 < 5
    assert f"{cfg}:4: vrths.records.syn: duration_s / dt = 1e+09 / 0.005 is 2e+11 samples; expected at most" \
        in res.output


def test_four_story_frame_gets_its_own_columns(tmp_path):
    cfg = tmp_path / "v.yaml"
    cfg.write_text("study: four\nvrths:\n  structure: {preset: paper_4story}\n  records:\n"
                   "    syn: {type: synthetic, seed: 5, duration_s: 3.0}\ncontrollers:\n  proposed: {}\n")
    res = invoke("run", cfg, "--out", tmp_path / "out", "-q")
    assert res.exit_code == 0, res.output
    df = pd.read_parquet(tmp_path / "out" / "four" / "indicators.parquet")
    assert {"j10_nrms_floor4_pct", "j11_peak_floor4_pct", "j9_peak_floor3_pct"} <= set(df.columns)
    assert df.status[0] == "ok"


def test_a_reference_that_diverges_first_ends_the_run():
    # J4.. compare the NS with the reference: where the reference has left its bound, no
    # global indicator can be computed, so the run is diverged at the reference's time
    ag = synthetic_ag(4.0, pga=0.4)
    frame = paper_3story()
    plant = PlantParams()
    ref = simulate_reference(frame, ag, FS, plant, "cdm", 2, 0.002)
    assert ref.status == "diverged" and 0 < ref.fail_time_s < 4.0
    res = simulate_vrths(frame, ag, FS, ImController(type="im"), plant, 2, "cdm", 1.0, reference=ref)
    assert res.status == "diverged" and res.fail_time_s == ref.fail_time_s
    assert "reference structure" in res.reason
    ok = simulate_vrths(frame, ag, FS, ImController(type="im"), plant, 2, "cdm", 1.0)
    assert ok.status == "ok"
