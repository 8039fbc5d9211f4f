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


@njit(cache=True)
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


# the same right-hand side, inlined into the lane loop (the same source, so the same arithmetic)
_derivs_inline = njit(cache=True, inline="always")(getattr(plant_derivs, "py_func", plant_derivs))  # plain under NUMBA_DISABLE_JIT


@njit(cache=True, inline="always")
def _middle_stage(X, P, dc, alive, W, step):
    """RK4's stage 2 or 3 across the lanes: k = f(X + previous step * previous k), the sum
    W[:, 1] += 2 k, the next stage's argument W[:, 0] = X + step * k."""
    for m in range(X.shape[0]):
        if alive[m]:
            Pm = _consts_of_lane(P, m)
            k0, k1, k2, k3, k4, k5 = _derivs_inline(W[m, 0, 0], W[m, 0, 1], W[m, 0, 2], W[m, 0, 3], W[m, 0, 4],
                                                    W[m, 0, 5], dc[m], Pm)
            W[m, 1, 0] = W[m, 1, 0] + 2.0 * k0
            W[m, 1, 1] = W[m, 1, 1] + 2.0 * k1
            W[m, 1, 2] = W[m, 1, 2] + 2.0 * k2
            W[m, 1, 3] = W[m, 1, 3] + 2.0 * k3
            W[m, 1, 4] = W[m, 1, 4] + 2.0 * k4
            W[m, 1, 5] = W[m, 1, 5] + 2.0 * k5
            W[m, 0, 0] = X[m, 0] + step * k0
            W[m, 0, 1] = X[m, 1] + step * k1
            W[m, 0, 2] = X[m, 2] + step * k2
            W[m, 0, 3] = X[m, 3] + step * k3
            W[m, 0, 4] = X[m, 4] + step * k4
            W[m, 0, 5] = X[m, 5] + step * k5


@njit(cache=True)
def plant_tick_lanes(X, P, dc, alive, n_sub, h, W):
    """:func:`plant_tick` for every alive lane of an ensemble, stage by stage across the lanes.

    Each lane's arithmetic is :func:`rk4_substep`'s, operation for operation (so the results are
    bit-identical); what changes is the order across lanes: stage 1 of every lane, then stage 2
    ..., so that independent lanes fill the pipeline that one lane's dependent chain leaves idle.

    Parameters
    ----------
    X : (M, 6) lane states (q_p, x_v, p_L, x, v, E_v), overwritten.
    P : (M, 20) the lanes' PlantConsts, stacked.
    dc : (M,) commands held over the tick; alive : (M,) bool, lanes still running.
    n_sub, h : sub-steps per tick and their length [s] (the same for every lane).
    W : (M, 2, 6) work: the stage arguments and the RK4 sums of each lane.
    """
    M = X.shape[0]
    hh = 0.5 * h
    h6 = h / 6.0
    for _ in range(n_sub):
        for m in range(M):
            if alive[m]:
                Pm = _consts_of_lane(P, m)
                a0, a1, a2, a3, a4, a5 = _derivs_inline(X[m, 0], X[m, 1], X[m, 2], X[m, 3], X[m, 4], X[m, 5], dc[m], Pm)
                W[m, 1, 0], W[m, 1, 1], W[m, 1, 2], W[m, 1, 3], W[m, 1, 4], W[m, 1, 5] = a0, a1, a2, a3, a4, a5
                W[m, 0, 0] = X[m, 0] + hh * a0
                W[m, 0, 1] = X[m, 1] + hh * a1
                W[m, 0, 2] = X[m, 2] + hh * a2
                W[m, 0, 3] = X[m, 3] + hh * a3
                W[m, 0, 4] = X[m, 4] + hh * a4
                W[m, 0, 5] = X[m, 5] + hh * a5
        _middle_stage(X, P, dc, alive, W, hh)
        _middle_stage(X, P, dc, alive, W, h)
        for m in range(M):
            if alive[m]:
                Pm = _consts_of_lane(P, m)
                d0, d1, d2, d3, d4, d5 = _derivs_inline(W[m, 0, 0], W[m, 0, 1], W[m, 0, 2], W[m, 0, 3], W[m, 0, 4], W[m, 0, 5], dc[m], Pm)
                X[m, 0] += h6 * (W[m, 1, 0] + d0)
                X[m, 1] += h6 * (W[m, 1, 1] + d1)
                X[m, 2] += h6 * (W[m, 1, 2] + d2)
                X[m, 3] += h6 * (W[m, 1, 3] + d3)
                X[m, 4] += h6 * (W[m, 1, 4] + d4)
                X[m, 5] += h6 * (W[m, 1, 5] + d5)
                if X[m, 1] > Pm.x_vmax:
                    X[m, 1] = Pm.x_vmax
                elif X[m, 1] < -Pm.x_vmax:
                    X[m, 1] = -Pm.x_vmax
