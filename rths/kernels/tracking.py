"""Closed loop for prescribed-displacement tracking: controller + plant, one tick at a time."""

import numpy as np
from numba import njit

from .controllers import controller_step
from .plant import damper_force, plant_advance

STATUS_OK = 0
STATUS_NONFINITE = 1  # a command or plant state became NaN/inf
STATUS_STROKE = 2  # the piston left the stroke limit


@njit(cache=True)
def run_tracking(d, fs, n_sub, P, stroke_limit, c, a, s, dm, force):
    """Track ``d`` through the plant with the controller ``c``/``a`` (model-spec 0 timing).

    Tick k: read d^m_k = x(t_k) and the force, compute d^c_k, hold it while the plant is
    integrated over [t_k, t_k+1).

    Parameters
    ----------
    d : (N,) float64, desired displacement [m].
    fs : float, controller rate [Hz].
    n_sub : int, RK4 sub-steps per tick.
    P : PlantConsts.
    stroke_limit : float, |x| beyond which the run is declared diverged [m].
    c, a : CtrlConsts, CtrlArrays (see :mod:`rths.kernels.controllers`).
    s : (6,) float64, plant state, overwritten (initial state on entry).
    dm, force : (N,) float64, written: measured displacement [m], damper force [N].

    Returns
    -------
    status : int, STATUS_*.
    k_stop : int, number of ticks completed (N when status is OK).
    """
    N = d.shape[0]
    h = 1.0 / (fs * n_sub)
    for k in range(N):
        x = s[3]
        dm[k] = x
        force[k] = damper_force(s[4], s[5], P)
        if not np.isfinite(x) or not np.isfinite(force[k]):
            return STATUS_NONFINITE, k
        if abs(x) > stroke_limit:
            return STATUS_STROKE, k
        dc = controller_step(k, d, x, c, a)
        if not np.isfinite(dc):
            return STATUS_NONFINITE, k
        plant_advance(s, dc, n_sub, h, P)
    return STATUS_OK, N
