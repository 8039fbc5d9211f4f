"""Open-loop plant runs with an input evaluated continuously inside the sub-steps.

The identification test (model-spec 5.1) drives the plant with the chirp itself, not with a
held sample of it. The input is given at every RK4 stage time: ``u_fine[j]`` is the command at
``t = j * h / 2`` with ``h = 1 / (fs * n_sub)``, so sub-step ``i`` reads ``u_fine[2i]``
(start), ``u_fine[2i+1]`` (midpoint) and ``u_fine[2i+2]`` (end).
"""

import numpy as np
from numba import njit

from .plant import damper_force, plant_derivs
from .tracking import STATUS_NONFINITE, STATUS_OK, STATUS_STROKE


@njit(cache=True)
def run_open_loop(u_fine, fs, n_sub, P, stroke_limit, s, dm, force):
    """Integrate the plant under a time-varying command; sample d^m and the force at t_k.

    Parameters
    ----------
    u_fine : (2 * n_sub * N + 1,) float64, command at every half sub-step [m].
    fs : float, sampling rate of the outputs [Hz].
    n_sub : int, RK4 sub-steps per sample.
    P : PlantConsts.
    stroke_limit : float [m].
    s : (6,) float64, plant state, overwritten.
    dm, force : (N,) float64, written: x(t_k) [m] and damper force at t_k [N].

    Returns
    -------
    status, k_stop : as :func:`rths.kernels.tracking.run_tracking`.
    """
    N = dm.shape[0]
    h = 1.0 / (fs * n_sub)
    hh = 0.5 * h
    h6 = h / 6.0
    qp, xv, pL, x, v, E = s[0], s[1], s[2], s[3], s[4], s[5]
    for k in range(N):
        dm[k] = x
        force[k] = damper_force(v, E, P)
        if not np.isfinite(x) or not np.isfinite(force[k]):
            return STATUS_NONFINITE, k
        if abs(x) > stroke_limit:
            return STATUS_STROKE, k
        for i in range(n_sub):
            j = 2 * (k * n_sub + i)
            u0, um, u1 = u_fine[j], u_fine[j + 1], u_fine[j + 2]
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
            qp += h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0)
            xv += h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1)
            pL += h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2)
            x += h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3)
            v += h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4)
            E += h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5)
            if xv > P.x_vmax:
                xv = P.x_vmax
            elif xv < -P.x_vmax:
                xv = -P.x_vmax
    s[0], s[1], s[2], s[3], s[4], s[5] = qp, xv, pL, x, v, E
    return STATUS_OK, N
