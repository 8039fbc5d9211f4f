"""Per-tick tracking controllers (model-spec section 3).

Every controller is one branch of :func:`controller_step`, selected by an integer code, so
that the closed-loop kernels that call it (prescribed tracking now, virtual RTHS later) stay
one cached compiled function each.
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from .inverse_model import im_apply
from .kalman import kf_update

# controller codes (rths.controllers maps the config names to these)
CTRL_NONE = 0
CTRL_IM = 1
CTRL_AEM_AC = 2
CTRL_PROPOSED = 3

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
    """Controller arrays: constants, state (overwritten) and per-tick histories (written)."""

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


@njit(cache=True)
def _fill_regressor(h, dc, k, first):
    # h[j] = dc[first - j], zero before the start
    for j in range(h.shape[0]):
        i = first - j
        h[j] = dc[i] if i >= 0 else 0.0


@njit(cache=True)
def _nominal_output(Cn, z):
    acc = 0.0
    for i in range(z.shape[0]):
        acc += Cn[i] * z[i]
    return acc


@njit(cache=True)
def _nominal_advance(An, Bn, z, z_next, u):
    n = z.shape[0]
    for i in range(n):
        acc = Bn[i] * u
        for j in range(n):
            acc += An[i, j] * z[j]
        z_next[i] = acc
    for i in range(n):
        z[i] = z_next[i]


@njit(cache=True)
def controller_step(k, d, dm_k, c, a):
    """Compute and record the command d^c_k at tick ``k`` (model-spec 3.3 "Per tick").

    Parameters
    ----------
    k : int, tick index.
    d : (N,) float64, desired displacement; entries up to ``k`` are read [m].
    dm_k : float, measured displacement d^m_k = x(t_k) [m].
    c : CtrlConsts.
    a : CtrlArrays, state and histories, updated in place.

    Returns
    -------
    dc_k : float, the command to hold over [t_k, t_k+1) [m].
    """
    if c.code == CTRL_NONE:
        a.dc[k] = d[k]
        return d[k]

    # feedforward: inverse nominal model of d (eq. 18 / 26)
    dff = im_apply(a.im_w, c.L, d, k)
    a.dff[k] = dff
    if c.code == CTRL_IM:
        a.dc[k] = dff
        return dff

    # additive error d^e = d^m - G0 d^c (eq. 2), from the nominal simulator
    de = dm_k - _nominal_output(a.Cn, a.z)
    if c.regressor == REGRESSOR_CAUSAL:
        _fill_regressor(a.h, a.dc, k, k - 1)
        kf_update(a.xhat, a.P, a.h, de, c.R, a.Ph)

    # adaptive term: r = -G0^-1 G0^-1 d, d^a_k = sum_j xhat_j r_{k-j+1} (eqs. 14, 20; sign per spec 3.3)
    r_k = -im_apply(a.im_w, c.L, a.dff, k)
    a.r[k] = r_k
    da = 0.0
    for j in range(c.q):
        i = k - j
        if i < 0:
            break
        da += a.xhat[j] * a.r[i]
    a.da[k] = da

    dfb = 0.0
    if c.code == CTRL_PROPOSED:
        # PI on xi = d - d^m, added to the command (eq. 15, spec 3.4)
        xi = d[k] - dm_k
        a.S[0] += xi * c.integral_step
        dfb = c.kp * xi + c.ki * a.S[0]
    a.dfb[k] = dfb

    dc = dff + da + dfb
    a.dc[k] = dc
    _nominal_advance(a.An, a.Bn, a.z, a.z_next, dc)
    if c.regressor == REGRESSOR_AHEAD:
        _fill_regressor(a.h, a.dc, k, k)
        kf_update(a.xhat, a.P, a.h, de, c.R, a.Ph)
    for j in range(c.q):
        a.xhat_hist[k, j] = a.xhat[j]
    return dc
