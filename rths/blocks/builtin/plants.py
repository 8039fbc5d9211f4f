"""The plants as blocks: the servo-hydraulic actuator with the MR damper (model-spec 1-2, RK4
sub-stepped with the command held) and the ideal actuator.

Both keep the state vector of :mod:`rths.blocks.kernels.plant` (q_p, x_v, p_L, x, v, E_v) in one
array; the ideal actuator uses x, v and E_v only.
"""

from typing import NamedTuple

import numpy as np

from ...plant import PlantConsts, PlantParams, plant_consts
from ..kernels.frame import bouc_wen_advance
from ..kernels.plant import LANE_WORK, damper_force, plant_tick, plant_tick_lanes
from ..protocol import PlantBlock


class ServoState(NamedTuple):
    P: PlantConsts
    x: np.ndarray  # (6,) q_p, x_v, p_L, x, v, E_v
    n_sub: int  # RK4 sub-steps per tick
    h: float  # sub-step [s]
    work: np.ndarray  # (LANE_WORK,) an ensemble's work (plant_tick_lanes), one row per lane


class ServoHydraulicBlock(PlantBlock):
    """Zhao's servo-hydraulic actuator driving a Bouc-Wen MR damper (model-spec 1-2)."""

    name = "servo_hydraulic"
    Params = PlantParams
    State = ServoState

    @staticmethod
    def setup(params, ctx):
        return ServoState(plant_consts(params), np.zeros(6), int(ctx.substeps), 1.0 / (ctx.fs * ctx.substeps),
                          np.zeros(LANE_WORK))

    @staticmethod
    def output(s):
        return s.x[3], damper_force(s.x[4], s.x[5], s.P)

    @staticmethod
    def actuator(s):
        # the hydraulic force on the piston, A p_L, and the piston's velocity
        return s.P.A * s.x[2], s.x[4]

    @staticmethod
    def step(s, k, dc):
        s.x[0], s.x[1], s.x[2], s.x[3], s.x[4], s.x[5] = plant_tick(
            s.x[0], s.x[1], s.x[2], s.x[3], s.x[4], s.x[5], dc, s.n_sub, s.h, s.P)

    @staticmethod
    def step_lanes(s, k, dc, alive):
        # an ensemble: every field holds all lanes; the lanes share n_sub and h (the runner
        # groups runs by sub-steps and rate)
        plant_tick_lanes(s.x, s.P, dc, alive, s.n_sub[0], s.h[0], s.work, k == 0)


class IdealState(NamedTuple):
    P: PlantConsts
    x: np.ndarray  # (6,) as the servo plant's; x[3] = x, x[4] = v, x[5] = E_v
    fs: float
    dt: float
    n_sub: int


class IdealBlock(PlantBlock):
    """An ideal actuator: the piston reaches d^c_k at t_k+1, moving linearly; the damper's
    Bouc-Wen variable is integrated along that path."""

    name = "ideal"
    Params = PlantParams
    State = IdealState

    @staticmethod
    def setup(params, ctx):
        return IdealState(plant_consts(params), np.zeros(6), float(ctx.fs), 1.0 / ctx.fs, int(ctx.substeps))

    @staticmethod
    def output(s):
        return s.x[3], damper_force(s.x[4], s.x[5], s.P)

    @staticmethod
    def actuator(s):
        # an ideal actuator delivers the specimen's force; its velocity over the last tick
        return damper_force(s.x[4], s.x[5], s.P), s.x[4]

    @staticmethod
    def step(s, k, dc):
        v = (dc - s.x[3]) * s.fs
        s.x[5] = bouc_wen_advance(s.x[5], v, s.dt, s.n_sub, s.P)
        s.x[4] = v
        s.x[3] = dc


BLOCKS = {b.name: b for b in (ServoHydraulicBlock, IdealBlock)}
