"""Blocks for tests/test_vector.py: a PI controller written once for one channel and once as a
vector block over every channel (the same arithmetic), and blocks whose ports do not fit."""

from typing import NamedTuple

import numpy as np

from rths.blocks import BlockParams, ControllerBlock, PlantBlock, SensorBlock


class PIParams(BlockParams):
    kp: float = 1.5
    ki: float = 20.0


class ScalarPIState(NamedTuple):
    kp: float
    ki_dt: float
    acc: np.ndarray  # (1,) the integral


class ScalarPI(ControllerBlock):
    """d^c = d + kp e + ki sum(e) dt, e = d - d^m: one channel."""

    name = "test_scalar_pi"
    Params = PIParams
    State = ScalarPIState

    @staticmethod
    def setup(p, ctx):
        return ScalarPIState(p.kp, p.ki / ctx.fs, np.zeros(1))

    @staticmethod
    def step(s, k, d, dm, f):
        e = d[k] - dm
        s.acc[0] += s.ki_dt * e
        return d[k] + s.kp * e + s.acc[0]


class VectorPIParams(BlockParams):
    kp: list[float] = [1.5]
    ki: list[float] = [20.0]


class VectorPIState(NamedTuple):
    kp: np.ndarray  # (C,)
    ki_dt: np.ndarray  # (C,)
    acc: np.ndarray  # (C,)
    out: np.ndarray  # (C,) the command it returns


class VectorPI(ControllerBlock):
    """The same PI on every channel at once: a vector block (its ports are arrays)."""

    name = "test_vector_pi"
    vector = True
    Params = VectorPIParams
    State = VectorPIState

    @staticmethod
    def channels(p):
        return len(p.kp)

    @staticmethod
    def setup(p, ctx):
        return VectorPIState(np.array(p.kp, dtype=float), np.array(p.ki, dtype=float) / ctx.fs,
                             np.zeros(ctx.channels), np.zeros(ctx.channels))

    @staticmethod
    def step(s, k, d, dm, f):
        for i in range(s.out.shape[0]):
            e = d[k, i] - dm[i]
            s.acc[i] += s.ki_dt[i] * e
            s.out[i] = d[k, i] + s.kp[i] * e + s.acc[i]
        return s.out


class NoState(NamedTuple):
    pass


class MillimetreSensor(SensorBlock):
    """A measurement that says it gives x in mm (the loop carries m): a wiring error."""

    name = "test_mm_sensor"
    role = "measurement"
    port_units = {"x": "mm"}
    State = NoState

    @staticmethod
    def setup(p, ctx):
        return NoState()

    @staticmethod
    def measure(s, k, x, f):
        return x * 1e3, f


class VectorIdealState(NamedTuple):
    x: np.ndarray  # (C,)
    f: np.ndarray  # (C,)


class VectorIdeal(PlantBlock):
    """Every channel reaches its command in one tick, no force: a vector plant."""

    name = "test_vector_ideal"
    vector = True
    State = VectorIdealState

    @staticmethod
    def setup(p, ctx):
        return VectorIdealState(np.zeros(ctx.channels), np.zeros(ctx.channels))

    @staticmethod
    def output(s):
        return s.x, s.f

    @staticmethod
    def step(s, k, dc):
        s.x[:] = dc
