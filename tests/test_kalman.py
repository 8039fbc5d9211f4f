"""Kalman update kernel (rths.blocks.kernels.kalman.kf_update) against paper eqs. 11-13 in matrix form."""

import numpy as np
import pytest
from naive import kf_update_naive

from rths.blocks.kernels.kalman import kf_update


def _random_spd(rng, q):
    M = rng.normal(size=(q, q))
    return M @ M.T + q * np.eye(q)


@pytest.mark.parametrize("q", [2, 3, 4, 5])
def test_kf_update_matches_matrix_equations(q, rng):
    """60 updates on random regressors/measurements: xhat, P, innovation agree to 1e-12 relative."""
    xhat = rng.normal(size=q)
    P = _random_spd(rng, q)
    x_ref, P_ref = xhat.copy(), P.copy()
    Ph = np.zeros(q)
    R = 0.3
    for _ in range(60):
        h = rng.normal(size=q)
        z = rng.normal()
        innov = kf_update(xhat, P, h, z, R, Ph)
        x_ref, P_ref, innov_ref = kf_update_naive(x_ref, P_ref, h, z, R)
        assert innov == pytest.approx(innov_ref, rel=1e-12, abs=1e-12 * abs(z))
        np.testing.assert_allclose(xhat, x_ref, rtol=0, atol=1e-12 * np.max(np.abs(x_ref)))
        np.testing.assert_allclose(P, P_ref, rtol=0, atol=1e-12 * np.max(np.abs(P_ref)))
    # the kernel keeps P symmetric up to round-off (it updates with (Ph)(Ph)'/s)
    np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-13 * np.max(np.abs(P)))


def test_kf_update_by_hand_q2():
    """One update written out: P = I, h = [1, 2], R = 1, x = 0, z = 3.

    s = h'Ph + R = 6; K = [1, 2]/6; innovation 3; x = [0.5, 1.0];
    P = I - K h' = [[5/6, -2/6], [-2/6, 2/6]].
    """
    xhat = np.zeros(2)
    P = np.eye(2)
    Ph = np.zeros(2)
    innov = kf_update(xhat, P, np.array([1.0, 2.0]), 3.0, 1.0, Ph)
    assert innov == 3.0
    np.testing.assert_allclose(xhat, [0.5, 1.0], rtol=1e-15)
    np.testing.assert_allclose(P, [[5 / 6, -1 / 3], [-1 / 3, 1 / 3]], rtol=1e-15)


@pytest.mark.parametrize("q", [2, 4, 5])
def test_noise_free_fir_recovery(q, rng):
    """z_k = h_k' x_true with random regressors, x0 = 0, P0 = 1e6 I, R = 1e-4, 300 updates.

    The KF is recursive least squares with prior weight R/P0 = 1e-10, so it matches batch
    least squares (numpy.linalg.lstsq) and x_true to 1e-8 relative.
    """
    x_true = rng.uniform(-1.0, 1.0, size=q)
    H = rng.normal(size=(300, q))
    z = H @ x_true
    xhat = np.zeros(q)
    P = 1e6 * np.eye(q)
    Ph = np.zeros(q)
    for hk, zk in zip(H, z):
        kf_update(xhat, P, hk, zk, 1e-4, Ph)
    x_ls = np.linalg.lstsq(H, z, rcond=None)[0]
    np.testing.assert_allclose(x_ls, x_true, rtol=1e-12)
    np.testing.assert_allclose(xhat, x_ls, rtol=0, atol=1e-8 * np.max(np.abs(x_true)))
    # the covariance has collapsed to R (H'H)^-1 (round-off from the 1e6 start: ~1e-4 of its size)
    P_ls = 1e-4 * np.linalg.inv(H.T @ H)
    np.testing.assert_allclose(P, P_ls, rtol=0, atol=1e-3 * np.max(np.abs(P_ls)))


def test_recursive_equals_regularised_batch(rng):
    """With noisy z the q = 4 KF equals the ridge solution (H'H/R + P0^-1)^-1 (H'z/R + P0^-1 x0)."""
    q, R = 4, 1e-2
    x0 = rng.normal(size=q)
    P0 = np.diag([0.5, 1.0, 2.0, 4.0])
    H = rng.normal(size=(50, q))
    z = H @ rng.normal(size=q) + 0.1 * rng.normal(size=50)
    xhat, P, Ph = x0.copy(), P0.copy(), np.zeros(q)
    for hk, zk in zip(H, z):
        kf_update(xhat, P, hk, zk, R, Ph)
    info = H.T @ H / R + np.linalg.inv(P0)
    x_batch = np.linalg.solve(info, H.T @ z / R + np.linalg.solve(P0, x0))
    np.testing.assert_allclose(xhat, x_batch, rtol=1e-10)
    np.testing.assert_allclose(P, np.linalg.inv(info), rtol=1e-9, atol=1e-14)
