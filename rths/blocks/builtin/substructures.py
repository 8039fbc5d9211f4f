"""The numerical substructure as a block: a linear shear frame stepped at the controller rate
by central difference or its exact ZOH discretisation (model-spec 4.4, :mod:`rths.vrths`),
with the physical substructure between the ground and floor 1."""

from typing import NamedTuple

import numpy as np

from ...status import LoopStatus
from ..kernels.frame import frame_step
from ..protocol import BlockParams, SubstructureBlock


class FrameParams(BlockParams):
    """Set by the vRTHS case (structure, integrator, bound); the block has no keys of its own."""


class FrameState(NamedTuple):
    Phi: np.ndarray  # (m, m) y_k+1 = Phi y_k + Psi y_k-1 + ga a_g,k + gf f_k
    Psi: np.ndarray
    ga: np.ndarray
    gf: np.ndarray
    y: np.ndarray  # (m,) state at t_k
    y_prev: np.ndarray
    y_next: np.ndarray
    ag: np.ndarray  # (N,) ground acceleration at t_k [m/s^2]
    floors: np.ndarray  # (N, n) written: floor displacements at t_k [m]
    bound: float  # |floor displacement| beyond this ends the run [m]
    delay: int  # the measured force drives the step this many ticks late (0: f_k drives [t_k, t_k+1))
    fbuf: np.ndarray  # (max(1, delay),) the forces measured in the last ``delay`` ticks, a ring (zeros at start)


class ShearFrameBlock(SubstructureBlock):
    """The shear frame of a vRTHS case; ``ctx.extra`` holds ``recursion`` (a
    :class:`rths.vrths.FrameRecursion`), ``ag``, ``bound`` and optionally ``force_delay_ticks`` (0
    unless given)."""

    name = "shear_frame"
    Params = FrameParams
    State = FrameState
    histories = {"ns_floor": "floors"}

    @staticmethod
    def setup(params, ctx):
        rec, ag, bound = ctx.extra["recursion"], ctx.extra["ag"], ctx.extra["bound"]
        delay = int(ctx.extra.get("force_delay_ticks", 0))
        m = len(rec.y0)
        return FrameState(rec.Phi, rec.Psi, rec.ga, rec.gf, rec.y0.copy(), rec.y_prev0.copy(), np.zeros(m),
                          np.ascontiguousarray(ag, dtype=np.float64), np.full((ctx.n_ticks, rec.n_floors), np.nan),
                          float(bound), delay, np.zeros(max(1, delay)))

    @staticmethod
    def desired(s, k):
        status = LoopStatus.OK
        for i in range(s.floors.shape[1]):
            s.floors[k, i] = s.y[i]
            if not np.isfinite(s.y[i]):
                status = LoopStatus.NONFINITE
            elif abs(s.y[i]) > s.bound:
                status = LoopStatus.BOUND
        return s.y[0], status

    @staticmethod
    def step(s, k, f):
        f_in = f
        if s.delay > 0:  # the force measured ``delay`` ticks ago; f_k waits in its place of the ring
            i = k % s.delay
            f_in = s.fbuf[i]
            s.fbuf[i] = f
        frame_step(s.Phi, s.Psi, s.ga, s.gf, s.y, s.y_prev, s.y_next, s.ag[k], f_in)


class Silva2020PartitionBlock(ShearFrameBlock):
    """The RTHS benchmark's numerical substructure (Silva et al. 2020; :mod:`rths.silva2020`): the
    building case less the specimen at DOF 1 (M - M_E, C - C_E, K - K_E), driven by -M iota a_g and
    by the measured force, ``partition.force_delay_ticks`` late (1, the benchmark's unit delay: the
    force measured at t_k-1 drives the step from t_k to t_k+1; 0: the force measured at t_k). The same
    recursion as :class:`ShearFrameBlock`, built by :func:`rths.vrths.frame_recursion` with the
    whole structure's mass on the ground acceleration."""

    name = "silva2020_partition"


BLOCKS = {b.name: b for b in (ShearFrameBlock, Silva2020PartitionBlock)}
