"""The adaptive time series compensator (Chae et al. 2013), both variants (``implementation``:
``chae2013``, the paper's, and ``openfresco``, OpenFresco's Simulink block): the compiled block
against a plain-Python twin of each, closed loop and open loop on given d and d^m; hand cases of
the openfresco variant (its trigger, its rate limit per tick, its non-finite fallback, its
window); what each identifies on a gain-and-delay plant; its filter and its settings."""


import naive
import numpy as np
import pytest
from helpers import TESTS, replay_loop
from pydantic import ValidationError
from scipy import signal as sps

from rths.blocks.builtin.ats import AtsBlock, butterworth_zoh
from rths.blocks.kernels.ats import gram3_skip, lu3_solve
from rths.blocks.protocol import Context
from rths.blocks.user import resolve_block
from rths.controllers import AtsController
from rths.plant import PlantParams
from rths.simulate import simulate_tracking


def gain_delay(gain, delay):
    return PlantParams(block=resolve_block({"block": "bench_blocks.py:GainDelayPlant", "gain": gain, "delay": delay},
                                           "plant", TESTS))


def chirp(fs, seconds, f0=0.2, f1=4.0, amp=0.005):
    t = np.arange(int(seconds * fs)) / fs
    ramp = np.minimum(t / 1.0, 1.0)
    return amp * ramp * np.sin(2 * np.pi * (f0 * t + 0.5 * (f1 - f0) / seconds * t * t))


def twin_loop(spec, fs, d, gain, delay, noise):
    ats = naive.NaiveAts(spec, fs)
    dc, x = [], []
    for k in range(len(d)):
        xk = gain * dc[k - delay] if k >= delay else 0.0
        x.append(xk)
        dc.append(ats.step(k, d, xk + noise[k]))
    return np.array(dc), np.array(ats.history)


@pytest.mark.parametrize("fs", [1024.0, 4096.0])
def test_block_equals_its_plain_python_twin(fs, rng):
    spec = AtsController(type="ats", window_s=0.5)
    d = chirp(fs, 6.0) + rng.normal(0, 1e-8, int(6.0 * fs))  # random inputs: d and the noise on d^m
    d = np.ascontiguousarray(d)
    gain, delay = 0.95, int(round(0.018 * fs))
    # measurement noise on d^m (the white-noise sensor), the twin adds the same draw
    from rths.plant import SensorNoise

    plant = gain_delay(gain, delay).model_copy(update={"sensor_noise": SensorNoise(displacement_rms_m=1e-5, seed=3)})
    res = simulate_tracking(d, fs, spec, plant)
    assert res.status == "ok"
    noise = SensorNoise(displacement_rms_m=1e-5, seed=3).draw(len(d))[0]
    dc, hist = twin_loop(spec, fs, d, gain, delay, noise)
    np.testing.assert_allclose(res.xhat, hist, rtol=1e-8, atol=1e-13)
    np.testing.assert_allclose(res.dc, dc, rtol=1e-8, atol=1e-9 * np.abs(dc).max())
    assert np.ptp(res.xhat[:, 1]) > 1e-4  # the coefficients did move (the comparison is not vacuous)


@pytest.mark.parametrize("fs, gain, delay_s", [(1024.0, 1.0, 0.0195), (1024.0, 1.15, 0.0195),
                                                (4096.0, 1.0, 0.0247), (4096.0, 0.9, 0.0247)])
def test_identifies_the_inverse_gain_and_the_delay(fs, gain, delay_s):
    delay = int(round(delay_s * fs))
    tau = delay / fs
    # slow enough that the second-order series fits x(t + tau) (a1 = sin(w tau) / w is 0.56-0.90 % short
    # of tau at 1.5 Hz; at 4 Hz it is 4 % short)
    d = chirp(fs, 30.0, f1=1.5)
    res = simulate_tracking(d, fs, AtsController(type="ats"), gain_delay(gain, delay))
    a0, a1, a2 = res.xhat[-1]
    assert a0 == pytest.approx(1.0 / gain, rel=0.02)
    assert a1 / a0 == pytest.approx(tau, rel=0.02)  # a1 = tau / gain: the delay when the gain is 1
    if gain == 1.0:
        assert a1 == pytest.approx(tau, rel=0.02)
    # and it compensates: the measured displacement follows d within a fraction of the uncompensated error
    none = simulate_tracking(d, fs, plant=gain_delay(gain, delay))
    tail = slice(len(d) // 2, None)
    assert np.std((res.d - res.dm)[tail]) < 0.05 * np.std((none.d - none.dm)[tail])


def test_filter_is_the_zoh_butterworth_of_the_setup_script():
    fs = 1024.0
    Ad, Bd, Cd = butterworth_zoh(6, 20.0, fs)
    b, a = sps.butter(6, 2 * np.pi * 20.0, analog=True)
    nd, dd, _ = sps.cont2discrete((b, a), 1 / fs, method="zoh")  # c2d(tf(b, a), dt)
    u = np.random.default_rng(5).standard_normal(4000)
    y_tf = sps.lfilter(np.ravel(nd), dd, u)
    z, y = np.zeros(6), np.zeros(len(u))
    for k, uk in enumerate(u):
        y[k] = Cd @ z
        z = Ad @ z + Bd * uk
    np.testing.assert_allclose(y, y_tf, rtol=0, atol=1e-8 * np.abs(y_tf).max())
    # unit DC gain, -3 dB at the cut-off
    assert Cd @ np.linalg.solve(np.eye(6) - Ad, Bd) == pytest.approx(1.0, rel=1e-12)
    _, h = sps.freqz(np.ravel(nd), dd, worN=[2 * np.pi * 20.0 / fs])
    assert abs(h[0]) == pytest.approx(2 ** -0.5, rel=1e-2)


def test_defaults_are_the_setup_script_scaled_to_the_loop_rate():
    from rths.blocks.builtin.ats import ats_setup
    from rths.blocks.protocol import Context

    spec = AtsController(type="ats")
    assert spec.initial == (1.0, 0.020, 0.0002)
    for fs, sn, nl in ((1024.0, 16, 1024), (4096.0, 64, 4096)):
        s = ats_setup(spec, Context(fs, 100))
        assert (s.sn, s.nl) == (sn, nl)
        np.testing.assert_allclose(s.max_step, np.array([2.0, 0.05, 0.001]) * 16 / 1024)
        np.testing.assert_array_equal(s.lo, [0.7, 0.0, 0.0])
        np.testing.assert_array_equal(s.hi, [1.3, 0.08, 0.0032])
    assert spec.threshold_m == pytest.approx(0.01 * 0.0254)
    with pytest.raises(ValidationError, match="a1_range"):
        AtsController(type="ats", a1_range=(0.1, 0.0))


def test_bounds_and_the_rate_limit_hold():
    fs = 1024.0
    d = chirp(fs, 10.0)
    # a plant with a gain of 0.5: a0 = 2 is out of range, so a0 ends at its bound 1.3, rate-limited
    res = simulate_tracking(d, fs, AtsController(type="ats"), gain_delay(0.5, 20))
    a = res.xhat
    assert a[-1, 0] == 1.3
    steps = np.abs(np.diff(a, axis=0))
    limit = np.array([2.0, 0.05, 0.001]) * 16 / fs
    assert np.all(steps <= limit + 1e-15)
    assert np.isclose(steps[:, 0].max(), limit[0])  # a0 did move at its maximum rate
    assert np.all((a >= [0.7, 0.0, 0.0]) & (a <= [1.3, 0.08, 0.0032]))
    # no update before the target exceeds the threshold
    first = int(np.argmax(np.abs(d) > 0.000254))
    np.testing.assert_array_equal(a[: first + 16], np.tile([1.0, 0.02, 0.0002], (first + 16, 1)))


# ---------------------------------------------------------------- open loop: a plant that replays d^m
# (bench_blocks.ReplayPlant: x_k = the given d^m, whatever the command)


def open_loop(spec, fs, d, dm):
    """The block's commands and its state after the run, in rths's composed (compiled) loop."""
    loop = replay_loop(AtsBlock, spec, fs, d, np.asarray(dm, dtype=float))
    return np.array(loop.dc), loop.states[1]


def open_loop_sequences(fs, seconds, seed=1):
    """d: band-limited noise (0.3-6 Hz, 3 mm RMS, ramped in over 0.5 s: a window of it is broadband,
    so the normal equations are well conditioned); d^m: d through a 30 Hz second-order lag, with a
    gain of 1.05 and a delay of 4 ms for the first half and 0.93 and 12 ms for the second, plus
    1 um of noise. Open loop, the fit carries the coefficients towards a0 / g, a1 + a0 tau ... at
    every update, so they travel to their bounds and back."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    t = np.arange(n) / fs
    b, a = sps.butter(2, [0.3, 6.0], btype="band", fs=fs)
    w = sps.lfilter(b, a, rng.standard_normal(n))
    d = 0.003 * w / w.std() * np.minimum(t / 0.5, 1.0)
    lag = sps.lfilter(*sps.butter(2, 30.0, fs=fs), d)
    half, D1, D2 = n // 2, int(0.004 * fs), int(0.012 * fs)
    dm = np.zeros(n)
    dm[D1:half] = 1.05 * lag[:half - D1]
    dm[half:] = 0.93 * lag[half - D2:n - D2]
    return d, dm + rng.normal(0.0, 1e-6, n)


# narrowed ranges and small rates, so that the open loop reaches the bounds and the rate limit
OPEN_LOOP_SPEC = {"chae2013": {"mrc": (0.5, 0.02, 0.0005)}, "openfresco": {"mrc": (1e-3, 2e-5, 5e-7)}}
OPEN_LOOP_RANGES = {"a0_range": (0.8, 1.2), "a1_range": (0.0, 0.04), "a2_range": (0.0, 0.0008)}


def relative_to_peak(a, b):
    """max |a - b| over each column, relative to the column's largest |b|."""
    a, b = np.asarray(a), np.asarray(b)
    return np.max(np.abs(a - b), axis=0) / np.max(np.abs(b), axis=0)


def one_step_updates(impl, s):
    """The update of each tick after the trigger recomputed from the block's own histories (its
    filtered signals, its coefficients of the tick before) by numpy: the window as arrays, G = X'X
    and b = X'Y solved by ``np.linalg.solve`` (openfresco) or the rows by ``np.linalg.lstsq``
    (chae2013), then the rate limit and the bounds. Returns (ticks, coefficients)."""
    xh, k0 = s.xhat_hist, int(s.trig[1])
    ticks, out = [], []
    if impl == "openfresco":
        candidates = range(k0, len(xh))
    else:
        candidates = range(k0 + s.sn, len(xh), s.sn)
    for k in candidates:
        if impl == "openfresco":
            rows = [j for j in range(k - s.nl, k, s.sn) if j >= 0]
            X = np.column_stack([s.xf[rows], s.xfd[rows], s.xfdd[rows]])
            fit = np.linalg.solve(X.T @ X, X.T @ s.uf[rows])
            prev = xh[k - 1]
            new = np.where(np.abs(fit - prev) > s.max_step, prev + np.sign(fit - prev) * s.max_step, fit)
        else:
            rows = list(range(max(0, k - s.nl + 1), k + 1))
            X = np.column_stack([s.xf[rows], s.xfd[rows], s.xfdd[rows]])
            fit = np.linalg.lstsq(X, s.uf[rows], rcond=None)[0]
            prev = xh[k - 1]
            new = prev + np.clip(fit - prev, -s.max_step, s.max_step)
        ticks.append(k)
        out.append(np.clip(new, s.lo, s.hi))
    return np.array(ticks), np.array(out)


@pytest.mark.parametrize("impl", ["chae2013", "openfresco"])
@pytest.mark.parametrize("fs, seconds", [(1024.0, 8.0), (4096.0, 4.0)])
def test_block_equals_its_twin_open_loop(impl, fs, seconds):
    """Free running, the twin (naive.NaiveAts, naive.NaiveAtsOpenFresco: its own filter
    realisation, numpy's least squares) gives the block's commands and coefficients to 1e-11 of
    their peaks (measured 1.5e-14 to 6.1e-12). Not to 1e-12: an update's round-off (the one-step
    comparison below: at most 9e-15) changes the commands, whose filtered values fill the windows
    of the next fits, so the two runs' differences are carried from update to update (250-16000
    of them here) in a recursion that, open loop, does not contract (a0 -> a0 / g). One update at
    a time, each recomputed from the block's own histories and its coefficients of the tick
    before, the twin's update equals the block's to 1e-12 (measured at most 9e-15)."""
    spec = AtsController(type="ats", implementation=impl, window_s=0.5, **OPEN_LOOP_SPEC[impl], **OPEN_LOOP_RANGES)
    d, dm = open_loop_sequences(fs, seconds)
    dc, s = open_loop(spec, fs, d, dm)
    twin = naive.NaiveAts(spec, fs) if impl == "chae2013" else naive.NaiveAtsOpenFresco(spec, fs)
    tdc = np.array([twin.step(k, d, dm[k]) for k in range(len(d))])
    txh = np.array(twin.history)
    assert relative_to_peak(dc, tdc) < 1e-11
    assert np.all(relative_to_peak(s.xhat_hist, txh) < 1e-11)
    ticks, upd = one_step_updates(impl, s)
    assert len(ticks) > 100
    assert np.all(relative_to_peak(s.xhat_hist[ticks], upd) < 1e-12)
    # not vacuous: every coefficient moved, one reached a bound, each was rate-limited at least once
    xh = s.xhat_hist
    assert np.all(np.ptp(xh, axis=0) > 0.2 * (s.hi - s.lo))
    at_bound = (xh == s.lo) | (xh == s.hi)
    assert at_bound.any()
    assert np.all(np.mean(~at_bound[ticks], axis=0) > 0.05)  # and was inside its range for a while
    steps = np.abs(np.diff(xh, axis=0))
    assert np.all(np.isclose(steps, s.max_step, rtol=1e-9, atol=0).any(axis=0))


def filtered(spec, fs, x):
    """x through the twin's realisation of the low-pass filter (y_k from x up to k-1)."""
    tw = naive.NaiveAtsOpenFresco(spec, fs)
    z, y = np.zeros(len(tw.Bd)), np.zeros(len(x))
    for k, xk in enumerate(x):
        y[k] = tw.Cd @ z
        z = tw.Ad @ z + tw.Bd * xk
    return y


def test_openfresco_triggers_on_the_filtered_measured_displacement():
    fs = 1024.0
    t = np.arange(int(3.0 * fs)) / fs
    d = 0.002 * np.sin(2 * np.pi * 1.0 * t)  # above the threshold (0.254 mm) from about 20 ms on
    thr = AtsController(type="ats").threshold_m
    dm = 0.4 * thr * np.sin(2 * np.pi * 1.0 * t - 0.1) + np.random.default_rng(2).normal(0, 1e-7, len(t))
    initial = np.array(AtsController(type="ats").initial)
    # the measured displacement stays below the threshold: openfresco never triggers, chae2013 does (on d)
    _, of = open_loop(AtsController(type="ats", implementation="openfresco"), fs, d, dm)
    assert of.trig[0] == 0
    np.testing.assert_array_equal(of.xhat_hist, np.tile(initial, (len(t), 1)))
    _, ch = open_loop(AtsController(type="ats"), fs, d, dm)
    assert ch.trig[0] == 1 and ch.trig[1] == np.argmax(np.abs(d) > thr)
    assert np.any(ch.xhat_hist[-1] != initial)
    # from 2 s on d^m grows above it: openfresco triggers at the first tick whose FILTERED d^m exceeds it
    dm2 = dm * np.where(t < 2.0, 1.0, 4.0)
    spec = AtsController(type="ats", implementation="openfresco")
    _, of = open_loop(spec, fs, d, dm2)
    xf = filtered(spec, fs, dm2)
    k_on = int(np.argmax(np.abs(xf) > thr))
    assert k_on > np.argmax(np.abs(dm2) > thr)  # later than the raw d^m (the filter's lag)
    assert of.trig[0] == 1 and of.trig[1] == k_on
    np.testing.assert_array_equal(of.xhat_hist[:k_on], np.tile(initial, (k_on, 1)))
    assert np.all(of.xhat_hist[k_on] != initial)  # it updates on the trigger's tick


def test_openfresco_rate_limit_is_per_tick():
    fs = 1024.0
    d = chirp(fs, 6.0, f1=1.5)
    mrc = (1e-4, 2e-6, 1e-8)
    plant = gain_delay(0.8, 20)  # a0 heads for 1.25 from 1: 2500 ticks at 1e-4 a tick
    of = simulate_tracking(d, fs, AtsController(type="ats", implementation="openfresco", mrc=mrc), plant)
    steps = np.abs(np.diff(of.xhat, axis=0))
    assert np.all(steps <= np.array(mrc) * (1 + 1e-9))
    k_on = int(np.argmax(np.any(of.xhat != of.xhat[0], axis=1)))
    # a0 moves by mrc_0 at every tick (it is nowhere near its fit yet), not mrc_0 SN / f_s per SN ticks
    np.testing.assert_allclose(steps[k_on - 1:k_on - 1 + 2000, 0], mrc[0], rtol=1e-9)
    np.testing.assert_allclose(of.xhat[k_on - 1 + 2000, 0] - 1.0, 2000 * mrc[0], rtol=1e-9)
    # the paper's variant reads the same numbers as rates per second: mrc_0 SN / f_s per update
    ch = simulate_tracking(d, fs, AtsController(type="ats", mrc=mrc), plant)
    ch_steps = np.abs(np.diff(ch.xhat[:, 0]))
    assert np.isclose(ch_steps.max(), mrc[0] * 16 / fs, rtol=1e-9)
    assert np.count_nonzero(ch_steps) <= len(d) // 16 + 1


def test_openfresco_non_finite_fit_falls_back_to_the_initial_coefficients():
    fs = 1024.0
    d, dm = open_loop_sequences(fs, 4.0)
    k_big = int(3.0 * fs)
    dm[k_big:] = 1e200  # its square overflows: G = X'X holds inf, G \ b NaN
    spec = AtsController(type="ats", implementation="openfresco", window_s=0.5, a1_range=(0.0, 0.04))
    initial = np.array(spec.initial)
    dc, s = open_loop(spec, fs, d, dm)
    xh = s.xhat_hist
    assert np.all(xh[k_big] != initial)  # the fit had moved them
    k_fb = int(np.argmax(np.all(xh == initial, axis=1) & (np.arange(len(d)) > k_big)))
    assert k_big < k_fb <= k_big + s.sn + 2  # once a huge row is in the window (every SN-th row)
    np.testing.assert_array_equal(xh[k_fb:], np.tile(initial, (len(d) - k_fb, 1)))  # the defaults' mrc: one tick
    assert np.all(np.isfinite(dc))
    twin = naive.NaiveAtsOpenFresco(spec, fs)
    tdc = np.array([twin.step(k, d, dm[k]) for k in range(len(d))])
    assert twin.fallbacks > 0
    assert relative_to_peak(dc, tdc) < 1e-11
    np.testing.assert_array_equal(np.array(twin.history)[k_fb:], xh[k_fb:])


def test_lu3_solve_is_lu_with_partial_pivoting():
    rng = np.random.default_rng(4)
    for _ in range(20):
        G = rng.standard_normal((3, 3))
        b = rng.standard_normal(3)
        m, out = np.column_stack([G, b]), np.zeros(3)
        assert lu3_solve(m, out) == 1
        np.testing.assert_allclose(out, np.linalg.solve(G, b), rtol=1e-12, atol=0)
    m, out = np.array([[0.0, 2.0, 0.0, 4.0], [3.0, 0.0, 0.0, 3.0], [0.0, 0.0, 5.0, 10.0]]), np.zeros(3)
    assert lu3_solve(m, out) == 1  # a zero first pivot: the rows are swapped
    np.testing.assert_array_equal(out, [1.0, 2.0, 2.0])
    for bad in (np.zeros((3, 4)), np.full((3, 4), np.inf), np.array([[1.0, 2, 3, 1], [2, 4, 6, 2], [1, 0, 1, 0]])):
        out = np.zeros(3)
        assert lu3_solve(bad.copy(), out) == 0  # singular or not finite: the block falls back


@pytest.mark.parametrize("k, rows", [(15, [5, 8, 11, 14]), (7, [0, 3, 6]), (2, [1]), (10, [0, 3, 6, 9])])
def test_openfresco_window_rows(k, rows):
    """Rows k-Nl, k-Nl+SN, ... (i SN < Nl) of the Nl = 10 before k, SN = 3, the current row excluded,
    rows before the start zeros: an indicator column picks them out, one at a time."""
    n, nl, sn = 20, 10, 3
    y = np.random.default_rng(1).standard_normal(n)
    picked = []
    for j in range(n):
        x0 = np.zeros(n)
        x0[j] = 1.0
        m = np.zeros((3, 4))
        gram3_skip(x0, np.zeros(n), np.zeros(n), y, k, nl, sn, m)
        assert m[0, 0] in (0.0, 1.0) and m[0, 3] == m[0, 0] * y[j]
        if m[0, 0] == 1.0:
            picked.append(j)
    assert picked == rows


@pytest.mark.parametrize("fs, gain, delay_s", [(1024.0, 1.0, 0.0195), (1024.0, 1.15, 0.0195),
                                                (4096.0, 1.0, 0.0247), (4096.0, 0.9, 0.0247)])
def test_openfresco_identifies_the_inverse_gain_and_the_delay(fs, gain, delay_s):
    """On x = g d^c(t - tau) the openfresco variant finds a0 = 1/g within 0.1 % and a1 / a0 =
    sin(w tau) / w at the chirp's last frequency (1.5 Hz: 0.57-0.90 % short of tau) within 0.3 %
    (measured: a0 0.007-0.015 % low, a1 / a0 within 0.06 % of sin(w tau) / w); it compensates to
    1 % of the uncompensated error (measured 0.01-0.03 %)."""
    delay = int(round(delay_s * fs))
    tau = delay / fs
    d = chirp(fs, 30.0, f1=1.5)
    res = simulate_tracking(d, fs, AtsController(type="ats", implementation="openfresco"), gain_delay(gain, delay))
    assert res.status == "ok"
    a0, a1, a2 = res.xhat[-1]
    w = 2 * np.pi * 1.5
    assert a0 == pytest.approx(1.0 / gain, rel=1e-3)
    assert a1 / a0 == pytest.approx(np.sin(w * tau) / w, rel=3e-3)
    assert a1 / a0 == pytest.approx(tau, rel=0.02)
    none = simulate_tracking(d, fs, plant=gain_delay(gain, delay))
    tail = slice(len(d) // 2, None)
    assert np.std((res.d - res.dm)[tail]) < 0.01 * np.std((none.d - none.dm)[tail])


def test_openfresco_settings():
    from rths.blocks.builtin.ats import IMPL_CHAE2013, IMPL_OPENFRESCO, ats_setup

    assert AtsController(type="ats").implementation == "chae2013"
    spec = AtsController(type="ats", implementation="openfresco")
    for fs, sn, nl in ((1024.0, 16, 1024), (4096.0, 64, 4096)):
        s = ats_setup(spec, Context(fs, 100))
        assert (s.impl, s.sn, s.nl) == (IMPL_OPENFRESCO, sn, nl)
        np.testing.assert_array_equal(s.max_step, [2.0, 0.05, 0.001])  # per tick, as given
        np.testing.assert_array_equal(s.A0, [1.0, 0.020, 0.0002])
        assert ats_setup(AtsController(type="ats"), Context(fs, 100)).impl == IMPL_CHAE2013
    with pytest.raises(ValidationError, match="implementation"):
        AtsController(type="ats", implementation="matlab")


def test_both_variants_in_one_ensemble_chunk_equal_their_single_runs():
    from rths.blocks.ensemble import run_lanes
    from rths.simulate import prepare_tracking

    fs = 1024.0
    d = chirp(fs, 2.0)
    specs = [AtsController(type="ats", implementation="openfresco"), AtsController(type="ats"),
             AtsController(type="ats", implementation="openfresco", mrc=(1e-3, 1e-5, 1e-7))]
    prepared = [prepare_tracking(d, fs, spec, PlantParams(), 2) for spec in specs]
    for pr, loop in zip(prepared, run_lanes(prepared)):
        assert loop.lanes == 3  # one chunk: the variant is a number of the state, not a composition
        lane, alone = pr.finish(loop), pr.run()
        for name in ("dc", "dm", "xhat"):
            np.testing.assert_array_equal(getattr(lane, name), getattr(alone, name))
