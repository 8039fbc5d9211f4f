"""Coupler kinematics (rths.coupler): the benchmark's geometry, forward then inverse, and the
linearised maps against the exact ones."""

import math

import numpy as np
import pytest

from rths.coupler import Coupler, marths_coupler


def test_the_benchmarks_lever_arm_and_angles():
    c = marths_coupler()
    assert c.d == pytest.approx(0.295394, abs=5e-7)  # the facts file's 0.295394 m
    assert math.degrees(c.alpha2) == pytest.approx(25.4633, abs=5e-5) and c.alpha1 == -c.alpha2


def test_forward_then_inverse_is_the_identity():
    c = marths_coupler()
    rng = np.random.default_rng(7)
    for x, theta in zip(rng.uniform(-0.05, 0.05, 200), rng.uniform(-0.05, 0.05, 200)):
        xb, tb = c.frame_motion(*c.strokes(x, theta))
        assert abs(xb - x) <= 1e-12 and abs(tb - theta) <= 1e-12
        xl, tl = c.frame_motion_linear(*c.strokes_linear(x, theta))
        assert abs(xl - x) <= 1e-12 and abs(tl - theta) <= 1e-12


def test_the_strokes_by_hand_and_the_linearisation():
    c = marths_coupler()
    x, theta = 0.01, 0.02
    d, a = 0.2667, math.atan2(0.127, 0.2667)
    arm = math.hypot(0.2667, 0.127)
    want = (x + arm * (math.cos(theta - a) - math.cos(a)), x + arm * (math.cos(theta + a) - math.cos(a)))
    assert c.strokes(x, theta) == pytest.approx(want, abs=1e-15)
    assert d < arm
    # second order in theta: the linear map's error shrinks as theta^2
    errors = [abs(c.strokes(0.0, t)[0] - c.strokes_linear(0.0, t)[0]) for t in (1e-2, 1e-3)]
    assert errors[0] / errors[1] == pytest.approx(100.0, rel=0.02)


def test_refusals():
    with pytest.raises(ValueError, match="same lever arm"):
        Coupler.from_attachments((0.3, 0.1), (0.2, 0.1))
    with pytest.raises(ValueError, match="symmetric"):
        Coupler(0.3, -0.2, 0.3).frame_motion(0.0, 0.0)
    with pytest.raises(ValueError, match="no rotation"):
        marths_coupler().frame_motion(0.5, -0.5)
