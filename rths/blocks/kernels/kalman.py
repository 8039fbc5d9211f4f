"""Kalman update for a constant-parameter linear regression (paper eqs. 10-13).

One kernel serves every estimator in rths (the AEM-AC error model, KF-ADC, the offline
x0 pass): the state is a parameter vector with no process noise, measured through a
regressor ``h``.
"""

import numpy as np

from . import njit


@njit(cache=True, inline="always")
def kf_update(xhat, P, h, z, R, Ph):
    """One measurement update, in place.

    ``K = P h / (h' P h + R)`` (eq. 12), ``xhat += K (z - h' xhat)`` (eq. 11),
    ``P -= K h' P`` (eq. 13, written as ``P -= (P h)(P h)' / s`` for the symmetric P).

    Parameters
    ----------
    xhat : (q,) float64, parameter estimate, overwritten.
    P : (q, q) float64, symmetric error covariance, overwritten.
    h : (q,) float64, regressor.
    z : float, measurement.
    R : float, measurement-noise variance (same units as z squared).
    Ph : (q,) float64, work array.

    Returns
    -------
    innovation : float, ``z - h' xhat`` before the update.
    """
    q = xhat.shape[0]
    s = R
    innov = z
    for i in range(q):
        acc = 0.0
        for j in range(q):
            acc += P[i, j] * h[j]
        Ph[i] = acc
        s += h[i] * acc
        innov -= h[i] * xhat[i]
    g = innov / s
    for i in range(q):
        xhat[i] += Ph[i] * g
    inv_s = 1.0 / s
    for i in range(q):
        ki = Ph[i] * inv_s
        for j in range(q):
            P[i, j] -= ki * Ph[j]
    return innov


@njit(cache=True)
def kf_pass(H, z, xhat, P, R, history):
    """Run :func:`kf_update` over every row of ``H`` (one offline pass), in place.

    Parameters
    ----------
    H : (N, q) float64, regressors.
    z : (N,) float64, measurements.
    xhat, P : initial estimate and covariance, overwritten with the final ones.
    R : float, measurement-noise variance.
    history : (N, q) float64, written: the estimate after each update.
    """
    q = xhat.shape[0]
    Ph = np.zeros(q)
    for k in range(H.shape[0]):
        kf_update(xhat, P, H[k], z[k], R, Ph)
        for j in range(q):
            history[k, j] = xhat[j]
