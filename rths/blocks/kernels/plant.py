"""Servo-hydraulic actuator (Zhao et al.) + Bouc-Wen MR damper: model-spec sections 1-2.

State vector ``s`` (float64, length 6), SI units::

    s[0] q_p   pilot-stage flow          [m^3/s]      eq. A2
    s[1] x_v   main-spool position       [m]          eq. A3
    s[2] p_L   load pressure             [Pa]         eq. A5
    s[3] x     piston displacement = d^m [m]          eq. A6
    s[4] v     piston velocity           [m/s]        eq. A6
    s[5] E_v   Bouc-Wen variable         [-]          section 2.1

The command ``x_c`` is held constant (ZOH) over a controller tick; the tick is integrated
with ``n_sub`` fixed RK4 sub-steps. ``P`` is a :class:`rths.plant.PlantConsts`.
"""

import numpy as np

from ...plant import PlantConsts
from . import njit
from .lanes import LANE_BLOCK, block_in, block_out, lane_work


@njit(cache=True, inline="always")
def damper_force(v, E, P):
    """MR-damper force f = zeta(i) E_v + lambda(i) v (eq. A7) [N]."""
    return P.zeta * E + P.lam * v


@njit(cache=True)
def bouc_wen_rate(v, E, P):
    """dE_v/dt = C v - beta v |E|^n - gamma |v| |E|^(n-1) E (model-spec 2.1)."""
    aE = abs(E)
    if P.n_bw == 2.0:
        aEn1 = aE  # the default n = 2: skip pow()
    else:
        aEn1 = aE ** (P.n_bw - 1.0)
    return P.C_bw * v - P.beta * v * aEn1 * aE - P.gamma * abs(v) * aEn1 * E


@njit(cache=True)
def plant_derivs(qp, xv, pL, x, v, E, xc, P):
    """Right-hand side of eqs. A1-A7 for a held command ``xc`` [m]."""
    # A1: servo controller; xc is held, so d/dt(xc - x) = -v inside the tick.
    u_sv = P.gp_cf * (xc - x) - P.gd_cf * v
    # A2: pilot stage
    dqp = (P.K_vp * (u_sv - P.K3 * xv) - qp) / P.tau_vp
    # A3: main spool, with hard stops at +/- x_vmax
    dxv = qp / P.A_v
    if (xv >= P.x_vmax and dxv > 0.0) or (xv <= -P.x_vmax and dxv < 0.0):
        dxv = 0.0
    # A4: orifice flow; flow drops when p_L has the sign of the spool opening
    sg = 1.0 if xv > 0.0 else (-1.0 if xv < 0.0 else 0.0)
    arg = 1.0 - sg * pL / P.p_s
    if arg < 0.0:
        arg = 0.0
    QL = P.K_v * (xv / P.x_vmax) * np.sqrt(arg)
    # A5: continuity with the natural velocity feedback A*v
    dpL = (QL - P.A * v - P.C_l * pL) / P.K_a
    # A6-A7: piston, load and MR damper
    f = P.zeta * E + P.lam * v
    dv = (P.A * pL - f - P.c_p * v) / P.m
    dE = bouc_wen_rate(v, E, P)
    return dqp, dxv, dpL, v, dv, dE


@njit(cache=True, inline="always")
def rk4_substep(qp, xv, pL, x, v, E, u0, um, u1, h, P):
    """One classical RK4 step of ``h`` seconds; the command is ``u0``, ``um``, ``u1`` at the
    step's start, midpoint and end (all equal for a held command). Returns the new state."""
    hh = 0.5 * h
    a0, a1, a2, a3, a4, a5 = plant_derivs(qp, xv, pL, x, v, E, u0, P)
    b0, b1, b2, b3, b4, b5 = plant_derivs(
        qp + hh * a0, xv + hh * a1, pL + hh * a2, x + hh * a3, v + hh * a4, E + hh * a5, um, P
    )
    c0, c1, c2, c3, c4, c5 = plant_derivs(
        qp + hh * b0, xv + hh * b1, pL + hh * b2, x + hh * b3, v + hh * b4, E + hh * b5, um, P
    )
    d0, d1, d2, d3, d4, d5 = plant_derivs(
        qp + h * c0, xv + h * c1, pL + h * c2, x + h * c3, v + h * c4, E + h * c5, u1, P
    )
    h6 = h / 6.0
    qp += h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
    xv += h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
    pL += h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
    x += h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
    v += h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
    E += h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
    # the spool cannot pass its stops
    if xv > P.x_vmax:
        xv = P.x_vmax
    elif xv < -P.x_vmax:
        xv = -P.x_vmax
    return qp, xv, pL, x, v, E


@njit(cache=True, inline="always")
def plant_tick(qp, xv, pL, x, v, E, xc, n_sub, h, P):
    """The state after ``n_sub`` RK4 steps of ``h`` seconds under the held command ``xc``."""
    for _ in range(n_sub):
        qp, xv, pL, x, v, E = rk4_substep(qp, xv, pL, x, v, E, xc, xc, xc, h, P)
    return qp, xv, pL, x, v, E


@njit(cache=True, inline="always")
def plant_advance(s, xc, n_sub, h, P):
    """Integrate the plant state ``s`` in place over ``n_sub`` RK4 steps of ``h`` seconds.

    Parameters
    ----------
    s : (6,) float64, state (see module docstring), overwritten.
    xc : float, command held over the interval [m].
    n_sub : int, number of RK4 sub-steps.
    h : float, sub-step [s] (tick length / n_sub).
    P : PlantConsts.
    """
    s[0], s[1], s[2], s[3], s[4], s[5] = plant_tick(s[0], s[1], s[2], s[3], s[4], s[5], xc, n_sub, h, P)


@njit(cache=True, inline="always")
def _consts_of_lane(P, m):
    """Lane m's PlantConsts from the stacked (M, 20) array of an ensemble."""
    return PlantConsts(P[m, 0], P[m, 1], P[m, 2], P[m, 3], P[m, 4], P[m, 5], P[m, 6], P[m, 7], P[m, 8], P[m, 9],
                       P[m, 10], P[m, 11], P[m, 12], P[m, 13], P[m, 14], P[m, 15], P[m, 16], P[m, 17], P[m, 18],
                       P[m, 19])


# ---- ensembles: blocks of LANE_BLOCK lanes, structure of arrays, vectorised across lanes ----

_N_STATE, _N_CONSTS = 6, 20
_ROW_XC = _N_STATE + _N_CONSTS  # the block's rows (rths.blocks.kernels.lanes): 6 states, 20 constants, the command
LANE_WORK = lane_work(_N_STATE, _N_CONSTS)
"""Values of a work row of :func:`plant_tick_lanes`."""
# _rk4_block reads the constants' rows by position, and plant_tick_lanes tests n_bw by position
_CONSTS_ORDER = ("gp_cf", "gd_cf", "x_vmax", "K_vp", "tau_vp", "A_v", "K3", "K_v", "p_s", "C_l", "K_a", "A", "m", "c_p",
                 "C_bw", "beta", "gamma", "n_bw", "zeta", "lam")
if PlantConsts._fields != _CONSTS_ORDER:
    raise ImportError("PlantConsts changed its fields: update _rk4_block and plant_tick_lanes (rows by position)")
_N_BW = _CONSTS_ORDER.index("n_bw")


@njit(cache=True, inline="always", error_model="numpy")
def _derivs_n2(qp, xv, pL, x, v, E, xc, gp_cf, gd_cf, x_vmax, K_vp, tau_vp, A_v, K3, K_v, p_s, C_l, K_a, A, m,
               c_p, C_bw, beta, gamma, zeta, lam):
    """:func:`plant_derivs` for the Bouc-Wen exponent n = 2, operation for operation, with the
    constants as scalars: branch-free once compiled (selects), so that LLVM vectorises it across
    lanes. The divisors are positive by validation, so numpy's error model (no zero-division
    check, which would be a branch) gives the same numbers. tests/test_plant.py compares it with
    :func:`plant_derivs` bit for bit."""
    u_sv = gp_cf * (xc - x) - gd_cf * v
    dqp = (K_vp * (u_sv - K3 * xv) - qp) / tau_vp
    dxv = qp / A_v
    if (xv >= x_vmax and dxv > 0.0) or (xv <= -x_vmax and dxv < 0.0):
        dxv = 0.0
    sg = 1.0 if xv > 0.0 else (-1.0 if xv < 0.0 else 0.0)
    arg = 1.0 - sg * pL / p_s
    if arg < 0.0:
        arg = 0.0
    QL = K_v * (xv / x_vmax) * np.sqrt(arg)
    dpL = (QL - A * v - C_l * pL) / K_a
    f = zeta * E + lam * v
    dv = (A * pL - f - c_p * v) / m
    aE = abs(E)
    dE = C_bw * v - beta * v * aE * aE - gamma * abs(v) * aE * E
    return dqp, dxv, dpL, v, dv, dE


@njit(cache=True, error_model="numpy")
def _rk4_block(S, h):
    """One RK4 sub-step of every lane of a block ``S`` (row r of lane j at ``S[r * LANE_BLOCK + j]``,
    rows as :data:`_ROW_XC` says), in place: :func:`rk4_substep` with a held command and n = 2."""
    hh = 0.5 * h
    h6 = h / 6.0
    B = LANE_BLOCK
    for j in range(B):
        qp, xv, pL, x, v, E = S[j], S[B + j], S[2 * B + j], S[3 * B + j], S[4 * B + j], S[5 * B + j]
        c = 6 * B + j
        gp_cf, gd_cf, x_vmax, K_vp, tau_vp = S[c], S[c + B], S[c + 2 * B], S[c + 3 * B], S[c + 4 * B]
        A_v, K3, K_v, p_s, C_l = S[c + 5 * B], S[c + 6 * B], S[c + 7 * B], S[c + 8 * B], S[c + 9 * B]
        K_a, A, m, c_p, C_bw = S[c + 10 * B], S[c + 11 * B], S[c + 12 * B], S[c + 13 * B], S[c + 14 * B]
        beta, gamma, zeta, lam = S[c + 15 * B], S[c + 16 * B], S[c + 18 * B], S[c + 19 * B]
        xc = S[_ROW_XC * B + j]
        a0, a1, a2, a3, a4, a5 = _derivs_n2(qp, xv, pL, x, v, E, xc, gp_cf, gd_cf, x_vmax, K_vp, tau_vp, A_v, K3,
                                            K_v, p_s, C_l, K_a, A, m, c_p, C_bw, beta, gamma, zeta, lam)
        b0, b1, b2, b3, b4, b5 = _derivs_n2(qp + hh * a0, xv + hh * a1, pL + hh * a2, x + hh * a3, v + hh * a4,
                                            E + hh * a5, xc, gp_cf, gd_cf, x_vmax, K_vp, tau_vp, A_v, K3, K_v, p_s,
                                            C_l, K_a, A, m, c_p, C_bw, beta, gamma, zeta, lam)
        c0, c1, c2, c3, c4, c5 = _derivs_n2(qp + hh * b0, xv + hh * b1, pL + hh * b2, x + hh * b3, v + hh * b4,
                                            E + hh * b5, xc, gp_cf, gd_cf, x_vmax, K_vp, tau_vp, A_v, K3, K_v, p_s,
                                            C_l, K_a, A, m, c_p, C_bw, beta, gamma, zeta, lam)
        d0, d1, d2, d3, d4, d5 = _derivs_n2(qp + h * c0, xv + h * c1, pL + h * c2, x + h * c3, v + h * c4,
                                            E + h * c5, xc, gp_cf, gd_cf, x_vmax, K_vp, tau_vp, A_v, K3, K_v, p_s,
                                            C_l, K_a, A, m, c_p, C_bw, beta, gamma, zeta, lam)
        qp += h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
        xv += h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
        pL += h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
        x += h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
        v += h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
        E += h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
        xv = x_vmax if xv > x_vmax else (-x_vmax if xv < -x_vmax else xv)  # the spool's stops
        S[j], S[B + j], S[2 * B + j], S[3 * B + j], S[4 * B + j], S[5 * B + j] = qp, xv, pL, x, v, E


@njit(cache=True, _nrt=False)  # as the ensemble loop: it allocates nothing, so no reference counting
def plant_tick_lanes(X, P, dc, alive, n_sub, h, W, first):
    """:func:`plant_tick` for every alive lane of an ensemble, bit-identical to it lane by lane.

    Lanes go in blocks of ``LANE_BLOCK``, each copied into ``W`` as a structure of arrays so
    that LLVM vectorises the RK4 sub-step across the block's lanes (one lane is a dependent chain;
    eight side by side fill the SIMD lanes and the pipeline). A short block is padded with its
    first lane; lanes that are not alive are computed but not stored. A lane whose Bouc-Wen
    exponent is not 2 (a ``pow``, which does not vectorise) takes :func:`plant_tick` itself.
    The constants are copied in on the first tick only: block b keeps its own in ``W[b]``.

    Parameters
    ----------
    X : (M, 6) lane states (q_p, x_v, p_L, x, v, E_v), overwritten.
    P : (M, 20) the lanes' PlantConsts, stacked.
    dc : (M,) commands held over the tick; alive : (M,) bool, lanes still running.
    n_sub, h : sub-steps per tick and their length [s] (the same for every lane).
    W : (M, LANE_WORK) work, one row per lane (block b uses row b).
    first : bool, the first tick of the run (the blocks' constants are copied in).
    """
    M = X.shape[0]
    B = LANE_BLOCK
    if M == B and _bouc_wen_n2(P, 0, B):
        # one full block, the lane loop's usual chunk: its sizes known when compiled (the same
        # arithmetic, fewer instructions around it)
        _block_tick(W[0], X, P, dc, alive, 0, B, n_sub, h, first)
        return
    for base in range(0, M, B):
        n = min(B, M - base)
        if not _bouc_wen_n2(P, base, n):
            for m in range(base, base + n):
                if alive[m]:
                    X[m, 0], X[m, 1], X[m, 2], X[m, 3], X[m, 4], X[m, 5] = plant_tick(
                        X[m, 0], X[m, 1], X[m, 2], X[m, 3], X[m, 4], X[m, 5], dc[m], n_sub, h, _consts_of_lane(P, m))
            continue
        _block_tick(W[base // B], X, P, dc, alive, base, n, n_sub, h, first)


@njit(cache=True, inline="always")
def _bouc_wen_n2(P, base, n):
    for j in range(n):
        if P[base + j, _N_BW] != 2.0:
            return False
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _block_tick(Wb, X, P, dc, alive, base, n, n_sub, h, first):
    block_in(Wb, X, P, dc, base, n, first)
    for _ in range(n_sub):
        _rk4_block(Wb, h)
    block_out(Wb, X, alive, base, n)
