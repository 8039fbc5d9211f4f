"""Plant kernel (rths.blocks.kernels.plant) against independent references (model-spec 1-2).

* the RHS against the naive twin (tests/naive.py) at random states;
* ``plant_advance`` (RK4, sub-stepped) against scipy's DOP853 on the naive RHS;
* the linearised unloaded plant through ``simulate_tracking`` against its exact ZOH
  discretisation (spec 0 timing: d^m_k = x(t_k) sees commands up to d^c_{k-1});
* the spec 1.2 numbers, the uncompensated delay of spec 5.3, the spool stop and the
  Bouc-Wen saturation of spec 2.1.
"""

import math

import numpy as np
import pytest
from naive import NaivePlant, bouc_wen, plant_rhs, rk4_tick
from scipy import signal as sps
from scipy.integrate import solve_ivp

from rths.blocks.kernels.plant import bouc_wen_rate, damper_force, plant_advance, plant_derivs
from rths.indicators import tracking_indicators
from rths.plant import (
    ActuatorParams,
    DamperParams,
    PlantConsts,
    PlantParams,
    linearised_state_space,
    linearised_unloaded_massless_tf,
    plant_consts,
)
from rths.signals import ChirpSignal, SineSignal
from rths.simulate import simulate_tracking

FS = 1024.0
N_SUB = 16  # simulate_tracking's default
# typical magnitude of each state (q_p, x_v, p_L, x, v, E_v), for scaled comparisons
STATE_SCALE = np.array([1e-5, 1e-3, 1e6, 1e-2, 0.1, 1.0])


def random_state(rng):
    """A state within physical ranges (spool well inside its stroke)."""
    return np.array([
        rng.uniform(-2e-5, 2e-5),  # q_p [m^3/s]
        rng.uniform(-1e-3, 1e-3),  # x_v [m]
        rng.uniform(-5e6, 5e6),  # p_L [Pa]
        rng.uniform(-1e-2, 1e-2),  # x [m]
        rng.uniform(-0.3, 0.3),  # v [m/s]
        rng.uniform(-3.0, 3.0),  # E_v [-]
    ])


# ----------------------------------------------------------------------------------------------
# right-hand side
# ----------------------------------------------------------------------------------------------

PLANT_VARIANTS = {
    "default": PlantParams(),
    "GD, c_p, i=2 A, n=1.5": PlantParams(
        actuator=ActuatorParams(GD=0.05, c_p=300.0, m=50.0),
        damper=DamperParams(i=2.0, n=1.5, beta=150.0, gamma=250.0),
    ),
    "no damper": PlantParams(damper=DamperParams(enabled=False)),
}


@pytest.mark.parametrize("name", list(PLANT_VARIANTS))
def test_plant_derivs_match_naive_rhs(name, rng):
    """Kernel RHS == naive A1-A7 to round-off, incl. spool at its stops, p_L > p_s, x_v = 0."""
    pp = PLANT_VARIANTS[name]
    P, pl = plant_consts(pp), NaivePlant(pp)
    xvmax = pp.actuator.x_vmax
    states = [random_state(rng) for _ in range(40)]
    special = [
        [1e-5, xvmax, 1e6, 0.0, 0.1, 1.0],  # at + stop, pushing outward -> dx_v = 0
        [-1e-5, xvmax, 1e6, 0.0, 0.1, 1.0],  # at + stop, pulling back
        [-1e-5, -xvmax, -1e6, 0.0, -0.1, -1.0],  # at - stop, pushing outward
        [1e-5, 0.0, 2e6, 1e-3, 0.0, 0.0],  # x_v = 0, v = 0, E = 0
        [1e-5, 1e-3, 2.5e7, 1e-3, 0.2, 3.5],  # p_L > p_s with x_v > 0: no flow
        [1e-5, -1e-3, -2.5e7, 1e-3, -0.2, -3.5],
    ]
    for s in states + [np.array(v) for v in special]:
        xc = rng.uniform(-1e-2, 1e-2)
        got = np.array(plant_derivs(*s, xc, P))
        ref = np.array(plant_rhs(list(s), xc, pl))
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-300)
    # the stop really is active in the first special state and inactive in the second
    assert plant_derivs(*special[0], 0.0, P)[1] == 0.0
    assert plant_derivs(*special[1], 0.0, P)[1] < 0.0
    assert plant_derivs(*special[2], 0.0, P)[1] == 0.0


def test_damper_force_and_bouc_wen_rate_by_hand():
    """f = zeta E + lambda v and the Bouc-Wen rate at hand-computed points (i = 0 A, i_max = 10 A)."""
    P = plant_consts(PlantParams())
    zeta = 4250.0 - 27.78 * 12.0**2  # = 249.68 N
    assert P.zeta == pytest.approx(zeta, rel=1e-14)
    assert P.lam == 1400.0
    assert damper_force(0.1, 2.0, P) == pytest.approx(2 * zeta + 140.0, rel=1e-14)
    # v = 0.1, E = 2: 5000*0.1 - 200*0.1*4 - 200*0.1*2*2 = 500 - 80 - 80 = 340
    assert bouc_wen_rate(0.1, 2.0, P) == pytest.approx(340.0, rel=1e-14)
    # v = -0.1, E = 2 (unloading): -500 + 80 - 80 = -500 = C v
    assert bouc_wen_rate(-0.1, 2.0, P) == pytest.approx(-500.0, rel=1e-14)
    # saturation: C - (beta + gamma) E^2 = 0 at E = sqrt(12.5)
    assert abs(bouc_wen_rate(0.2, math.sqrt(12.5), P)) < 1e-12
    # disabled damper: no force at all
    P0 = plant_consts(PlantParams(damper=DamperParams(enabled=False)))
    assert damper_force(0.3, 3.0, P0) == 0.0


# ----------------------------------------------------------------------------------------------
# (a) RK4 ticks against an adaptive high-order integrator
# ----------------------------------------------------------------------------------------------


def _advance_ticks(s0, xc, n_ticks, n_sub, P):
    s = np.array(s0, float)
    traj = [s.copy()]
    for _ in range(n_ticks):
        plant_advance(s, xc, n_sub, 1.0 / (FS * n_sub), P)
        traj.append(s.copy())
    return np.array(traj)


def test_plant_advance_matches_dop853(rng):
    """0.2 s (205 ticks) with a held command from random states, every tick compared.

    Tolerance, relative to each state's peak over the run: 1e-6 for x and x_v, 2e-5 for q_p,
    p_L and v, 1e-4 for E_v at 16 sub-steps. The limit is the RK4 truncation at the kinks of
    |v| and sgn(x_v) (observed order ~2: 64 sub-steps are >= 8x closer, checked below).
    """
    pp = PlantParams()
    P, pl = plant_consts(pp), NaivePlant(pp)
    n_ticks = int(0.2 * FS)
    t_eval = np.arange(n_ticks + 1) / FS
    tol = np.array([2e-5, 1e-6, 2e-5, 1e-6, 2e-5, 1e-4])
    for _ in range(5):
        s0 = random_state(rng)
        xc = rng.uniform(-1e-2, 1e-2)
        sol = solve_ivp(lambda t, y, xc=xc: plant_rhs(y, xc, pl), (0.0, t_eval[-1]), s0, method="DOP853",
                        rtol=1e-10, atol=1e-14 * STATE_SCALE, t_eval=t_eval)
        assert sol.success
        ref = sol.y.T
        peak = np.max(np.abs(ref), axis=0)
        assert np.max(np.abs(ref[:, 1])) < pp.actuator.x_vmax  # the stop is not involved here
        err16 = np.max(np.abs(_advance_ticks(s0, xc, n_ticks, N_SUB, P) - ref), axis=0) / peak
        assert np.all(err16 < tol), err16
        err64 = np.max(np.abs(_advance_ticks(s0, xc, n_ticks, 4 * N_SUB, P) - ref), axis=0) / peak
        assert np.max(err64) < np.max(err16) / 8, (err16, err64)


def test_one_tick_matches_dop853_with_fourth_order(rng):
    """Single ticks from random states: error < 5e-6 of the state scale at 16 sub-steps and
    fourth-order convergence (32 sub-steps >= 10x closer; RK4 gives 16x) where the tick stays
    clear of the kinks (no sign change of v, x_v or E_v inside the tick).
    """
    pp = PlantParams()
    P, pl = plant_consts(pp), NaivePlant(pp)
    smooth = 0
    for _ in range(60):
        s0 = random_state(rng)
        xc = rng.uniform(-1e-2, 1e-2)
        sol = solve_ivp(lambda t, y, xc=xc: plant_rhs(y, xc, pl), (0.0, 1.0 / FS), s0, method="DOP853",
                        rtol=1e-13, atol=1e-17 * STATE_SCALE, dense_output=True)
        path = sol.sol(np.linspace(0.0, 1.0 / FS, 400))
        errs = []
        for n_sub in (N_SUB, 2 * N_SUB):
            s = s0.copy()
            plant_advance(s, xc, n_sub, 1.0 / (FS * n_sub), P)
            errs.append(np.max(np.abs(s - sol.y[:, -1]) / STATE_SCALE))
        assert errs[0] < 1e-4  # even across a kink
        if any(np.any(np.diff(np.sign(path[i])) != 0) for i in (1, 4, 5)):
            continue
        smooth += 1
        assert errs[0] < 5e-6
        assert errs[0] / errs[1] > 10.0, errs
    assert smooth >= 10


# ----------------------------------------------------------------------------------------------
# (b) linearised unloaded plant, exact ZOH discretisation
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("amplitude, tol", [(1e-4, 2e-4), (1e-5, 2e-5)])
def test_small_signal_matches_zoh_discretised_linearisation(amplitude, tol):
    """Damper off, small chirp: simulate_tracking(none) == dlsim(c2d(linearised, zoh)).

    Timing (spec 0): d^m_k = x(t_k) is read before d^c_k is applied, so it depends on
    d^c_0..d^c_{k-1}: exactly y_k = C z_k with z_{k+1} = A_d z_k + B_d d^c_k (no D term).
    The residual is the orifice nonlinearity sqrt(1 - p_L/p_s), proportional to amplitude
    (hence tol proportional to it); shifting the timing by one tick is a ~5 % misfit.
    """
    pp = PlantParams(damper=DamperParams(enabled=False))
    d = ChirpSignal(type="chirp", f0_hz=0.5, f1_hz=20.0, amplitude_m=amplitude, duration_s=1.0).generate(FS)
    res = simulate_tracking(d, FS, plant=pp)
    assert res.status == "ok"
    A, B, C, D = (np.array(m, float) for m in linearised_state_space(pp))
    Ad, Bd, Cd, Dd, _ = sps.cont2discrete((A, B, C, D), 1.0 / FS, method="zoh")
    _, y, _ = sps.dlsim((Ad, Bd, Cd, Dd, 1.0 / FS), d)
    y = np.ravel(y)
    peak = np.max(np.abs(y))
    assert peak > 0.5 * amplitude
    assert np.max(np.abs(res.dm - y)) / peak < tol
    # the timing is really being tested: one tick earlier or later is far off
    assert np.max(np.abs(res.dm[1:] - y[:-1])) / peak > 100 * tol
    assert np.max(np.abs(res.dm[:-1] - y[1:])) / peak > 100 * tol


def test_linearised_state_space_matches_block_diagram():
    """ss2tf(linearised_state_space) == the block-diagram TF of spec 1.2, damper viscous term on.

    x_v/u_sv = K_vp / (A_v tau s^2 + A_v s + K_vp K3); Q_L = (K_v/x_vmax) x_v;
    x/Q_L = A / (s [A^2 + (K_a s + C_l)(m s + c)]), c = c_p + lambda; u_sv = GP CF (x_c - x).
    """
    pp = PlantParams(actuator=ActuatorParams(c_p=100.0))
    a = pp.actuator
    c = a.c_p + pp.damper.lambda_a + pp.damper.lambda_b * pp.damper.i
    valve = (np.array([a.K_vp]), np.array([a.A_v * a.tau_vp, a.A_v, a.K_vp * a.K3]))
    kq = a.K_v / a.x_vmax
    ram_den = np.polyadd(np.polymul([1.0, 0.0], np.polymul([a.K_a, a.C_l], [a.m, c])), [a.A**2, 0.0])
    num_ol = a.GP * a.CF * kq * a.A * valve[0]
    den_ol = np.polymul(valve[1], ram_den)
    num_cl, den_cl = num_ol, np.polyadd(den_ol, num_ol)
    A, B, C, D = (np.array(m, float) for m in linearised_state_space(pp))
    num_ss, den_ss = sps.ss2tf(A, B, C, D)
    w = 2 * np.pi * np.array([0.1, 1.0, 5.0, 20.0, 100.0, 168.0, 500.0])
    _, h_ref = sps.freqs(num_cl, den_cl, worN=w)
    _, h_ss = sps.freqs(np.ravel(num_ss), den_ss, worN=w)
    np.testing.assert_allclose(h_ss, h_ref, rtol=1e-9)


# ----------------------------------------------------------------------------------------------
# (c) spec 1.2 numbers
# ----------------------------------------------------------------------------------------------


def test_massless_tf_numbers():
    a = ActuatorParams()
    num, den = linearised_unloaded_massless_tf(a)
    assert len(num) == 1 and len(den) == 4 and den[0] == 1.0
    assert num[0] == pytest.approx(6.490e6, rel=5e-4)
    assert den[1] == pytest.approx(714.3, rel=5e-4)
    assert den[2] == pytest.approx(1.380e5, rel=5e-4)
    assert den[3] == pytest.approx(6.490e6, rel=5e-4)
    assert den[3] == num[0]  # unity DC gain
    # derived checks of spec 1.2, from Table 1 directly
    K = a.GP * a.CF * a.K_v / (a.K3 * a.x_vmax * a.A)
    w_sv = a.K3 * a.K_vp / a.A_v
    assert K == pytest.approx(47.04, abs=0.005)
    assert w_sv == pytest.approx(193.2, abs=0.05)
    assert a.A**2 / a.K_a == pytest.approx(8.92e7, rel=5e-4)
    assert math.sqrt(a.A**2 / a.K_a / a.m) / (2 * math.pi) == pytest.approx(168, abs=0.5)
    assert a.K_a / a.C_l == pytest.approx(0.058, abs=5e-4)
    # and the polynomial is the one written with K, w_sv, tau
    tau = a.tau_vp
    np.testing.assert_allclose(den, [1.0, 1 / tau, w_sv / tau, K * w_sv / tau], rtol=1e-14)


def test_massless_tf_is_the_limit_of_the_state_space():
    """With m, K_a, C_l tiny, linearised_state_space tends to the massless TF (low frequencies)."""
    pp = PlantParams(actuator=ActuatorParams(m=1e-6, K_a=1e-19, C_l=1e-17), damper=DamperParams(enabled=False))
    num, den = linearised_unloaded_massless_tf(pp.actuator)
    A, B, C, D = (np.array(m, float) for m in linearised_state_space(pp))
    num_ss, den_ss = sps.ss2tf(A, B, C, D)
    w = 2 * np.pi * np.array([0.5, 2.0, 10.0, 50.0])
    _, h1 = sps.freqs(num, den, worN=w)
    _, h2 = sps.freqs(np.ravel(num_ss), den_ss, worN=w)
    np.testing.assert_allclose(h2, h1, rtol=1e-4)


# ----------------------------------------------------------------------------------------------
# (d) uncompensated delay, (e) spool stop, (f) Bouc-Wen saturation
# ----------------------------------------------------------------------------------------------


def test_uncompensated_2hz_delay():
    """2 Hz, 5 mm sine, no compensation, default plant: J1 in [20, 23] ms (spec 5.3: 21.48)."""
    d = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=5e-3, duration_s=5.0).generate(FS)
    res = simulate_tracking(d, FS)
    assert res.status == "ok"
    j = tracking_indicators(res.d, res.dm, FS)
    assert 20.0 <= j["j1_delay_ms"] <= 23.0
    # amplitude ratio ~0.98 (spec 5.3) and a peak damper force ~1 kN (spec 2.3)
    tail = res.dm[int(2 * FS):]
    assert 0.96 < np.max(np.abs(tail)) / 5e-3 < 1.0
    assert 0.8e3 < np.max(np.abs(res.force)) < 1.2e3


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_spool_hard_stop(sign):
    """A 0.1 m command step drives x_v onto its stop: it reaches exactly +/-x_vmax, never beyond.

    The naive RK4 twin (clamped after each sub-step as spec 1.2 says) follows the same path.
    """
    pp = PlantParams()
    P, pl = plant_consts(pp), NaivePlant(pp)
    xvmax = pp.actuator.x_vmax
    s = np.zeros(6)
    s_naive = [0.0] * 6
    xv = []
    for _ in range(40):  # 39 ms: the piston runs at about K_v/A = 2 m/s, well inside 0.1 m
        plant_advance(s, sign * 0.1, N_SUB, 1.0 / (FS * N_SUB), P)
        s_naive = rk4_tick(s_naive, sign * 0.1, N_SUB, 1.0 / FS, pl)
        xv.append(s[1])
        np.testing.assert_allclose(s / STATE_SCALE, np.array(s_naive) / STATE_SCALE, rtol=0, atol=1e-9)
    xv = sign * np.array(xv)
    assert np.max(xv) == xvmax  # exactly the stop
    assert np.sum(xv == xvmax) > 10  # and it stays there while the error is large
    assert np.min(xv) > -xvmax
    assert sign * s[4] > 1.5  # the piston runs near the rated-flow speed K_v / A = 2.0 m/s


def test_bouc_wen_closed_form_displacement_driven():
    """Displacement-driven damper (no actuator): E_v(x) = E_sat tanh(sqrt(C (beta+gamma)) x).

    For v > 0, E >= 0 and n = 2, dE/dx = C - (beta + gamma) E^2, solved exactly by tanh. The
    kernel's rate, integrated by DOP853 along x = v0 t (v0 = 0.1 m/s, 20 mm), follows it, and
    E_v saturates at (C/(beta+gamma))^(1/n) = 3.536.
    """
    P = plant_consts(PlantParams())
    v0 = 0.1
    t = np.linspace(0.0, 0.2, 41)
    sol = solve_ivp(lambda _, E: [bouc_wen_rate(v0, E[0], P)], (0.0, t[-1]), [0.0], method="DOP853",
                    rtol=1e-12, atol=1e-14, t_eval=t)
    E_sat = (5000.0 / 400.0) ** 0.5
    assert E_sat == pytest.approx(3.536, abs=5e-4)
    np.testing.assert_allclose(sol.y[0], E_sat * np.tanh(math.sqrt(5000.0 * 400.0) * v0 * t), rtol=1e-9, atol=1e-12)
    assert sol.y[0, -1] == pytest.approx(E_sat, rel=1e-10)
    # reversal: starting saturated and moving back, dE/dx = C at first (the 1.4 mm flip, spec 2.1)
    assert bouc_wen_rate(-v0, E_sat, P) == pytest.approx(-5000.0 * v0, rel=1e-12)
    # the naive twin agrees on the rate
    pl = NaivePlant(PlantParams())
    for v, E in [(0.1, 0.0), (0.1, 1.7), (-0.2, 2.5), (0.3, -3.0)]:
        assert bouc_wen_rate(v, E, P) == pytest.approx(bouc_wen(v, E, pl), rel=1e-14, abs=1e-12)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_bouc_wen_saturates_in_the_plant(sign):
    """Full plant, a 20 mm command step held 0.3 s: E_v reaches +/-3.536 and stays within 1 %.

    (At the end of the approach tiny velocity reversals unload E_v a little: dE/dx = C there.)
    """
    pp = PlantParams()
    P = plant_consts(pp)
    s = np.zeros(6)
    E = []
    for _ in range(int(0.3 * FS)):
        plant_advance(s, sign * 0.02, N_SUB, 1.0 / (FS * N_SUB), P)
        E.append(s[5])
    E = np.array(E)
    assert sign * s[3] == pytest.approx(0.02, rel=1e-3)  # the piston reached the command
    assert np.max(sign * E) == pytest.approx(math.sqrt(12.5), abs=1e-6)
    assert np.max(np.abs(E)) < math.sqrt(12.5) + 1e-9  # never beyond saturation
    assert sign * E[-1] == pytest.approx(math.sqrt(12.5), rel=1e-2)


def test_default_substep_count_is_converged():
    """Spec defaults: the default sub-step count changes J2 by < 0.1 % against 4x more.

    Checked on 3 s of the 2 Hz, 5 mm sine, uncompensated and with the proposed controller.
    """
    import inspect

    from rths.controllers import ProposedController

    n = inspect.signature(simulate_tracking).parameters["substeps"].default
    d = SineSignal(type="sine", frequency_hz=2.0, amplitude_m=5e-3, duration_s=3.0).generate(FS)
    for ctrl in ({}, {"controller": ProposedController(type="proposed")}):
        j2 = [tracking_indicators(d, simulate_tracking(d, FS, substeps=m, **ctrl).dm, FS)["j2_nrms_pct"]
              for m in (n, 4 * n)]
        assert abs(j2[0] - j2[1]) < 1e-3 * j2[1], j2


def _lane_states(rng, M):
    """M states, some on or beyond the spool stops and some with |p_L| above the supply pressure
    (every branch of the right-hand side taken)."""
    X = np.array([random_state(rng) for _ in range(M)])
    X[0, 1], X[1, 1] = 2.79e-3, -2.79e-3  # at the stops
    X[2, 1], X[2, 2] = 2.0e-3, 2.5e7  # the load pressure beyond the supply: no flow
    X[3, 1] = 0.0
    return X


def test_the_vectorised_rhs_equals_plant_derivs_bit_for_bit(rng):
    from rths.blocks.kernels.plant import _derivs_n2

    for case in range(50):
        P = plant_consts(PlantParams(actuator={"m": 80.0 + case}, damper={"i": 0.1 * case}))
        for s in _lane_states(rng, 8):
            xc = float(rng.normal(0.0, 5e-3))
            assert _derivs_n2(*s, xc, *P[:17], *P[18:]) == plant_derivs(*s, xc, P)


@pytest.mark.parametrize("M, n_bw", [(8, 2.0), (5, 2.0), (13, 2.0), (8, 1.5)])
def test_plant_tick_lanes_equals_plant_advance_lane_by_lane(rng, M, n_bw):
    # full blocks, a padded block, a block and a half; an exponent that is not 2 (the scalar path)
    from rths.blocks.kernels.plant import LANE_WORK, plant_tick_lanes

    P = np.array([plant_consts(PlantParams(actuator={"m": float(rng.uniform(60, 100))},
                                           damper={"i": float(rng.uniform(0, 2)), "n": n_bw})) for _ in range(M)])
    X = _lane_states(rng, M)
    alive = rng.uniform(size=M) > 0.2
    alive[0] = True
    dc = rng.normal(0.0, 5e-3, M)
    expect = X.copy()
    for m in range(M):
        if alive[m]:
            plant_advance(expect[m], dc[m], 2, 1.0 / 2048, PlantConsts(*P[m]))
    plant_tick_lanes(X, P, dc, alive, 2, 1.0 / 2048, np.zeros((M, LANE_WORK)), True)
    np.testing.assert_array_equal(X, expect)  # dead lanes untouched, live ones bit-identical
