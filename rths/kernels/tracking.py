"""The closed loop: controller + plant, and optionally the numerical substructure (vRTHS).

One kernel serves prescribed-displacement tracking and virtual RTHS, so that the
controllers exist once. In vRTHS mode the desired displacement d_k is the NS floor-1
displacement, and the NS is advanced with the force measured at t_k (model-spec 4.4).
"""

from typing import NamedTuple

import numpy as np
from numba import njit

from .controllers import (CTRL_IM, CTRL_KFADC, CTRL_NONE, CTRL_PE, CTRL_PROPOSED, REGRESSOR_AHEAD,
                          REGRESSOR_CAUSAL, _fill_regressor, _nominal_advance, _nominal_output)
from .frame import bouc_wen_advance, frame_step
from .inverse_model import im_apply
from .kalman import kf_update
from .plant import damper_force, plant_tick

from .status import STATUS_BOUND, STATUS_ERROR, STATUS_NONFINITE, STATUS_OK, STATUS_STROKE  # noqa: F401

PLANT_SERVO = 0  # the servo-hydraulic actuator of model-spec 1 (RK4 sub-stepped)
PLANT_IDEAL = 1  # an ideal actuator: x(t_k+1) = d^c_k, moving linearly over the tick


class FrameArrays(NamedTuple):
    """The numerical substructure (see :mod:`rths.kernels.frame`); size-1 dummies when off."""

    Phi: np.ndarray  # (m, m)
    Psi: np.ndarray  # (m, m)
    ga: np.ndarray  # (m,)
    gf: np.ndarray  # (m,)
    y: np.ndarray  # (m,) state at t_k, overwritten
    y_prev: np.ndarray  # (m,)
    y_next: np.ndarray  # (m,) work
    ag: np.ndarray  # (N,) ground acceleration at t_k [m/s^2] (read only when active)
    floors: np.ndarray  # (N, n) written: NS floor displacements at t_k [m]


@njit(cache=True)
def run_tracking(d, fs, n_sub, P, plant_mode, stroke_limit, c, a, s, dm, force, ns_active, ns_bound, f,
                 noisy, noise_d, noise_f, error_limit):
    """Run the loop of model-spec 0 for ``d.shape[0]`` ticks.

    Tick k: read d^m_k = x(t_k) and the force; (vRTHS) take d_k from the NS; compute d^c_k;
    hold it while the plant is integrated over [t_k, t_k+1); (vRTHS) advance the NS with the
    force of t_k.

    Parameters
    ----------
    d : (N,) float64, desired displacement [m]; written in vRTHS mode.
    fs : float, controller rate [Hz]; n_sub : int, RK4 sub-steps per tick.
    P : PlantConsts; plant_mode : PLANT_*; stroke_limit : |x| bound [m].
    c, a : CtrlConsts, CtrlArrays (see :mod:`rths.kernels.controllers`).
    s : (6,) float64, plant state, overwritten (initial state on entry).
    dm, force : (N,) float64, written: measured displacement [m], damper force [N].
    ns_active : int, 1 for vRTHS; ns_bound : |NS floor displacement| bound [m].
    f : FrameArrays.
    noisy : int, 1 to add sensor noise; noise_d, noise_f : (N,) noise on d^m [m] and on the force
        [N] (drawn by the caller; size 1 when ``noisy`` is 0). The controller and the NS see the
        measured (noisy) values; the stroke check uses the true piston position.

    Returns
    -------
    status : int, STATUS_*; k_stop : int, ticks completed (N when status is OK).
    """
    N = d.shape[0]
    h = 1.0 / (fs * n_sub)
    dt = 1.0 / fs
    # unpacked once: see rths.kernels.controllers on why the controller is written out here
    im_w, An, Bn, Cn, z, z_next = a.im_w, a.An, a.Bn, a.Cn, a.z, a.z_next
    xhat, Pk, hreg, Ph, S = a.xhat, a.P, a.h, a.Ph, a.S
    dc_hist, dff_hist, r_hist, da_hist, dfb_hist, xhat_hist = a.dc, a.dff, a.r, a.da, a.dfb, a.xhat_hist
    Phi, Psi, ga, gf, y, y_prev, y_next, ag, floors = f.Phi, f.Psi, f.ga, f.gf, f.y, f.y_prev, f.y_next, f.ag, f.floors
    n_floors = floors.shape[1]
    qp, xv, pL, x, v, E = s[0], s[1], s[2], s[3], s[4], s[5]
    status, k_stop = STATUS_OK, N
    for k in range(N):
        # 1. sensors: d^m_k = x(t_k) responds to commands up to d^c_{k-1} (model-spec 0)
        fk = damper_force(v, E, P)
        xm = x  # what the sensors read
        if noisy == 1:
            xm = x + noise_d[k]
            fk = fk + noise_f[k]
        dm[k] = xm
        force[k] = fk
        if not np.isfinite(x) or not np.isfinite(fk):
            status, k_stop = STATUS_NONFINITE, k
            break
        if abs(x) > stroke_limit:
            status, k_stop = STATUS_STROKE, k
            break
        if ns_active == 1:
            for i in range(n_floors):
                floors[k, i] = y[i]
                if not np.isfinite(y[i]):
                    status, k_stop = STATUS_NONFINITE, k
                elif abs(y[i]) > ns_bound:
                    status, k_stop = STATUS_BOUND, k
            if status != STATUS_OK:
                break
            d[k] = y[0]  # the NS floor-1 displacement is the desired displacement
        if abs(d[k] - xm) > error_limit:
            status, k_stop = STATUS_ERROR, k
            break

        # 2. controller (model-spec 3.3 "Per tick")
        dc = d[k]
        if c.code == CTRL_KFADC:
            # KF-ADC (eq. 29, model-spec 3.6): first the inverse-model taps theta from
            # d^c_{k-1} ~ theta' [d^m_k, d^m_{k-L}, ...], then d^c_k = theta' [d_k, d_{k-L}, ...]
            if k >= 1:
                for j in range(c.q):
                    i = k - j * c.L
                    hreg[j] = dm[i] if i >= 0 else 0.0
                kf_update(xhat, Pk, hreg, dc_hist[k - 1], c.R, Ph)
            dc = 0.0
            for j in range(min(c.q, k // c.L + 1)):
                dc += xhat[j] * d[k - j * c.L]
            dff_hist[k] = dc
            for j in range(c.q):
                xhat_hist[k, j] = xhat[j]
        elif c.code != CTRL_NONE:
            # feedforward: inverse nominal model of d (eqs. 18, 26), or PE's extrapolation (eq. 28)
            dff = im_apply(im_w, c.L, d, k)
            dff_hist[k] = dff
            dc = dff
            if c.code != CTRL_IM and c.code != CTRL_PE:
                # additive error d^e = d^m - G0 d^c (eq. 2), from the nominal simulator
                de = xm - _nominal_output(Cn, z)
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
                    xi = d[k] - xm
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
            status, k_stop = STATUS_NONFINITE, k
            break

        # 3. hold d^c_k over [t_k, t_k+1) while the plant is integrated
        if plant_mode == PLANT_IDEAL:
            v = (dc - x) * fs
            E = bouc_wen_advance(E, v, dt, n_sub, P)
            x = dc
        else:
            qp, xv, pL, x, v, E = plant_tick(qp, xv, pL, x, v, E, dc, n_sub, h, P)

        # 4. (vRTHS) the NS moves under the ground motion and the force measured at t_k
        if ns_active == 1:
            frame_step(Phi, Psi, ga, gf, y, y_prev, y_next, ag[k], fk)
    s[0], s[1], s[2], s[3], s[4], s[5] = qp, xv, pL, x, v, E
    return status, k_stop
