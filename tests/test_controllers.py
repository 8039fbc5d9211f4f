"""Whole closed loop: rths.simulate.simulate_tracking against tests/naive.naive_tracking.

Both follow spec 0 timing and spec 3.3 "Per tick" with the same plant, integrator and
controller equations, so they must agree to round-off: dm, dc, xhat (and the command parts
dff, da, dfb, and the damper force) to 1e-9 relative to each signal's peak.
"""

import inspect

import numpy as np
import pytest
from naive import naive_tracking
from pydantic import TypeAdapter

from rths.controllers import ControllerSpec
from rths.plant import PlantParams
from rths.signals import ChirpSignal, SineSignal
from rths.simulate import simulate_tracking

FS = 1024.0
# simulate_tracking's default sub-step count (the product's path); the equations do not depend on it
N_SUB = inspect.signature(simulate_tracking).parameters["substeps"].default
RTOL = 1e-9
SPEC = TypeAdapter(ControllerSpec)

SIGNALS = {
    # abrupt start: the derivative kick of spec 3.1 is part of what is compared
    "sine": SineSignal(type="sine", frequency_hz=2.0, amplitude_m=5e-3, duration_s=1.5),
    "chirp": ChirpSignal(type="chirp", f0_hz=0.5, f1_hz=8.0, amplitude_m=5e-3, duration_s=1.5, ramp_s=0.1),
}

CONTROLLERS = {
    "none": {"type": "none"},
    **{f"im{o}": {"type": "im", "nominal": {"paper_table4": o}} for o in (1, 2, 3, 4)},
    "im2-L5": {"type": "im", "spacing": 5},
    **{f"aem-q{q}-{reg}": {"type": "aem_ac", "q": q, "regressor": reg}
       for q in (2, 3, 4, 5) for reg in ("ahead", "causal")},
    "aem-q4-x0-P0diag-R": {"type": "aem_ac", "x0": [0.01, -0.02, 0.0, 0.01], "P0": [1.0, 2.0, 0.5, 1.0], "R": 1e-5},
    "proposed-dt": {"type": "proposed"},
    "proposed-qf-eq24": {"type": "proposed", "x0": "paper_eq24", "qf_x0": 14.0, "qf_P0": 0.7, "qf_R": 25.0},
    "proposed-raw-exp": {"type": "proposed", "integral": "raw", "kp": 1.0, "ki": 0.1, "spacing": 5},
    "proposed-dt-causal-L5-im3": {"type": "proposed", "regressor": "causal", "spacing": 5,
                                  "nominal": {"paper_table4": 3}},
    "proposed-explicit-nominal": {"type": "proposed", "nominal": {"numerator": [9792.0],
                                                                 "denominator": [1.0, 202.1, 9793.0]}},
}

CASES = [(sig, name) for sig in SIGNALS for name in CONTROLLERS]


def _close(got, ref, what):
    scale = np.max(np.abs(ref)) if ref.size else 0.0
    if scale == 0.0:
        assert np.all(got == 0.0), what
        return
    err = np.max(np.abs(got - ref)) / scale
    assert err < RTOL, f"{what}: max relative difference {err:.3e}"


@pytest.mark.parametrize("signal, name", CASES, ids=[f"{s}-{n}" for s, n in CASES])
def test_kernel_loop_matches_naive_loop(signal, name):
    d = SIGNALS[signal].generate(FS)
    spec = SPEC.validate_python(CONTROLLERS[name])
    res = simulate_tracking(d, FS, spec, substeps=N_SUB)
    ref = naive_tracking(d, FS, N_SUB, PlantParams(), spec)
    assert res.status == "ok" and ref["status"] == "ok"
    assert res.n_ticks == len(d) == ref["n"]
    for key in ("dm", "dc", "force", "xhat"):
        _close(getattr(res, key), ref[key], key)
    if spec.type != "none":
        for key in ("dff", "da", "dfb"):
            _close(getattr(res, key), ref[key], key)
    # the comparison is not vacuous: the controller actually did something of its kind
    if spec.type == "none":
        np.testing.assert_array_equal(res.dc, d)
    else:
        assert np.max(np.abs(res.dc - d)) > 1e-4
    if spec.type in ("aem_ac", "proposed"):
        assert res.xhat.shape == (len(d), spec.q)
        assert np.max(np.abs(res.xhat)) > 1e-4
        assert np.max(np.abs(res.da)) > 1e-7
    else:
        assert res.xhat.shape == (len(d), 0)
    if spec.type == "proposed":
        assert np.max(np.abs(res.dfb)) > 1e-6
    else:
        assert np.all(res.dfb == 0.0)


def test_controller_ranking_on_a_short_sine():
    """Spec 6 ordering on 3 s of the 2 Hz sine after a 1 s transient: none >> IM > AEM-AC > proposed (J2)."""
    from rths.indicators import IndicatorSettings, Window, tracking_indicators

    d = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=5e-3, duration_s=3.0).generate(FS)
    st = IndicatorSettings(window=Window(start_s=1.0))
    j2 = {}
    for name in ("none", "im2", "aem-q4-ahead", "proposed-dt"):
        res = simulate_tracking(d, FS, SPEC.validate_python(CONTROLLERS[name]))
        j2[name] = tracking_indicators(res.d, res.dm, FS, st)["j2_nrms_pct"]
    assert j2["none"] > 10 * j2["im2"]
    assert j2["im2"] > j2["aem-q4-ahead"] > j2["proposed-dt"]


def test_raw_integral_diverges_into_status_not_exception():
    """Proposed, raw-sum integral, K_I = 1, K_p = 2 on a 2 Hz sine is unstable (spec 3.4).

    The run ends with status 'diverged', a finite fail_time_s inside the record, and every
    history truncated to the ticks completed; the naive loop diverges at the same tick with the
    same histories up to there.
    """
    d = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=5e-3, duration_s=3.0).generate(FS)
    spec = SPEC.validate_python({"type": "proposed", "integral": "raw", "kp": 2.0, "ki": 1.0})
    res = simulate_tracking(d, FS, spec, substeps=4)
    assert res.status == "diverged"
    assert res.reason
    assert np.isfinite(res.fail_time_s) and 0.0 < res.fail_time_s < len(d) / FS
    n = res.n_ticks
    assert n == round(res.fail_time_s * FS) < len(d)
    for key in ("d", "dc", "dm", "force", "dff", "da", "dfb"):
        assert len(getattr(res, key)) == n, key
    assert res.xhat.shape == (n, 4)
    assert np.all(np.isfinite(res.dm))
    assert np.max(np.abs(res.dm)) > 10 * 5e-3  # it really ran away before stopping
    ref = naive_tracking(d, FS, 4, PlantParams(), spec)
    assert ref["status"] == "diverged" and ref["n"] == n
    for key in ("dm", "dc", "xhat"):
        _close(getattr(res, key), ref[key], key)
    # the same gains with the dt integral (the default interpretation) stay stable
    ok = simulate_tracking(d, FS, SPEC.validate_python({"type": "proposed"}), substeps=4)
    assert ok.status == "ok" and np.isnan(ok.fail_time_s) and ok.n_ticks == len(d)


def test_sensor_noise_is_added_to_the_measurements_and_seeded():
    from rths.controllers import NoneController, ProposedController
    from rths.plant import SensorNoise

    d = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=5e-3, duration_s=1.0).generate(FS)
    noise = SensorNoise(displacement_rms_m=2.5e-7, force_rms_n=5.0, seed=3)
    ideal = PlantParams(model="ideal", damper={"enabled": False}, sensor_noise=noise)
    res = simulate_tracking(d, FS, NoneController(type="none"), ideal)
    nd, nf = noise.draw(len(d))
    # the ideal actuator reaches d_{k-1} at t_k: the sensor adds the drawn noise to it
    np.testing.assert_array_equal(res.dm[1:], d[:-1] + nd[1:])
    np.testing.assert_array_equal(res.force, 0.0 + nf)
    spec = ProposedController(type="proposed")
    a = simulate_tracking(d, FS, spec, PlantParams(sensor_noise=noise))
    b = simulate_tracking(d, FS, spec, PlantParams(sensor_noise=noise))
    c = simulate_tracking(d, FS, spec, PlantParams(sensor_noise=noise.model_copy(update={"seed": 4})))
    quiet = simulate_tracking(d, FS, spec, PlantParams())
    zero = simulate_tracking(d, FS, spec, PlantParams(sensor_noise=SensorNoise(seed=9)))
    np.testing.assert_array_equal(a.dm, b.dm)
    assert not np.array_equal(a.dm, c.dm) and not np.array_equal(a.dm, quiet.dm)
    np.testing.assert_array_equal(quiet.dm, zero.dm)  # zero RMS is exactly the noise-free loop
    # the controller acts on the noisy measurement: its commands differ too
    assert np.abs(a.dc - quiet.dc).max() > 0
