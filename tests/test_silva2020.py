"""The RTHS benchmark (Silva et al. 2020): the transfer system against the facts' check values and
its plain-Python twin, the building cases, the partition, the sensors and converters."""


import naive_silva2020 as nv
import numpy as np
import pytest
from helpers import TESTS
from scipy import signal as sps
from scipy.linalg import expm

from rths.blocks.builtin.silva2020 import silva2020_consts
from rths.blocks.kernels.silva2020 import convert
from rths.blocks.user import UserBlockSpec, resolve_block
from rths.controllers import NoneController
from rths.ground_motions import resample, synthetic_record
from rths.plant import PlantParams
from rths.sensors import BandLimitedNoise, Converter
from rths.silva2020 import PartitionSpec, Silva2020Params, linear_state_space, partition, transfer_function
from rths.simulate import simulate_tracking
from rths.structures import benchmark_case
from rths.vrths import frame_recursion, simulate_vrths

FS = 4096.0
NOMINAL = Silva2020Params()
PLANT = PlantParams(model="silva2020")
SATURATING = PlantParams(model="silva2020", capacity={"force_n": None})  # the saturation alone, no capacity stop


def freq_response(num, den, f_hz):
    return np.polyval(num, 2j * np.pi * f_hz) / np.polyval(den, 2j * np.pi * f_hz)


def test_assembled_nominal_plant_has_the_check_values():
    num, den = transfer_function(NOMINAL)
    assert len(den) == 6 and len(num) == 1  # fifth order, all-pole
    assert num[0] / den[-1] == pytest.approx(1.00751, rel=1e-4)
    poles = np.roots(den)
    check = [-8.00 + 421.81j, -8.00 - 421.81j, -184.0 + 229.91j, -184.0 - 229.91j, -48.21]
    for c in check:
        assert np.min(np.abs(poles - c)) / abs(c) < 1e-4, (c, poles)
    table = {1: (0.99939, -8.986, 24.96), 2: (0.97619, -17.733, 24.63), 5: (0.85088, -40.934, 22.74),
             10: (0.63290, -68.441, 19.01), 20: (0.40555, -102.827, 14.28)}
    for f, (gain, phase_deg, delay_ms) in table.items():
        G = freq_response(num, den, f)
        assert abs(G) == pytest.approx(gain, rel=1e-4)
        assert np.degrees(np.angle(G)) == pytest.approx(phase_deg, rel=1e-4)
        # the phase delay is printed to 0.01 ms: within half a unit of its last digit
        assert -np.angle(G) / (2 * np.pi * f) * 1e3 == pytest.approx(delay_ms, abs=0.005)
    # the state space the block integrates is the same system (another assembly)
    A, B, C = linear_state_space(NOMINAL)
    num2, den2 = sps.ss2tf(A, B[:, None], C[None, :], np.zeros((1, 1)))
    for f in (0.5, 3.0, 15.0, 40.0):
        np.testing.assert_allclose(freq_response(num2[0], den2, f), freq_response(num, den, f), rtol=1e-8)


def _exact_zoh(p, u):
    A, B, C = linear_state_space(p)
    aug = np.zeros((6, 6))
    aug[:5, :5], aug[:5, 5] = A / FS, B / FS
    E = expm(aug)
    z, y = np.zeros(5), np.zeros(len(u))
    for k, uk in enumerate(u):
        y[k] = C @ z
        z = E[:5, :5] @ z + E[:5, 5] * uk
    return y


def test_block_is_the_exact_discretisation_below_saturation_and_its_gain_and_phase():
    # a held 5 mm chirp, no saturation: RK4 (2 sub-steps) against the exact ZOH solution
    t = np.arange(int(8 * FS)) / FS
    u = 0.005 * np.sin(2 * np.pi * (0.5 * t + 0.5 * 1.2 * t * t))
    res = simulate_tracking(u, FS, plant=PLANT, substeps=2)
    y = _exact_zoh(NOMINAL, u)
    assert np.abs(res.force).max() < 8900
    assert np.abs(res.dm - y).max() < 1e-7 * np.abs(y).max()  # measured: 4e-9
    # the simulated plant's steady-state gain and phase at 2 and 5 Hz (sines held at 4096 Hz: the
    # hold adds half a sample of delay)
    num, den = transfer_function(NOMINAL)
    for f in (2.0, 5.0):
        n = int(6 * FS)
        t = np.arange(n) / FS
        r = simulate_tracking(0.004 * np.sin(2 * np.pi * f * t), FS, plant=PLANT, substeps=2)
        tail = slice(n // 2, n)
        basis = np.exp(-2j * np.pi * f * t[tail])
        H = (r.dm[tail] @ basis) / (0.004 * np.sin(2 * np.pi * f * t[tail]) @ basis)
        G = freq_response(num, den, f) * np.exp(-1j * np.pi * f / FS)
        assert abs(H - G) / abs(G) < 2e-3


def test_block_against_its_twin_with_saturation(rng):
    p = Silva2020Params(k_e=1.3e6, a3=2.0)
    plant = PlantParams(model="silva2020", silva2020=p.model_dump(), capacity={"force_n": None})
    n = 3000
    u = np.cumsum(rng.normal(0, 4e-4, n))  # a random walk: reaches the 8900 N saturation
    res = simulate_tracking(u, FS, plant=plant, substeps=3)
    twin = nv.NaiveTransferSystem(p)
    xs, fs_ = [], []
    for uk in u:
        x, f = twin.output()
        xs.append(x)
        fs_.append(f)
        twin.tick(uk, 1 / FS, 3)
    np.testing.assert_allclose(res.dm, xs, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(res.force, fs_, rtol=1e-9, atol=1e-7)
    assert np.abs(res.force).max() == pytest.approx(8900.0, rel=1e-12)  # saturated, and f = F_s
    assert (np.abs(res.force) > 8899.999).mean() > 0.05


def test_substep_accuracy_under_saturation():
    # a 12 mm, 5 Hz held sine saturates the force; against 64 sub-steps (the README's figures)
    t = np.arange(int(4 * FS)) / FS
    u = 0.012 * np.sin(2 * np.pi * 5 * t)
    ref = simulate_tracking(u, FS, plant=SATURATING, substeps=64)
    assert np.abs(ref.force).max() == pytest.approx(8900, rel=1e-12)
    err = {n: np.abs(simulate_tracking(u, FS, plant=SATURATING, substeps=n).dm - ref.dm).max() / np.abs(ref.dm).max()
           for n in (1, 2, 4)}
    assert err[2] < 5e-5 and err[4] < err[2] < err[1]


def test_c_e_follows_k_e():
    p = Silva2020Params(k_e=1.25e6)
    assert p.c_e == pytest.approx(2 * 0.0097 * np.sqrt(1.25e6 * 29.13), rel=1e-15)
    assert NOMINAL.c_e == pytest.approx(114.22, abs=0.005)


# ----------------------------------------------------------------------------------------------
# building cases and the partition


@pytest.mark.parametrize("case, freqs, zeta", [(1, (3.6124, 15.9966, 38.0862), 0.05),
                                               (2, (3.4443, 15.2521, 36.3137), 0.04),
                                               (3, (3.1683, 14.0299, 33.4038), 0.03),
                                               (4, (3.6124, 15.9966, 38.0862), 0.03)])
def test_building_cases_natural_frequencies_and_damping(case, freqs, zeta):
    frame = benchmark_case(case)
    np.testing.assert_allclose(frame.natural_frequencies_hz(), freqs, rtol=2e-5)
    np.testing.assert_allclose(frame.damping_ratios(), zeta, atol=1e-5)


def test_partition_ns_plus_specimen_is_the_structure():
    frame = benchmark_case(1)
    ns, (ME, CE, KE) = partition(frame, PartitionSpec(type="silva2020"))
    for X, N, E in ((frame.M, ns.M, ME), (frame.C, ns.C, CE), (frame.K, ns.K, KE)):
        np.testing.assert_allclose(N + E, X, rtol=1e-15, atol=0)
        assert np.count_nonzero(E) == 1 and E[0, 0] > 0  # only the (1,1) entry
    assert KE[0, 0] == 1.19e6 and ME[0, 0] == 29.13
    assert CE[0, 0] == pytest.approx(114.22, abs=0.005)
    assert PartitionSpec.model_validate("silva2020") == PartitionSpec(type="silva2020")


def _ag(seconds=8.0):
    return resample(synthetic_record(4, duration_s=seconds, dt=0.005, pga_g=0.4), FS)


def test_ideal_loop_reproduces_the_reference_to_round_off():
    """NS (case 1 minus a spring specimen at DOF 1, central difference) + an ideal actuator + the
    spring, with a controller that commands the NS's next floor-1 displacement (no lag): the loop's
    floors are the whole structure's to round-off (the ground load -M iota a_g, the force's sign and
    DOF, the NS and reference recursions)."""
    frame = benchmark_case(1)
    spec = PartitionSpec(type="silva2020", specimen="nominal", force_delay_ticks=0, m_e=0.0, zeta_e=0.0, k_e=1.19e6)
    ag = _ag()
    ns, _ = partition(frame, spec)
    rec = frame_recursion(ns, FS, "cdm", float(ag[0]), ground_mass=frame.M)
    ctrl = UserBlockSpec.model_validate(resolve_block(
        {"block": "bench_blocks.py:NsPredictor", "Phi": rec.Phi.tolist(), "Psi": rec.Psi.tolist(),
         "ga": rec.ga.tolist(), "gf": rec.gf.tolist(), "y_prev0": rec.y_prev0.tolist(), "ag": ag.tolist()},
        "controller", TESTS))
    plant = PlantParams(block=resolve_block({"block": "bench_blocks.py:IdealSpringPlant", "k_e": 1.19e6}, "plant",
                                            TESTS))
    res = simulate_vrths(frame, ag, FS, ctrl, plant, 1, "cdm", 1.0, partition=spec)
    assert res.status == "ok"
    scale = np.abs(res.ref_floors).max()
    assert scale > 1e-3
    err = np.abs(res.ns_floors - res.ref_floors).max()
    assert err < 1e-11 * scale, err / scale  # measured: 1.5e-12 after 32768 steps
    # the measured displacement is the NS's own floor 1, one tick on (the ideal actuator)
    np.testing.assert_array_equal(res.dm[1:], res.d[1:])
    # the same loop with the benchmark's unit delay (the `none` controller) is not the reference:
    # the partition error the benchmark's plant then adds to
    lagged = simulate_vrths(frame, ag, FS, NoneController(type="none"), plant, 1, "cdm", 1.0, partition=spec)
    assert np.abs(lagged.ns_floors - lagged.ref_floors).max() > 1e3 * err


def test_partitioned_ns_matches_its_twin_and_the_reference_is_the_linear_structure():
    import naive

    frame = benchmark_case(2)
    spec = PartitionSpec(type="silva2020", force_delay_ticks=0)  # the unit delay: tests/test_benchmark_published.py
    ag = _ag(3.0)
    ns, _ = partition(frame, spec)
    res = simulate_vrths(frame, ag, FS, NoneController(type="none"), SATURATING, 2, "zoh", 1.0, partition=spec)
    assert res.status == "ok"
    twin = naive.NaiveFrame(ns.M, ns.C, ns.K, FS, "zoh", ag[0], ground_mass=frame.M)
    floors = []
    for k in range(len(ag)):
        floors.append(twin.displacements())
        twin.advance(ag[k], res.force[k])
    np.testing.assert_allclose(res.ns_floors, floors, rtol=1e-9, atol=1e-13)
    whole = naive.NaiveFrame(frame.M, frame.C, frame.K, FS, "zoh", ag[0])
    ref = []
    for k in range(len(ag)):
        ref.append(whole.displacements())
        whole.advance(ag[k], 0.0)
    np.testing.assert_allclose(res.ref_floors, ref, rtol=1e-9, atol=1e-13)


# ----------------------------------------------------------------------------------------------
# sensors and converters


Q = 2.0 ** -18


@pytest.mark.parametrize("v, expected", [(3 * Q, 3 * Q), (2.5 * Q, 3 * Q), (-2.5 * Q, -3 * Q), (2.4 * Q, 2 * Q),
                                         (-2.6 * Q, -3 * Q), (0.5 * Q, Q), (0.49 * Q, 0.0), (0.0, 0.0),
                                         (4.0, 996147 * Q), (-5.0, -996147 * Q), (3.8, 996147 * Q),
                                         (0.001, 262 * Q), (1e-3 + 0.5 * Q, 263 * Q)])
def test_converter_hand_cases(v, expected):
    assert convert(v, 3.8, Q) == expected
    assert nv.naive_convert(v, 3.8, Q) == expected
    assert convert(v, np.inf, 0.0) == v  # both off: the signal itself
    assert convert(v, 3.8, 0.0) == min(max(v, -3.8), 3.8)


def test_converter_against_its_twin_on_random_values(rng):
    values = np.concatenate([rng.normal(0, 0.01, 500), rng.normal(0, 5, 100), (rng.integers(-10**6, 10**6, 200)
                                                                               + 0.5) * Q])
    for q in (Q, 1e-4, 0.37):
        for v in values:
            assert convert(v, 3.8, q) == nv.naive_convert(float(v), 3.8, q)


def test_converters_in_the_loop_put_every_converted_signal_on_the_grid():
    d = 0.003 * np.sin(2 * np.pi * 1.3 * np.arange(4096) / FS)
    ideal = PlantParams(model="ideal", damper={"enabled": False})
    res = simulate_tracking(d, FS, plant=ideal, sensors=[Converter(type="converter")])
    for sig in (res.d, res.dm, res.dc):
        np.testing.assert_array_equal(np.round(sig / Q) * Q, sig)
    np.testing.assert_array_equal(res.d, [convert(v, 3.8, Q) for v in d])  # the A/D of the desired
    assert not np.array_equal(res.d, d) and np.abs(res.d - d).max() <= Q / 2
    # the ideal plant reaches the D/A's command one tick later
    np.testing.assert_array_equal(res.dm[1:], res.dc[:-1])
    # switched off signal by signal, or as a whole: the plain loop's numbers
    plain = simulate_tracking(d, FS, plant=ideal)
    off = simulate_tracking(d, FS, plant=ideal, sensors=[Converter(type="converter", enabled=False)])
    np.testing.assert_array_equal(off.dm, plain.dm)
    only_cmd = simulate_tracking(d, FS, plant=ideal, sensors=[Converter(type="converter", desired=False,
                                                                        measured=False)])
    np.testing.assert_array_equal(only_cmd.d, d)
    np.testing.assert_array_equal(only_cmd.dc, [convert(v, 3.8, Q) for v in d])
    # saturation at +/- 3.8 on a command that exceeds it
    big = simulate_tracking(np.full(16, 5.0), FS, plant=PlantParams(model="ideal", damper={"enabled": False},
                                                                     stroke_limit=10.0),
                            sensors=[Converter(type="converter", quantum=None)])
    assert np.all(big.dc == 3.8) and np.all(big.d == 3.8)


def test_band_limited_noise_rms_over_a_long_run():
    n = 2 ** 18
    res = simulate_tracking(np.zeros(n), FS, plant=PLANT,
                            sensors=[BandLimitedNoise(type="band_limited_noise", seed=7)])
    rd, rf = np.sqrt(6.25e-14 * FS), np.sqrt(1.16e-3 * FS)
    assert rd == pytest.approx(1.6e-5, rel=1e-12) and rf == pytest.approx(2.18, rel=2e-3)
    # the plant stays at rest (d = 0, the `none` controller): d^m and the force are the noise
    assert np.sqrt(np.mean(res.dm ** 2)) == pytest.approx(rd, rel=0.02)
    assert np.sqrt(np.mean(res.force ** 2)) == pytest.approx(rf, rel=0.02)
    assert abs(np.corrcoef(res.dm, res.force)[0, 1]) < 0.01  # two independent streams
    # white at the loop rate: no correlation between neighbouring samples
    assert abs(np.corrcoef(res.dm[1:], res.dm[:-1])[0, 1]) < 0.01
    again = simulate_tracking(np.zeros(n), FS, plant=PLANT,
                              sensors=[BandLimitedNoise(type="band_limited_noise", seed=7)])
    np.testing.assert_array_equal(again.dm, res.dm)
    other = simulate_tracking(np.zeros(n), FS, plant=PLANT,
                              sensors=[BandLimitedNoise(type="band_limited_noise", seed=8)])
    assert not np.array_equal(other.dm, res.dm)


def test_benchmark_compositions_in_lanes_equal_their_single_loops(rng):
    """Each controller on perturbed benchmark plants, with the noise and the converters, as an
    ensemble (lanes) and run by run: bit for bit."""
    from rths.blocks.ensemble import run_lanes
    from rths.controllers import AemAcController, AtsController, ImController, KfAdcController, PeController
    from rths.vrths import prepare_vrths

    frame = benchmark_case(3)
    ag = _ag(2.0)
    nominal = {"numerator": [2.7e6], "denominator": [1.0, 275.0, 6.8e4, 2.7e6]}
    controllers = [NoneController(type="none"), ImController(type="im", nominal=nominal, spacing=4),
                   PeController(type="pe", delay_ms=24.66),
                   KfAdcController(type="kf_adc", theta0=[2.0, -1.5, 0.8, -0.3]),
                   AemAcController(type="aem_ac", nominal=nominal, spacing=4), AtsController(type="ats")]
    for ctrl in controllers:
        prepared = []
        for i in range(3):
            p = PlantParams(model="silva2020", silva2020={"k_e": float(1.19e6 + 5e4 * rng.standard_normal()),
                                                          "a3": float(3.3 + 1.3 * rng.standard_normal())},
                            capacity={"force_n": None})  # whole histories to compare
            sensors = [BandLimitedNoise(type="band_limited_noise", seed=i), Converter(type="converter")]
            prepared.append(prepare_vrths(frame, ag, FS, ctrl, p, 2, "zoh", 1.0, None, sensors,
                                          PartitionSpec(type="silva2020")))
        for pr, loop in zip(prepared, run_lanes(prepared)):
            alone, lane = pr.run(), pr.finish(loop)
            assert loop.lanes == 3, ctrl.type  # one lane call, not each run alone
            assert alone.status == lane.status == "ok", ctrl.type
            for name in ("d", "dc", "dm", "force", "xhat", "ns_floors"):
                np.testing.assert_array_equal(getattr(lane, name), getattr(alone, name), err_msg=f"{ctrl.type} {name}")


def test_the_vectorised_plant_lanes_equal_single_runs_with_saturation_and_mixed_substeps(rng):
    """Eighteen lanes, the force saturated: a full block with a lane that has its own
    ``silva2020.substeps`` (the scalar path), a full block whose lanes share theirs (the block's
    kernel alone, silva2020_block_step) with a lane that leaves the stroke, and a padded block
    with another lane of its own sub-steps: bit for bit."""
    from rths.blocks.ensemble import run_lanes
    from rths.simulate import prepare_tracking

    d = 0.012 * np.sin(2 * np.pi * 3.0 * np.arange(1500) / FS)  # beyond 8900 N / k_e: saturates
    prepared = []
    for i in range(18):
        sil = {"k_e": float(1.19e6 + 5e4 * rng.standard_normal()), "b1": float(425 + 3.3 * rng.standard_normal())}
        if i in (3, 17):  # in the first block and the last, one lane with its own sub-steps
            sil["substeps"] = 3
        plant = PlantParams(model="silva2020", silva2020=sil, stroke_limit=0.004 if i == 12 else 1.0,
                            capacity={"force_n": None})  # the saturation is what this tests
        prepared.append(prepare_tracking(d, FS, NoneController(type="none"), plant, 2))
    out = run_lanes(prepared)
    assert [loop.lanes for loop in out] == [8] * 16 + [2, 2]  # lane calls, not each run alone
    for i, (pr, loop) in enumerate(zip(prepared, out)):
        alone, lane = pr.run(), pr.finish(loop)
        assert alone.status == lane.status == ("diverged" if i == 12 else "ok")
        assert alone.n_ticks == lane.n_ticks and (i == 12) == (lane.n_ticks < len(d))
        assert i == 12 or np.max(np.abs(alone.force)) >= 8899.0  # saturated (the stopped lane before it)
        for name in ("dc", "dm", "force"):
            np.testing.assert_array_equal(getattr(lane, name), getattr(alone, name), err_msg=name)


def test_the_vectorised_rhs_equals_silva2020_rhs_bit_for_bit(rng):
    from rths.blocks.kernels.silva2020 import _rhs_scalars, silva2020_rhs

    for _ in range(200):
        p = silva2020_consts(Silva2020Params(k_e=float(rng.uniform(5e5, 2e6)), a3=float(rng.uniform(1, 5))))
        xv, xvd, F, x, v, u = rng.normal(size=6) * np.array([1e-3, 1.0, 1e4, 1e-2, 0.5, 1e-2])
        assert _rhs_scalars(xv, xvd, F, x, v, u, *p) == silva2020_rhs(xv, xvd, F, x, v, u, p)
