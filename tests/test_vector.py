"""Loops of several channels (rths.blocks.vector): per channel the numbers of the one-channel
runs, vector blocks against their per-channel twins, and the wiring checks' errors."""

import math

import numpy as np
import pytest
from vector_blocks import MillimetreSensor, PIParams, ScalarPI, VectorIdeal, VectorPI, VectorPIParams

from rths.blocks.builtin.controllers import NoneBlock
from rths.blocks.builtin.lead_pi import LeadPiBlock
from rths.blocks.builtin.plants import ServoHydraulicBlock
from rths.blocks.compose import Composition, loop_source
from rths.blocks.protocol import CHANNELS, Context, Port
from rths.blocks.run import run_composition
from rths.blocks.vector import VectorComposition, run_vector
from rths.blocks.wiring import WiringError
from rths.controllers import LeadPiController, NoneController
from rths.plant import PlantParams

FS, N = 1024.0, 2048


def _desired():
    t = np.arange(N) / FS
    return np.column_stack([4e-3 * np.sin(2 * np.pi * 1.3 * t), 2.5e-3 * np.sin(2 * np.pi * 3.1 * t + 0.4)])


PLANTS = [PlantParams(), PlantParams(actuator={"m": 95.0}, damper={"i": 0.7})]


def _scalar(plant, controller, params, d):
    return run_composition(Composition(plant, controller), params, Context(FS, len(d)), np.ascontiguousarray(d),
                           math.inf, math.inf)


def test_two_servo_plants_under_two_controllers_give_the_two_scalar_runs():
    """Two copies of the servo plant (different masses and damper currents) under two lead-PI
    controllers (different gains), the channels' desired displacements different: every history of
    channel i equals the one-channel run of channel i's blocks, bit for bit."""
    d = _desired()
    ctrl = [LeadPiController(type="lead_pi"), LeadPiController(type="lead_pi", kp=1.2, ki=60.0, converters=None)]
    comp = VectorComposition(2, (ServoHydraulicBlock, ServoHydraulicBlock), (LeadPiBlock, LeadPiBlock))
    vec = run_vector(comp, {"plant": PLANTS, "controller": ctrl}, Context(FS, N), d, math.inf, math.inf)
    assert vec.ok and vec.k_stop == N
    assert vec.dm.shape == vec.force.shape == vec.dc.shape == (N, 2)
    for ch in range(2):
        one = _scalar(ServoHydraulicBlock, LeadPiBlock, {"plant": PLANTS[ch], "controller": ctrl[ch]}, d[:, ch])
        assert one.ok
        for name in ("dm", "force", "dc", "d"):
            np.testing.assert_array_equal(getattr(vec, name)[:, ch], getattr(one, name), err_msg=f"{name}[:, {ch}]")
        # and each channel's controller state (its histories)
        np.testing.assert_array_equal(vec.states[2 + ch].dfb, one.states[1].dfb)
    assert not np.array_equal(vec.dm[:, 0], vec.dm[:, 1])  # the channels differ: the test could fail


def test_a_vector_block_equals_its_per_channel_twin():
    """A vector PI (one block, array ports) and one scalar PI per channel: the same numbers."""
    d = _desired()
    gains = [PIParams(kp=1.5, ki=20.0), PIParams(kp=0.8, ki=45.0)]
    per = run_vector(VectorComposition(2, (ServoHydraulicBlock,) * 2, (ScalarPI, ScalarPI)),
                     {"plant": PLANTS, "controller": gains}, Context(FS, N), d, math.inf, math.inf)
    vec = run_vector(VectorComposition(2, (ServoHydraulicBlock,) * 2, VectorPI),
                     {"plant": PLANTS, "controller": VectorPIParams(kp=[1.5, 0.8], ki=[20.0, 45.0])},
                     Context(FS, N), d, math.inf, math.inf)
    assert per.ok and vec.ok
    for name in ("dm", "force", "dc"):
        np.testing.assert_array_equal(getattr(vec, name), getattr(per, name), err_msg=name)


def test_a_vector_plant_and_a_stopped_channel():
    """A vector plant under one controller per channel; a channel past the stroke limit stops the
    run at that tick, for every channel, with the plant as culprit."""
    d = _desired() * np.array([1.0, 40.0])  # channel 1: 0.1 m amplitude
    comp = VectorComposition(2, VectorIdeal, (NoneBlock, NoneBlock))
    res = run_vector(comp, {"plant": None, "controller": NoneController(type="none")}, Context(FS, N), d,
                     0.05, math.inf)
    np.testing.assert_array_equal(res.dm[1:res.k_stop], d[:res.k_stop - 1])  # ideal: one tick behind
    assert res.status != 0 and res.culprit_role() == "plant"
    assert abs(res.dm[res.k_stop, 1]) > 0.05 >= np.abs(res.dm[:res.k_stop]).max()


def test_wiring_errors_name_the_block_and_the_port():
    with pytest.raises(WiringError, match=r"controller block 'test_vector_pi'.*vector block.*one channel"):
        Composition(ServoHydraulicBlock, VectorPI)
    with pytest.raises(WiringError, match=r"1 scalar blocks for a loop of 2 channels"):
        VectorComposition(2, (ServoHydraulicBlock,), VectorPI)
    with pytest.raises(WiringError, match=r"vector block in a per-channel slot"):
        VectorComposition(2, (ServoHydraulicBlock,) * 2, (VectorPI, ScalarPI))
    with pytest.raises(WiringError, match=r"sensor 0 block 'test_mm_sensor'.*port measure.x: unit 'mm'.*"
                                          r"plant block 'servo_hydraulic'.*'m'"):
        Composition(ServoHydraulicBlock, ScalarPI, [MillimetreSensor])
    with pytest.raises(WiringError, match=r"vector_blocks.py:\d+.*ports d, dc, dm, f: 3 channels by its "
                                          r"parameters, the loop has 2"):
        run_vector(VectorComposition(2, (ServoHydraulicBlock,) * 2, VectorPI),
                   {"plant": PLANTS, "controller": VectorPIParams(kp=[1.0] * 3, ki=[1.0] * 3)},
                   Context(FS, N), _desired(), math.inf, math.inf)


def test_ports_are_declared_with_units_and_shapes():
    ports = ServoHydraulicBlock.ports()
    assert ports["output"][1] == (Port("x", "m"), Port("f", "N"))
    assert VectorPI.ports()["step"][0][1] == Port("d", "m", ("ticks", CHANNELS))
    assert ScalarPI.ports()["step"][0][1] == Port("d", "m", ("ticks",))
    assert VectorPI.ports()["step"][0][1].resolved({"ticks": N, CHANNELS: 2}) == (N, 2)


def test_a_one_channel_loop_has_no_vector_code():
    """A loop of one channel compiles as before: numbers on every wire (no channel arrays)."""
    src = loop_source(Composition(ServoHydraulicBlock, LeadPiBlock))
    assert "x_true[" not in src and "d_c0" not in src and "np.zeros(" not in src
