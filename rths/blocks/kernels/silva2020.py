"""The RTHS benchmark's transfer system (Silva et al. 2020; :mod:`rths.silva2020`): right-hand side,
RK4 sub-stepping with the command held, and the measured force; the converters' arithmetic
(saturation, quantisation) of the benchmark's A/D and D/A.

States (xv, xv', F, x, x'): servo-valve output and its rate, actuator force (before the
saturation), specimen displacement and velocity. ``P`` is a :class:`Silva2020Consts`.
"""

import math
from typing import NamedTuple

from . import njit
from .lanes import LANE_BLOCK, block_in, block_out, lane_work


class Silva2020Consts(NamedTuple):
    gain: float
    a1b0: float
    a2: float
    b1: float
    b2: float
    a3: float
    m_e: float
    c_e: float
    k_e: float
    f_max: float  # the actuator force saturates at +/- f_max [N]


@njit(cache=True, inline="always")
def saturated_force(F, P):
    return min(max(F, -P.f_max), P.f_max)


@njit(cache=True, inline="always")
def silva2020_rhs(xv, xvd, F, x, v, u, P):
    """Time derivatives of (xv, xv', F, x, x') under the command ``u``."""
    e = P.gain * u - x
    acc = (saturated_force(F, P) - P.c_e * v - P.k_e * x) / P.m_e
    return xvd, P.a1b0 * e - P.b1 * xvd - P.b2 * xv, xv - P.a3 * F - P.a2 * v, v, acc


@njit(cache=True, inline="always")
def silva2020_tick(xv, xvd, F, x, v, u, n_sub, h, P):
    """Advance one tick: ``n_sub`` classical RK4 steps of ``h`` with ``u`` held."""
    for _ in range(n_sub):
        k1 = silva2020_rhs(xv, xvd, F, x, v, u, P)
        k2 = silva2020_rhs(xv + 0.5 * h * k1[0], xvd + 0.5 * h * k1[1], F + 0.5 * h * k1[2], x + 0.5 * h * k1[3],
                           v + 0.5 * h * k1[4], u, P)
        k3 = silva2020_rhs(xv + 0.5 * h * k2[0], xvd + 0.5 * h * k2[1], F + 0.5 * h * k2[2], x + 0.5 * h * k2[3],
                           v + 0.5 * h * k2[4], u, P)
        k4 = silva2020_rhs(xv + h * k3[0], xvd + h * k3[1], F + h * k3[2], x + h * k3[3], v + h * k3[4], u, P)
        c = h / 6.0
        xv += c * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        xvd += c * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        F += c * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        x += c * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
        v += c * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
    return xv, xvd, F, x, v


# ---- ensembles: blocks of LANE_BLOCK lanes, vectorised across lanes (rths.blocks.kernels.lanes) ----

_N_STATE, _N_CONSTS = 5, 10
if Silva2020Consts._fields != ("gain", "a1b0", "a2", "b1", "b2", "a3", "m_e", "c_e", "k_e", "f_max"):
    raise ImportError("Silva2020Consts changed its fields: update _rk4_block (rows by position)")
FULL_BLOCK = lane_work(_N_STATE, _N_CONSTS)
"""Where a lane call's first work row says whether its lanes take :func:`silva2020_block_step`
(1.0) or :func:`silva2020_tick_lanes` (0.0): decided once, on the first tick
(:func:`silva2020_lanes_start`)."""
LANE_WORK = FULL_BLOCK + LANE_BLOCK
"""Values of a work row of :func:`silva2020_tick_lanes` (the block's rows, then the flag's, padded
to a whole row)."""


@njit(cache=True, inline="always", error_model="numpy")
def _rhs_scalars(xv, xvd, F, x, v, u, gain, a1b0, a2, b1, b2, a3, m_e, c_e, k_e, f_max):
    """:func:`silva2020_rhs` operation for operation with the constants as scalars (m_e > 0 by
    validation, so numpy's error model, without the zero-division branch, gives the same numbers)."""
    e = gain * u - x
    acc = (min(max(F, -f_max), f_max) - c_e * v - k_e * x) / m_e
    return xvd, a1b0 * e - b1 * xvd - b2 * xv, xv - a3 * F - a2 * v, v, acc


@njit(cache=True, inline="always", error_model="numpy")
def _rk4_block(S, h):
    """One RK4 sub-step of every lane of a block ``S``, in place: :func:`silva2020_tick`'s."""
    B = LANE_BLOCK
    c = h / 6.0
    for j in range(B):
        xv, xvd, F, x, v = S[j], S[B + j], S[2 * B + j], S[3 * B + j], S[4 * B + j]
        o = 5 * B + j
        gain, a1b0, a2, b1, b2 = S[o], S[o + B], S[o + 2 * B], S[o + 3 * B], S[o + 4 * B]
        a3, m_e, c_e, k_e, f_max = S[o + 5 * B], S[o + 6 * B], S[o + 7 * B], S[o + 8 * B], S[o + 9 * B]
        u = S[15 * B + j]
        p1, q1, r1, s1, t1 = _rhs_scalars(xv, xvd, F, x, v, u, gain, a1b0, a2, b1, b2, a3, m_e, c_e, k_e, f_max)
        p2, q2, r2, s2, t2 = _rhs_scalars(xv + 0.5 * h * p1, xvd + 0.5 * h * q1, F + 0.5 * h * r1, x + 0.5 * h * s1,
                                          v + 0.5 * h * t1, u, gain, a1b0, a2, b1, b2, a3, m_e, c_e, k_e, f_max)
        p3, q3, r3, s3, t3 = _rhs_scalars(xv + 0.5 * h * p2, xvd + 0.5 * h * q2, F + 0.5 * h * r2, x + 0.5 * h * s2,
                                          v + 0.5 * h * t2, u, gain, a1b0, a2, b1, b2, a3, m_e, c_e, k_e, f_max)
        p4, q4, r4, s4, t4 = _rhs_scalars(xv + h * p3, xvd + h * q3, F + h * r3, x + h * s3, v + h * t3, u, gain,
                                          a1b0, a2, b1, b2, a3, m_e, c_e, k_e, f_max)
        S[j] = xv + c * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
        S[B + j] = xvd + c * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
        S[2 * B + j] = F + c * (r1 + 2.0 * r2 + 2.0 * r3 + r4)
        S[3 * B + j] = x + c * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
        S[4 * B + j] = v + c * (t1 + 2.0 * t2 + 2.0 * t3 + t4)


@njit(cache=True, inline="always", error_model="numpy")
def _block_tick(Wb, X, P, dc, alive, base, n, n_sub, h, first):
    block_in(Wb, X, P, dc, base, n, first)
    for _ in range(n_sub):
        _rk4_block(Wb, h)
    block_out(Wb, X, alive, base, n)


# as the ensemble loop: it allocates nothing, so no reference counting
@njit(cache=True, _nrt=False, error_model="numpy")
def silva2020_tick_lanes(X, P, dc, alive, n_sub, h, W, first):
    """:func:`silva2020_tick` for every alive lane of an ensemble, bit-identical to it lane by lane,
    in blocks of ``LANE_BLOCK`` vectorised across lanes (as :func:`rths.blocks.kernels.plant.plant_tick_lanes`).

    X : (M, 5) states, overwritten; P : (M, 10) the lanes' Silva2020Consts; dc, alive : (M,);
    n_sub, h : (M,) each lane's sub-steps and their length (``silva2020.substeps`` may differ
    between the runs of a chunk: a block whose lanes differ takes :func:`silva2020_tick` lane by
    lane); W : (M, LANE_WORK) work (block b uses row b); first : the run's first tick. (One full
    block whose lanes share their sub-steps, the lane loop's usual chunk, takes
    :func:`silva2020_block_step` instead: the block's ``step_lanes`` says which on the first tick.)
    """
    M = X.shape[0]
    for base in range(0, M, LANE_BLOCK):
        n = min(LANE_BLOCK, M - base)
        if _shared_substeps(n_sub, h, base, n):
            _block_tick(W[base // LANE_BLOCK], X, P, dc, alive, base, n, n_sub[base], h[base], first)
            continue
        for m in range(base, base + n):
            if alive[m]:
                X[m, 0], X[m, 1], X[m, 2], X[m, 3], X[m, 4] = silva2020_tick(
                    X[m, 0], X[m, 1], X[m, 2], X[m, 3], X[m, 4], dc[m], n_sub[m], h[m],
                    Silva2020Consts(P[m, 0], P[m, 1], P[m, 2], P[m, 3], P[m, 4], P[m, 5], P[m, 6], P[m, 7],
                                    P[m, 8], P[m, 9]))



@njit(cache=True, inline="always")
def silva2020_lanes_start(X, P, dc, n_sub, h, W):
    """On a lane call's first tick: whether its lanes are one full block sharing their sub-steps,
    into ``W[0, FULL_BLOCK]``; if they are, their states and constants into the block's row.
    Checked once rather than at every tick, that case then takes :func:`silva2020_block_step`."""
    full = X.shape[0] == LANE_BLOCK and _shared_substeps(n_sub, h, 0, LANE_BLOCK)
    W[0, FULL_BLOCK] = 1.0 if full else 0.0
    if full:
        block_in(W[0], X, P, dc, 0, LANE_BLOCK, True)


@njit(cache=True, _nrt=False, error_model="numpy")
def silva2020_block_step(X, dc, alive, Wb, n_sub, h):
    """:func:`silva2020_tick_lanes` for one full block whose lanes share ``n_sub`` and ``h`` (scalars
    here), after :func:`silva2020_lanes_start`: the commands in, the RK4 sub-steps, the states out.
    The same arithmetic; four arrays a call instead of seven, and no check at each tick (the
    benchmark plant's loop 0.839 -> 0.808 ms a run, measured on a hand-edited loop)."""
    for j in range(LANE_BLOCK):
        Wb[(_N_STATE + _N_CONSTS) * LANE_BLOCK + j] = dc[j]
    for _ in range(n_sub):
        _rk4_block(Wb, h)
    block_out(Wb, X, alive, 0, LANE_BLOCK)

@njit(cache=True, inline="always")
def _shared_substeps(n_sub, h, base, n):
    for m in range(base, base + n):
        if n_sub[m] != n_sub[base] or h[m] != h[base]:
            return False
    return True


@njit(cache=True, inline="always")
def specimen_force(F, x, v, P):
    """f = m_e x'' + c_e x' + k_e x, x'' from the specimen's equation (so f equals the saturated
    actuator force up to round-off)."""
    acc = (saturated_force(F, P) - P.c_e * v - P.k_e * x) / P.m_e
    return P.m_e * acc + P.c_e * v + P.k_e * x


@njit(cache=True, inline="always")
def convert(v, limit, quantum):
    """An A/D or D/A converter: saturation at +/- ``limit`` (inf: none), then rounding to the
    nearest multiple of ``quantum`` (0: none), halves away from zero (MATLAB's and Simulink's round)."""
    v = min(max(v, -limit), limit)
    if quantum > 0.0:
        r = abs(v) / quantum
        n = math.floor(r)
        if r - n >= 0.5:  # exact (floor(r + 0.5) would round 0.49999999999999994 up)
            n += 1.0
        v = math.copysign(n * quantum, v)
    return v
