"""Closed loop for prescribed-displacement tracking: controller + plant, one tick at a time."""

import numpy as np
from numba import njit

from .controllers import (CTRL_IM, CTRL_NONE, CTRL_PROPOSED, REGRESSOR_AHEAD, REGRESSOR_CAUSAL,
                          _fill_regressor, _nominal_advance, _nominal_output)
from .inverse_model import im_apply
from .kalman import kf_update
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
    # unpacked once: see rths.kernels.controllers on why the controller is written out here
    im_w, An, Bn, Cn, z, z_next = a.im_w, a.An, a.Bn, a.Cn, a.z, a.z_next
    xhat, Pk, hreg, Ph, S = a.xhat, a.P, a.h, a.Ph, a.S
    dc_hist, dff_hist, r_hist, da_hist, dfb_hist, xhat_hist = a.dc, a.dff, a.r, a.da, a.dfb, a.xhat_hist
    for k in range(N):
        # 1. sensor: d^m_k = x(t_k) responds to commands up to d^c_{k-1} (model-spec 0)
        x = s[3]
        dm[k] = x
        force[k] = damper_force(s[4], s[5], P)
        if not np.isfinite(x) or not np.isfinite(force[k]):
            return STATUS_NONFINITE, k
        if abs(x) > stroke_limit:
            return STATUS_STROKE, k

        # 2. controller (model-spec 3.3 "Per tick")
        dc = d[k]
        if c.code != CTRL_NONE:
            # feedforward: inverse nominal model of d (eqs. 18, 26)
            dff = im_apply(im_w, c.L, d, k)
            dff_hist[k] = dff
            dc = dff
            if c.code != CTRL_IM:
                # additive error d^e = d^m - G0 d^c (eq. 2), from the nominal simulator
                de = x - _nominal_output(Cn, z)
                if c.regressor == REGRESSOR_CAUSAL:
                    _fill_regressor(hreg, dc_hist, k - 1)
                    kf_update(xhat, Pk, hreg, de, c.R, Ph)
                # adaptive term: r = -G0^-1 G0^-1 d, d^a_k = sum_j xhat_j r_{k-j+1}
                # (eqs. 14, 20; sign per model-spec 3.3)
                r_hist[k] = -im_apply(im_w, c.L, dff_hist, k)
                da = 0.0
                for j in range(min(c.q, k + 1)):
                    da += xhat[j] * r_hist[k - j]
                da_hist[k] = da
                dfb = 0.0
                if c.code == CTRL_PROPOSED:
                    # PI on xi = d - d^m, added to the command (eq. 15, model-spec 3.4)
                    xi = d[k] - x
                    S[0] += xi * c.integral_step
                    dfb = c.kp * xi + c.ki * S[0]
                dfb_hist[k] = dfb
                dc = dff + da + dfb
                dc_hist[k] = dc
                _nominal_advance(An, Bn, z, z_next, dc)
                if c.regressor == REGRESSOR_AHEAD:
                    # the paper's eq. 19: H_k = [dc_k .. dc_{k-q+1}]; xhat used from k+1 on
                    _fill_regressor(hreg, dc_hist, k)
                    kf_update(xhat, Pk, hreg, de, c.R, Ph)
                for j in range(c.q):
                    xhat_hist[k, j] = xhat[j]
        dc_hist[k] = dc
        if not np.isfinite(dc):
            return STATUS_NONFINITE, k

        # 3. hold d^c_k over [t_k, t_k+1) while the plant is integrated
        plant_advance(s, dc, n_sub, h, P)
    return STATUS_OK, N
