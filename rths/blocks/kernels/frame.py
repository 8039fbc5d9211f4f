"""Linear frames stepped at the controller rate (model-spec 4.4): NS and reference structure.

Both integrators are written as one linear recursion on a state vector ``y``::

    y_{k+1} = Phi y_k + Psi y_{k-1} + g_a a_g,k + g_f f_k

* central difference: y = x (floor displacements), Psi != 0 (x_{k-1});
* exact ZOH state space: y = [x; x'], Psi = 0, a_g and f held over the step.

:mod:`rths.vrths` builds Phi, Psi, g_a, g_f. The force f_k is the damper force at t_k (for
the NS the force measured on the physical substructure), so the step is explicit.
"""

import numpy as np

from ...status import LoopStatus
from . import njit
from .plant import bouc_wen_rate, damper_force


@njit(cache=True, inline="always")
def frame_step(Phi, Psi, ga, gf, y, y_prev, y_next, a_g, f):
    """Advance the frame one tick in place: ``y_prev <- y``, ``y <- y_{k+1}``."""
    m = y.shape[0]
    for i in range(m):
        acc = ga[i] * a_g + gf[i] * f
        for j in range(m):
            acc += Phi[i, j] * y[j] + Psi[i, j] * y_prev[j]
        y_next[i] = acc
    for i in range(m):
        y_prev[i] = y[i]
        y[i] = y_next[i]


@njit(cache=True, inline="always")
def bouc_wen_advance(E, v, dt, n_sub, P):
    """Integrate E_v over ``dt`` at a constant velocity ``v`` (RK4, ``n_sub`` steps).

    Bouc-Wen is rate independent, so this is exact path integration over a straight
    displacement increment ``v * dt``.
    """
    h = dt / n_sub
    for _ in range(n_sub):
        k1 = bouc_wen_rate(v, E, P)
        k2 = bouc_wen_rate(v, E + 0.5 * h * k1, P)
        k3 = bouc_wen_rate(v, E + 0.5 * h * k2, P)
        k4 = bouc_wen_rate(v, E + h * k3, P)
        E += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return E


@njit(cache=True)
def run_reference(ag, fs, n_sub, P, vel_index, bound, Phi, Psi, ga, gf, y, y_prev, y_next, floors, force):
    """The reference structure: the frame with the damper model driven by its own floor 1.

    Parameters
    ----------
    ag : (N,) ground acceleration at t_k [m/s^2].
    fs : controller rate [Hz]; n_sub : RK4 steps of the damper variable per tick.
    P : PlantConsts (its damper constants are used; zeta = lambda = 0 removes the damper).
    vel_index : index of floor 1's velocity in y (ZOH), or -1 for a backward difference (CDM).
    bound : |floor displacement| beyond this is a divergence [m].
    Phi, Psi, ga, gf : the recursion (module docstring); y, y_prev, y_next : state, overwritten.
    floors : (N, n) written, floor displacements at t_k [m]; force : (N,) written, damper force [N].

    Returns
    -------
    status, k_stop.
    """
    N = ag.shape[0]
    n = floors.shape[1]
    dt = 1.0 / fs
    E = 0.0
    x1_prev = y_prev[0]
    for k in range(N):
        x1 = y[0]
        v_mean = (x1 - x1_prev) * fs  # floor-1 velocity over [t_k-1, t_k]
        E = bouc_wen_advance(E, v_mean, dt, n_sub, P)
        v1 = y[vel_index] if vel_index >= 0 else v_mean
        f = damper_force(v1, E, P)
        force[k] = f
        for i in range(n):
            floors[k, i] = y[i]
            if not np.isfinite(y[i]):
                return LoopStatus.NONFINITE, k
            if abs(y[i]) > bound:
                return LoopStatus.BOUND, k
        x1_prev = x1
        frame_step(Phi, Psi, ga, gf, y, y_prev, y_next, ag[k], f)
    return LoopStatus.OK, N
