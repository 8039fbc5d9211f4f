"""Open-loop plant runs: an input evaluated continuously inside the sub-steps, or held.

The identification test (model-spec 5.1) drives the plant with the chirp itself, not with a
held sample of it. The input is given at every RK4 stage time: ``u_fine[j]`` is the command at
``t = j * h / 2`` with ``h = 1 / (fs * n_sub)``, so sub-step ``i`` reads ``u_fine[2i]``
(start), ``u_fine[2i+1]`` (midpoint) and ``u_fine[2i+2]`` (end).

A held input (a zero-order hold of the samples) is the composed loop with the ``none``
controller (:func:`rths.identification.run_identification_test`), for any plant block.
"""

import numpy as np

from ...status import LoopStatus
from . import njit
from .plant import damper_force, rk4_substep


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
    status, k_stop : a :class:`rths.status.LoopStatus` and the tick the run stopped at (N when it
    did not), as the composed loop returns them (:func:`rths.blocks.compose.composed_loop`).
    """
    N = dm.shape[0]
    h = 1.0 / (fs * n_sub)
    qp, xv, pL, x, v, E = s[0], s[1], s[2], s[3], s[4], s[5]
    for k in range(N):
        dm[k] = x
        force[k] = damper_force(v, E, P)
        if not np.isfinite(x) or not np.isfinite(force[k]):
            return LoopStatus.NONFINITE, k
        if abs(x) > stroke_limit:
            return LoopStatus.STROKE_LIMIT, k
        for i in range(n_sub):
            j = 2 * (k * n_sub + i)
            qp, xv, pL, x, v, E = rk4_substep(qp, xv, pL, x, v, E, u_fine[j], u_fine[j + 1], u_fine[j + 2], h, P)
    s[0], s[1], s[2], s[3], s[4], s[5] = qp, xv, pL, x, v, E
    return LoopStatus.OK, N

