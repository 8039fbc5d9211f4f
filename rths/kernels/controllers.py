"""Tracking controllers (model-spec section 3): codes, kernel arguments and leaf helpers.

The per-tick controller logic itself is written out in the closed-loop kernel
(:func:`rths.kernels.tracking.run_tracking`), one branch per controller code. It is not a
function of its own on purpose: numba increments and decrements the reference count of
every array handed to a function at every call (atomic operations), and a per-tick function
taking the controller's ~17 arrays cost about 190 ns per tick, more than the whole
controller's arithmetic (measured; see README, "Benchmark"). Leaf helpers with one to four
arrays, like the ones here, cost nothing measurable once inlined.
"""

from typing import NamedTuple

import numpy as np
from numba import njit


# controller codes (rths.controllers maps the config names to these)
CTRL_NONE = 0
CTRL_IM = 1
CTRL_AEM_AC = 2
CTRL_PROPOSED = 3
CTRL_PE = 4  # polynomial extrapolation: like IM, a fixed FIR on d (weights from rths.controllers)
CTRL_KFADC = 5  # KF-ADC: an FIR on d whose taps a Kalman filter estimates from d^c and d^m

# regressor timing of the additive-error Kalman filter (model-spec 3.3)
REGRESSOR_AHEAD = 0  # h_k = [dc_k .. dc_{k-q+1}], update after dc_k (the paper's eq. 19)
REGRESSOR_CAUSAL = 1  # h_k = [dc_{k-1} .. dc_{k-q}], update before dc_k


class CtrlConsts(NamedTuple):
    """Scalar controller settings passed to the kernels."""

    code: int  # CTRL_*
    L: int  # inverse-model tap spacing [ticks]
    q: int  # additive-error FIR length
    R: float  # KF measurement-noise variance [m^2]
    regressor: int  # REGRESSOR_*
    kp: float  # PI proportional gain [-]
    ki: float  # PI integral gain [1/s for the dt form, per tick for the raw form]
    integral_step: float  # dt for S_k = S_k-1 + xi dt, 1.0 for the raw sum


class CtrlArrays(NamedTuple):
    """Controller arrays: constants, state (overwritten) and per-tick histories (written).

    A kernel unpacks these once, before its tick loop (see the module docstring).
    """

    im_w: np.ndarray  # (n+1,) inverse-model weights
    An: np.ndarray  # (n, n) ZOH nominal model
    Bn: np.ndarray  # (n,)
    Cn: np.ndarray  # (n,)
    z: np.ndarray  # (n,) nominal-model state
    z_next: np.ndarray  # (n,) work
    xhat: np.ndarray  # (q,) error-model estimate
    P: np.ndarray  # (q, q) KF covariance
    h: np.ndarray  # (q,) work: regressor
    Ph: np.ndarray  # (q,) work
    S: np.ndarray  # (1,) PI integral state
    dc: np.ndarray  # (N,) total command history
    dff: np.ndarray  # (N,) feedforward history (IM of d)
    r: np.ndarray  # (N,) r = -IM(dff) history
    da: np.ndarray  # (N,) adaptive term history
    dfb: np.ndarray  # (N,) feedback term history
    xhat_hist: np.ndarray  # (N, q) estimate after tick k


@njit(cache=True, inline="always")
def _fill_regressor(h, dc, first):
    # h[j] = dc[first - j], zero before the start
    for j in range(h.shape[0]):
        i = first - j
        h[j] = dc[i] if i >= 0 else 0.0


@njit(cache=True, inline="always")
def _nominal_output(Cn, z):
    acc = 0.0
    for i in range(z.shape[0]):
        acc += Cn[i] * z[i]
    return acc


@njit(cache=True, inline="always")
def _nominal_advance(An, Bn, z, z_next, u):
    n = z.shape[0]
    for i in range(n):
        acc = Bn[i] * u
        for j in range(n):
            acc += An[i, j] * z[j]
        z_next[i] = acc
    for i in range(n):
        z[i] = z_next[i]
