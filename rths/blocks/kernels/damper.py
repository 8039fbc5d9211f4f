"""The Bouc-Wen variable of the MR damper along a measured displacement history (damper fitting).

The damper model is the plant's (:func:`rths.blocks.kernels.plant.bouc_wen_rate`, model-spec 2.1); the
path between two samples is the straight increment, integrated by
:func:`rths.blocks.kernels.frame.bouc_wen_advance` (RK4 sub-steps at the constant velocity of the
increment), as the reference structure does. Bouc-Wen is rate independent, so this is exact path
integration of dE/dx = C - beta |E|^n - gamma sgn(dx) |E|^(n-1) E up to the RK4 error.
"""

from . import njit
from .frame import bouc_wen_advance


@njit(cache=True)
def bouc_wen_path(x, fs, n_sub, P, E0, E_out):
    """E_out[k] = E_v at sample k of the displacement ``x`` (sampled at ``fs``), from E0 at k = 0.

    Parameters
    ----------
    x : (N,) float64, displacement [m].
    fs : float, sample rate [Hz]; n_sub : int, RK4 steps per sample.
    P : PlantConsts (only C_bw, beta, gamma, n_bw are read).
    E0 : float, E_v at the first sample; E_out : (N,) float64, written.
    """
    N = x.shape[0]
    dt = 1.0 / fs
    E = E0
    if N > 0:
        E_out[0] = E
    for k in range(1, N):
        E = bouc_wen_advance(E, (x[k] - x[k - 1]) * fs, dt, n_sub, P)
        E_out[k] = E
