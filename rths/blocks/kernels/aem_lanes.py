"""The additive-error controllers' step (``aem_ac``, ``proposed``; model-spec 3.3-3.4) for a block
of :data:`LANE_BLOCK` lanes of an ensemble at once.

Every array is lane-innermost: lane j of field value ``v[...]`` at ``v[..., j]``, the histories
tick-major (``dc[k, j]``). Each operation then runs over the block's lanes in one short loop of
constant length, which LLVM vectorises; lane after lane, each lane is one chain of dependent
operations (measured: 86-92 ns a lane and tick against 43, scripts/lanes_layout_probe.py).

Per lane the arithmetic is :func:`rths.blocks.builtin.controllers._aem_step`'s, operation for
operation and in its order, so the numbers are the same bits:

* a sum over the taps that exist at tick k (``i * L <= k``, ``j <= k``) adds every tap and keeps
  the sum where the tap does not exist (a select, not a branch);
* what a lane stores is selected by ``alive`` (and, for the Kalman update, by the lane's
  regressor mode): a lane that is not alive keeps its state and histories, only the scratch
  arrays (``h``, ``Ph``, ``z_next``, ``work``) change;
* divisions by numpy's error model (no zero-division check, which would be a branch): the
  divisor ``h' P h + R`` is positive for the lanes that store (R > 0 by validation).
"""

from . import LANE_BLOCK, njit

# rows of the work array (WORK_ROWS, LANE_BLOCK): one value per lane each
_DFF, _DE, _R, _DA, _DFB, _DC, _S, _INNOV, _GAIN, _INV_S, _GO = range(11)
WORK_ROWS = 11
CAUSAL, AHEAD = 1, 0  # rths.controllers.REGRESSOR_CAUSAL, REGRESSOR_AHEAD (tested equal)


@njit(cache=True, inline="always", error_model="numpy")
def _taps(w, L, seq, k, T, row):
    """T[row, j] = sum_i w[i, j] seq[k - i L_j, j] over the taps with i L_j <= k
    (:func:`rths.blocks.kernels.inverse_model.im_apply` of each lane)."""
    for j in range(LANE_BLOCK):
        T[row, j] = 0.0
    for i in range(w.shape[0]):
        for j in range(LANE_BLOCK):
            at = k - i * L[j]
            acc = T[row, j] + w[i, j] * seq[max(at, 0), j]
            T[row, j] = acc if at >= 0 else T[row, j]


@njit(cache=True, inline="always", error_model="numpy")
def _kalman(xhat, P, h, Ph, R, dc, first, T):
    """The regressor h = [dc_first, dc_first-1, ...] and :func:`rths.blocks.kernels.kalman.kf_update`
    with measurement T[_DE] for the lanes where T[_GO] is 1 (the others keep xhat and P)."""
    q = xhat.shape[0]
    for i in range(q):
        at = first - i
        for j in range(LANE_BLOCK):
            v = dc[max(at, 0), j]
            h[i, j] = v if at >= 0 else 0.0
    for j in range(LANE_BLOCK):
        T[_S, j] = R[j]
        T[_INNOV, j] = T[_DE, j]
    for i in range(q):
        for j in range(LANE_BLOCK):
            Ph[i, j] = 0.0
        for c in range(q):
            for j in range(LANE_BLOCK):
                Ph[i, j] += P[i, c, j] * h[c, j]
        for j in range(LANE_BLOCK):
            T[_S, j] += h[i, j] * Ph[i, j]
            T[_INNOV, j] -= h[i, j] * xhat[i, j]
    for j in range(LANE_BLOCK):
        T[_GAIN, j] = T[_INNOV, j] / T[_S, j]
        T[_INV_S, j] = 1.0 / T[_S, j]
    for i in range(q):
        for j in range(LANE_BLOCK):
            new = xhat[i, j] + Ph[i, j] * T[_GAIN, j]
            xhat[i, j] = new if T[_GO, j] != 0.0 else xhat[i, j]
    for i in range(q):
        for c in range(q):
            for j in range(LANE_BLOCK):
                new = P[i, c, j] - Ph[i, j] * T[_INV_S, j] * Ph[c, j]
                P[i, c, j] = new if T[_GO, j] != 0.0 else P[i, c, j]


@njit(cache=True, inline="always", error_model="numpy")
def _regressor_lanes(alive, regressor, mode, T):
    """T[_GO, j] = 1 for the alive lanes whose regressor is ``mode``; whether there is one."""
    any_lane = False
    for j in range(LANE_BLOCK):
        go = alive[j] and regressor[j] == mode
        T[_GO, j] = 1.0 if go else 0.0
        any_lane = any_lane or go
    return any_lane


@njit(cache=True, _nrt=False, error_model="numpy")  # as the ensemble loop: it allocates nothing
def aem_tick_lanes(k, d, dm, alive, dc_out, w, L, R, regressor, pi, kp, ki, istep, An, Bn, Cn, z, z_next, xhat, P,
                   h, Ph, S, dc, dff, r, da, dfb, xhat_hist, T):
    """Tick k of the additive-error controller for every lane of a block, in place.

    Parameters (lane-innermost, :data:`LANE_BLOCK` lanes; see :class:`rths.blocks.builtin.controllers.AemState`)
    ----------
    k : the tick.
    d : (N, B) desired displacements, rows up to k written; dm : (B,) d^m_k.
    alive : (B,) bool, the lanes that run; dc_out : (B,) written: each lane's command d^c_k.
    w : (n+1, B) inverse-model weights; L, regressor, pi : (B,) int64; R, kp, ki, istep : (B,).
    An (n, n, B), Bn, Cn, z, z_next (n, B): the nominal simulator; xhat, h, Ph (q, B), P (q, q, B),
    S (1, B): the Kalman filter and the PI integral.
    dc, dff, r, da, dfb : (N, B) histories; xhat_hist : (N, q, B); T : (WORK_ROWS, B) work.
    """
    B = LANE_BLOCK
    q, n = xhat.shape[0], z.shape[0]
    # feedforward: the inverse nominal model of d (eqs. 18, 26)
    _taps(w, L, d, k, T, _DFF)
    for j in range(B):
        dff[k, j] = T[_DFF, j] if alive[j] else dff[k, j]
    # additive error d^e = d^m - G0 d^c (eq. 2), from the nominal simulator
    for j in range(B):
        T[_DE, j] = 0.0
    for i in range(n):
        for j in range(B):
            T[_DE, j] += Cn[i, j] * z[i, j]
    for j in range(B):
        T[_DE, j] = dm[j] - T[_DE, j]
    if _regressor_lanes(alive, regressor, CAUSAL, T):
        _kalman(xhat, P, h, Ph, R, dc, k - 1, T)
    # adaptive term: r = -G0^-1 G0^-1 d, d^a_k = sum_j xhat_j r_{k-j+1} (eqs. 14, 20)
    _taps(w, L, dff, k, T, _R)
    for j in range(B):
        r[k, j] = -T[_R, j] if alive[j] else r[k, j]
        T[_DA, j] = 0.0
    for i in range(q):
        at = k - i
        for j in range(B):
            acc = T[_DA, j] + xhat[i, j] * r[max(at, 0), j]
            T[_DA, j] = acc if at >= 0 else T[_DA, j]
    for j in range(B):
        da[k, j] = T[_DA, j] if alive[j] else da[k, j]
        # PI on xi = d - d^m, added to the command (eq. 15): the proposed method's lanes
        xi = d[k, j] - dm[j]
        s_new = S[0, j] + xi * istep[j]
        on = pi[j] == 1
        S[0, j] = s_new if on and alive[j] else S[0, j]
        T[_DFB, j] = kp[j] * xi + ki[j] * s_new if on else 0.0
        dfb[k, j] = T[_DFB, j] if alive[j] else dfb[k, j]
        T[_DC, j] = T[_DFF, j] + T[_DA, j] + T[_DFB, j]
        dc[k, j] = T[_DC, j] if alive[j] else dc[k, j]
        dc_out[j] = T[_DC, j]
    # the nominal simulator's step z_k+1 = A z_k + B d^c_k
    for i in range(n):
        for j in range(B):
            z_next[i, j] = Bn[i, j] * T[_DC, j]
        for c in range(n):
            for j in range(B):
                z_next[i, j] += An[i, c, j] * z[c, j]
    for i in range(n):
        for j in range(B):
            z[i, j] = z_next[i, j] if alive[j] else z[i, j]
    if _regressor_lanes(alive, regressor, AHEAD, T):
        # the paper's eq. 19: H_k = [dc_k .. dc_k-q+1]; xhat used from k+1 on
        _kalman(xhat, P, h, Ph, R, dc, k, T)
    for i in range(q):
        for j in range(B):
            xhat_hist[k, i, j] = xhat[i, j] if alive[j] else xhat_hist[k, i, j]
