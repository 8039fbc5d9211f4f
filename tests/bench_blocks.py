"""Blocks the benchmark tests compose with rths's own (user blocks, loaded from this file):

* :class:`GainDelayPlant`: x_k = g d^c_{k-D}, no force (a plant whose inverse ATS should find);
* :class:`IdealSpringPlant`: an ideal actuator, x(t_k+1) = d^c_k, driving a spring specimen,
  f = k_e x;
* :class:`NsPredictor`: a controller that runs its own copy of the numerical substructure's
  recursion on the force it measures and commands the NS's next floor-1 displacement, so that
  with the ideal actuator the specimen is where the NS is at every tick (no lag);
* :class:`ReplayPlant`: x_k = a given sequence, whatever the command: a controller runs open loop
  on given d and d^m (its parameters are that sequence, an array).
"""

from typing import NamedTuple

import numpy as np
from pydantic import Field

from rths.blocks import BlockParams, ControllerBlock, PlantBlock
from rths.blocks.kernels.frame import frame_step


class GainDelayParams(BlockParams):
    gain: float = Field(1.0, gt=0)
    delay: int = Field(20, ge=1, description="delay D [ticks]")


class GainDelayState(NamedTuple):
    gain: float
    delay: int
    dc: np.ndarray  # (N,) the commands


class GainDelayPlant(PlantBlock):
    name = "gain_delay"
    Params = GainDelayParams
    State = GainDelayState

    @staticmethod
    def setup(p, ctx):
        return GainDelayState(float(p.gain), int(p.delay), np.zeros(ctx.n_ticks + 1))

    @staticmethod
    def output(s):
        # s.dc[N] holds the tick count; x_k = g dc_{k-D}
        k = int(s.dc[s.dc.shape[0] - 1])
        i = k - s.delay
        x = s.gain * s.dc[i] if i >= 0 else 0.0
        return x, 0.0

    @staticmethod
    def step(s, k, dc):
        s.dc[k] = dc
        s.dc[s.dc.shape[0] - 1] = k + 1


class SpringParams(BlockParams):
    k_e: float = Field(1.19e6, gt=0)


class SpringState(NamedTuple):
    k_e: float
    x: np.ndarray  # (1,)


class IdealSpringPlant(PlantBlock):
    name = "ideal_spring"
    Params = SpringParams
    State = SpringState

    @staticmethod
    def setup(p, ctx):
        return SpringState(float(p.k_e), np.zeros(1))

    @staticmethod
    def output(s):
        return s.x[0], s.k_e * s.x[0]

    @staticmethod
    def step(s, k, dc):
        s.x[0] = dc


class PredictorParams(BlockParams):
    """Filled by the test: the NS recursion (as lists) and the ground motion."""

    Phi: list = Field(default_factory=list)
    Psi: list = Field(default_factory=list)
    ga: list = Field(default_factory=list)
    gf: list = Field(default_factory=list)
    y_prev0: list = Field(default_factory=list)
    ag: list = Field(default_factory=list)


class PredictorState(NamedTuple):
    Phi: np.ndarray
    Psi: np.ndarray
    ga: np.ndarray
    gf: np.ndarray
    y: np.ndarray
    y_prev: np.ndarray
    y_next: np.ndarray
    ag: np.ndarray


class NsPredictor(ControllerBlock):
    name = "ns_predictor"
    Params = PredictorParams
    State = PredictorState

    @staticmethod
    def setup(p, ctx):
        a = lambda v: np.ascontiguousarray(np.array(v, dtype=np.float64))  # noqa: E731
        m = len(p.ga)
        return PredictorState(a(p.Phi), a(p.Psi), a(p.ga), a(p.gf), np.zeros(m), a(p.y_prev0), np.zeros(m), a(p.ag))

    @staticmethod
    def step(s, k, d, dm, f):
        # the NS's own step with the force it will be given: its next floor-1 displacement
        frame_step(s.Phi, s.Psi, s.ga, s.gf, s.y, s.y_prev, s.y_next, s.ag[k], f)
        return s.y[0]


class ReplayState(NamedTuple):
    x: np.ndarray  # (N,) the measured displacement to give at each tick
    tick: np.ndarray  # (1,) int64


class ReplayPlant(PlantBlock):
    """x_k = the given sequence at tick k, whatever the command (the controller runs open loop)."""

    name = "replay"
    State = ReplayState

    @staticmethod
    def setup(params, ctx):
        return ReplayState(np.ascontiguousarray(params, dtype=np.float64), np.zeros(1, dtype=np.int64))

    @staticmethod
    def output(s):
        return s.x[s.tick[0]], 0.0

    @staticmethod
    def step(s, k, dc):
        s.tick[0] = k + 1
