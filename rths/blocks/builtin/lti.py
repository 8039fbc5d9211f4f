"""A linear plant of several channels as a vector block (:mod:`rths.lti`): the multi-actuator
transfer system, x_k+1 = Phi x_k + Gamma u_k with the command u held over the tick, y_k = C x_k.

The loop's signals are in metres; the model's in ``input_unit`` and ``output_unit``. The plant
gives no force (a transfer system whose specimen forces a substructure's blocks compute): f = 0.
"""

from typing import NamedTuple

import numpy as np

from ...lti import UNIT_SCALE, LtiPlantParams, discretise
from ..protocol import PlantBlock


class LtiState(NamedTuple):
    Phi: np.ndarray  # (n, n) the tick's transition
    Gam: np.ndarray  # (n, C) the held command's
    Cm: np.ndarray  # (C, n) the output map, scaled to metres
    in_scale: float  # model units per metre of command
    x: np.ndarray  # (n,) the state
    xn: np.ndarray  # (n,) work: the next state
    y: np.ndarray  # (C,) the outputs at t_k [m]
    f: np.ndarray  # (C,) zeros: no force


class LtiPlantBlock(PlantBlock):
    """``lti``: a transfer matrix (zpk per entry) or state-space plant, one output per actuator."""

    name = "lti"
    vector = True
    Params = LtiPlantParams
    State = LtiState

    @staticmethod
    def channels(p):
        return p.model.outputs

    @staticmethod
    def setup(p, ctx):
        A, B, C, _ = p.model.state_space()
        Phi, Gam = discretise(A, B, 1.0 / ctx.fs, p.discretisation)
        n, c = len(A), p.model.outputs
        return LtiState(np.ascontiguousarray(Phi), np.ascontiguousarray(Gam),
                        np.ascontiguousarray(C * UNIT_SCALE[p.output_unit]), 1.0 / UNIT_SCALE[p.input_unit],
                        np.zeros(n), np.zeros(n), np.zeros(c), np.zeros(c))

    @staticmethod
    def output(s):
        for i in range(s.y.shape[0]):
            acc = 0.0
            for j in range(s.x.shape[0]):
                acc += s.Cm[i, j] * s.x[j]
            s.y[i] = acc
        return s.y, s.f

    @staticmethod
    def step(s, k, dc):
        n = s.x.shape[0]
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += s.Phi[i, j] * s.x[j]
            for j in range(s.Gam.shape[1]):
                acc += s.Gam[i, j] * (dc[j] * s.in_scale)
            s.xn[i] = acc
        for i in range(n):
            s.x[i] = s.xn[i]


BLOCKS = {b.name: b for b in (LtiPlantBlock,)}
