"""Linear plants of several channels (rths.lti, the vector block rths.blocks.builtin.lti): the
maRTHS benchmark's transfer system realised, discretised and drawn, each against a twin."""

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError
from vector_blocks import PIParams, ScalarPI

from rths.lti import (
    LtiPlantParams,
    RootGroup,
    StateSpace,
    TransferMatrix,
    ZpkEntry,
    discretise,
    draw_transfer_matrix,
    marths_plant,
    marths_uncertainty,
)

FS = 1024.0
STATED_DC = np.array([[0.86381, 0.13107], [0.13961, 0.92579]])  # the facts file's, 5 digits


def _data():
    from importlib import resources

    return json.loads((resources.files("rths") / "data" / "marths" / "plant_zpk.json").read_text())


def test_the_realisation_has_the_zpk_entries_frequency_response():
    """The modal realisation (no polynomial coefficients) against the zpk formula, hand-written
    here, at 10 frequencies from 0.1 Hz to 300 Hz: 1e-9 relative; and against the repository's own
    8-state realisation."""
    tm = marths_plant()
    A, B, C, D = tm.state_space()
    assert A.shape == (16, 16) and not D.any()  # four entries of order 4
    f = np.logspace(-1, math.log10(300.0), 10)
    s = 2j * np.pi * f
    data = _data()["entries"]
    for name, e in data.items():
        z = np.array(e["zeros_rad_s"], dtype=complex)
        p = np.array([complex(*r) for r in e["poles_rad_s"]])
        want = np.array([e["gain"] * np.prod(si - z) / np.prod(si - p) for si in s])
        got = np.array([(C @ np.linalg.solve(si * np.eye(16) - A, B))[e["output"] - 1, e["input"] - 1] for si in s])
        assert np.max(np.abs(got - want) / np.abs(want)) < 1e-9, name
    ss = _data()["nominal_state_space"]
    repo = np.array([np.array(ss["C"]) @ np.linalg.solve(si * np.eye(8) - np.array(ss["A"]), np.array(ss["B"]))
                     for si in s])
    assert np.max(np.abs(tm.response(s) - repo) / np.abs(repo)) < 1e-9


def test_the_dc_gains_are_the_published_ones():
    tm = marths_plant()
    np.testing.assert_allclose(tm.dc_gains(), STATED_DC, atol=5e-6)  # as stated, 5 digits
    np.testing.assert_allclose(tm.dc_gains(), _data()["dc_gain_matrix"], rtol=1e-12)
    A, B, C, _ = tm.state_space()
    np.testing.assert_allclose(C @ np.linalg.solve(-A, B), _data()["dc_gain_matrix"], rtol=1e-12)


def test_drawn_plants_keep_their_dc_gains_and_share_their_roots():
    tm = marths_plant()
    groups = marths_uncertainty()
    nominal = tm.dc_gains()
    seen = set()
    for seed in range(20):
        drawn, roots = draw_transfer_matrix(tm, groups, np.random.default_rng(seed))
        np.testing.assert_allclose(drawn.dc_gains(), nominal, rtol=1e-12, atol=0)
        assert len(roots) == 9  # the repository's nine draws: the conjugate of the frame pole follows
        e = drawn.entries
        assert e["H11"].zeros == e["H21"].zeros and e["H11"].poles == e["H21"].poles  # shared roots drawn once
        assert e["H12"].poles == e["H22"].poles and e["H12"].zeros != e["H22"].zeros
        frame = [r for r in e["H11"].poles if isinstance(r, tuple)]
        assert frame[0] == (frame[1][0], -frame[1][1])  # the conjugate follows
        seen.add(tuple(roots))
    assert len(seen) == 20  # each trial its own plant
    again, roots = draw_transfer_matrix(tm, groups, np.random.default_rng(3))
    assert draw_transfer_matrix(tm, groups, np.random.default_rng(3))[1] == roots  # seeded: reproducible
    n = np.random.default_rng(3).standard_normal(9)
    assert roots[0] == pytest.approx(-120.0 * (1 + 0.055 * n[0]), rel=1e-15)  # r (1 + sigma n), in order
    assert roots[4] == pytest.approx(complex(-50.0, 63.0) * (1 + 0.05 * n[4]), rel=1e-15)


def test_zoh_and_rk4_discretisations_against_their_twins():
    """zoh: scipy's cont2discrete; rk4: the classical Runge-Kutta step of x' = A x + B u with u held,
    stage by stage."""
    from scipy.signal import cont2discrete

    A, B, C, D = marths_plant().state_space()
    dt = 1.0 / FS
    Phi, Gam = discretise(A, B, dt, "zoh")
    Ad, Bd, *_ = cont2discrete((A, B, C, D), dt, method="zoh")
    np.testing.assert_allclose(Phi, Ad, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Gam, Bd, rtol=1e-10, atol=1e-14)
    Phi4, Gam4 = discretise(A, B, dt, "rk4")
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=16), rng.normal(size=2)

    def f(x):
        return A @ x + B @ u

    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    np.testing.assert_allclose(Phi4 @ x + Gam4 @ u, x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), rtol=1e-12, atol=1e-12)


def test_bad_models_are_refused_with_their_field():
    with pytest.raises(ValidationError, match="fewer zeros than poles"):
        ZpkEntry(output=1, input=1, zeros=[-1.0], poles=[-2.0], gain=1.0)
    with pytest.raises(ValidationError, match="no conjugate"):
        ZpkEntry(output=1, input=1, poles=[(-1.0, 2.0)], gain=1.0)
    with pytest.raises(ValidationError, match="left half plane"):
        ZpkEntry(output=1, input=1, poles=[0.5], gain=1.0)
    with pytest.raises(ValidationError, match="outside the 1 x 1 matrix"):
        TransferMatrix(type="transfer_matrix", outputs=1, inputs=1,
                       entries={"H21": ZpkEntry(output=2, input=1, poles=[-1.0], gain=1.0)})
    with pytest.raises(ValidationError, match="D: expected zeros"):
        StateSpace(type="state_space", A=[[-1.0]], B=[[1.0]], C=[[1.0]], D=[[0.5]])
    with pytest.raises(ValidationError, match="as many outputs as inputs"):
        LtiPlantParams(model=StateSpace(type="state_space", A=[[-1.0]], B=[[1.0, 1.0]], C=[[1.0]]))
    with pytest.raises(ValueError, match="repeated pole"):
        TransferMatrix(type="transfer_matrix", outputs=1, inputs=1,
                       entries={"H11": ZpkEntry(output=1, input=1, poles=[-1.0, -1.0], gain=1.0)}).state_space()


def _twin(Phi, Gam, Cm, in_scale, d, gains):
    """The loop by hand: y = C x [m], a PI per channel (tests/vector_blocks.ScalarPI), x = Phi x + Gam u,
    every sum in the block's order."""
    N, n = len(d), len(Phi)
    x, acc = np.zeros(n), np.zeros(2)
    dm = np.zeros((N, 2))
    for k in range(N):
        y = np.zeros(2)
        for i in range(2):
            a = 0.0
            for j in range(n):
                a += Cm[i, j] * x[j]
            y[i] = a
        dm[k] = y
        dc = np.zeros(2)
        for i, g in enumerate(gains):
            e = d[k, i] - y[i]
            acc[i] += (g.ki / FS) * e
            dc[i] = d[k, i] + g.kp * e + acc[i]
        xn = np.zeros(n)
        for i in range(n):
            a = 0.0
            for j in range(n):
                a += Phi[i, j] * x[j]
            for j in range(2):
                a += Gam[i, j] * (dc[j] * in_scale)
            xn[i] = a
        x = xn
    return dm


@pytest.mark.parametrize("method", ["zoh", "rk4"])
def test_the_vector_plant_in_a_loop_equals_its_twin(method):
    """The maRTHS plant (mm in, mm out) as one vector block under one PI per actuator: d^m of both
    channels equals the loop written by hand, bit for bit."""
    from rths.blocks.builtin.lti import LtiPlantBlock
    from rths.blocks.protocol import Context
    from rths.blocks.vector import VectorComposition, run_vector

    N = 512
    t = np.arange(N) / FS
    d = np.column_stack([3e-3 * np.sin(2 * np.pi * 1.5 * t), -2e-3 * np.sin(2 * np.pi * 2.5 * t)])
    params = LtiPlantParams(model=marths_plant(), input_unit="mm", output_unit="mm", discretisation=method)
    gains = [PIParams(kp=0.5, ki=30.0), PIParams(kp=0.3, ki=40.0)]
    res = run_vector(VectorComposition(2, LtiPlantBlock, (ScalarPI, ScalarPI)), {"plant": params, "controller": gains},
                     Context(FS, N), d, math.inf, math.inf)
    assert res.ok
    st = res.states[0]
    np.testing.assert_array_equal(res.dm, _twin(st.Phi, st.Gam, st.Cm, st.in_scale, d, gains))
    assert np.abs(res.dm[-N // 4:] - d[-N // 4:]).max() < 2e-3  # it tracks (the DC gains and the PI)


def test_the_vector_plant_fixes_its_channel_count():
    from rths.blocks.builtin.lti import LtiPlantBlock
    from rths.blocks.protocol import Context
    from rths.blocks.vector import VectorComposition, run_vector
    from rths.blocks.wiring import WiringError

    params = LtiPlantParams(model=marths_plant())
    with pytest.raises(WiringError, match=r"2 channels by its parameters, the loop has 3"):
        run_vector(VectorComposition(3, LtiPlantBlock, (ScalarPI,) * 3), {"plant": params, "controller": PIParams()},
                   Context(FS, 64), np.zeros((64, 3)), math.inf, math.inf)


def test_a_root_group_scales_a_plain_plant():
    tm = TransferMatrix(type="transfer_matrix", outputs=1, inputs=1,
                        entries={"H11": ZpkEntry(output=1, input=1, zeros=[-3.0], poles=[-1.0, -2.0], gain=2.0)})
    drawn, roots = draw_transfer_matrix(tm, [RootGroup(roots=[-1.0], sigma=0.1)], np.random.default_rng(1))
    n = np.random.default_rng(1).standard_normal()
    assert roots == [complex(-1.0 * (1 + 0.1 * n))] and drawn.entries["H11"].poles[1] == -2.0
    assert drawn.dc_gains()[0, 0] == pytest.approx(tm.dc_gains()[0, 0], rel=1e-14)
