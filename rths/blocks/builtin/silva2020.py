"""The RTHS benchmark's plant as a block (``plant: {model: silva2020}``): the linear servo-hydraulic
transfer system with control-structure interaction and force saturation, driving the specimen
(Silva et al. 2020; :mod:`rths.silva2020`), RK4 sub-stepped with the command held.

Its output is (x, f): the true specimen displacement and the force m_e x'' + c_e x' + k_e x of the
plant's own states (the saturated actuator force); ``actuator`` gives the actuator's force F before its
saturation and the velocity x', which ``plant.capacity`` checks."""

from typing import NamedTuple

import numpy as np

from ...plant import PlantParams
from ..kernels.silva2020 import (
    FULL_BLOCK,
    LANE_WORK,
    Silva2020Consts,
    silva2020_block_step,
    silva2020_lanes_start,
    silva2020_tick,
    silva2020_tick_lanes,
    specimen_force,
)
from ..protocol import PlantBlock


def silva2020_consts(params) -> Silva2020Consts:
    """Kernel constants of a :class:`rths.silva2020.Silva2020Params` (c_e from k_e, m_e, zeta_e)."""
    return Silva2020Consts(float(params.gain), float(params.a1b0), float(params.a2), float(params.b1),
                           float(params.b2), float(params.a3), float(params.m_e), float(params.c_e),
                           float(params.k_e), float(params.force_limit_n))


class Silva2020State(NamedTuple):
    P: Silva2020Consts
    x: np.ndarray  # (5,) xv, xv', F, x, x'
    n_sub: int
    h: float  # sub-step [s]
    work: np.ndarray  # (LANE_WORK,) an ensemble's work (silva2020_tick_lanes), one row per lane


class Silva2020Block(PlantBlock):
    """The benchmark's transfer system and specimen (``plant.silva2020``)."""

    name = "silva2020"
    Params = PlantParams
    State = Silva2020State

    @staticmethod
    def setup(params, ctx):
        p = params.silva2020
        n_sub = int(p.substeps if p.substeps is not None else ctx.substeps)
        return Silva2020State(silva2020_consts(p), np.zeros(5), n_sub, 1.0 / (ctx.fs * n_sub),
                              np.zeros(LANE_WORK))

    @staticmethod
    def output(s):
        return s.x[3], specimen_force(s.x[2], s.x[3], s.x[4], s.P)

    @staticmethod
    def actuator(s):
        # the actuator's force before its saturation (|F| reaches the limit exactly when the output
        # saturates at it: the benchmark's capacity check) and the specimen's velocity
        return s.x[2], s.x[4]

    @staticmethod
    def step(s, k, dc):
        s.x[0], s.x[1], s.x[2], s.x[3], s.x[4] = silva2020_tick(s.x[0], s.x[1], s.x[2], s.x[3], s.x[4], dc, s.n_sub,
                                                                s.h, s.P)

    @staticmethod
    def step_lanes(s, k, dc, alive):
        # an ensemble: every field holds all lanes (n_sub and h one per lane: silva2020.substeps
        # may differ between the runs of a chunk); one full block of lanes that share them, the
        # usual chunk, takes the block's kernel alone, as said on the first tick
        if k == 0:
            silva2020_lanes_start(s.x, s.P, dc, s.n_sub, s.h, s.work)
        if s.work[0, FULL_BLOCK] != 0.0:
            silva2020_block_step(s.x, dc, alive, s.work[0], s.n_sub[0], s.h[0])
        else:
            silva2020_tick_lanes(s.x, s.P, dc, alive, s.n_sub, s.h, s.work, k == 0)


BLOCKS = {b.name: b for b in (Silva2020Block,)}
