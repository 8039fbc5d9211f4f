"""The adaptive time series (ATS) compensator of Chae, Kazemibidokhti and Ricles (2013) as a
controller block (``controllers: {ats: {}}``; parameters :class:`rths.controllers.AtsController`),
in two variants (``implementation``): ``chae2013``, the paper's, and ``openfresco``, OpenFresco's
Simulink block (EXAMPLES/OneBayFrame/ControlSystem/HybridControllerD2D2.slx, "ATS compensator").

``chae2013``, per tick k (f_s the loop rate, backward differences)::

    xf_k, uf_k   the measured displacement and the command through the same low-pass filter
                 (Butterworth, analog design, ZOH-discretised: xf_k depends on d^m up to k-1)
    xf'_k = (xf_k - xf_k-1) f_s,  xf''_k = (xf_k - 2 xf_k-1 + xf_k-2) f_s^2
    trigger      the first k with |d_k| > threshold; then every SN ticks after it:
    update       A_ls = argmin sum_j (uf_j - a0 xf_j - a1 xf'_j - a2 xf''_j)^2 over the Nl rows
                 j = k-Nl+1 .. k; each a_i moves towards A_ls by at most mrc_i SN / f_s, then is
                 clipped to its range
    command      d^c_k = a0 d_k + a1 (d_k - d_k-1) f_s + a2 (d_k - 2 d_k-1 + d_k-2) f_s^2

``openfresco``: the same filters, xf'_k and command; otherwise::

    xf''_k = (xf'_k - xf'_k-1) f_s          (Simulink's Discrete Derivative twice)
    trigger      on at the first k with |xf_k| > threshold (the filtered d^m), latched; then every tick:
    update       A_ls = G \\ b, the normal equations G = X'X, b = X'Y of the rows j = k-Nl+i SN,
                 i SN < Nl (every SN-th of the Nl rows before k, oldest first; zeros before the start),
                 by LU with partial pivoting, no scaling; a non-finite A_ls is the initial coefficients;
                 a_i = A_ls_i, or a_i + sign(A_ls_i - a_i) mrc_i where |A_ls_i - a_i| > mrc_i (mrc per
                 tick), then clipped to its range

Histories: the command (``dff_m``) and (a0, a1, a2) after each tick (``xhat_1..3``).
"""

from typing import NamedTuple

import numpy as np

from ...controllers import AtsController
from ..kernels.ats import gram3_skip, ls3, lu3_solve
from ..kernels.controllers import ss_advance, ss_output
from ..protocol import ControllerBlock
from .controllers import CONTROLLER_HISTORIES


def butterworth_zoh(order: int, cutoff_hz: float, fs: float):
    """(Ad, Bd, Cd) of the analog Butterworth low-pass of ``order`` and ``cutoff_hz``, discretised by
    ZOH at ``fs`` (what the set-up script's ``c2d(tf(butter(n, wc, 's')), dt)`` computes), realised as a
    cascade of first- and second-order sections with states scaled by the cut-off (well conditioned)."""
    from scipy.linalg import expm

    wc = 2.0 * np.pi * cutoff_hz
    angles = [np.pi * (2 * k + order + 1) / (2 * order) for k in range(order // 2)]  # upper-half poles
    blocks = [("second", -np.cos(a)) for a in angles] + ([("first", None)] if order % 2 else [])
    n = order
    A = np.zeros((n, n))
    B = np.zeros(n)
    i = 0
    prev_out = None  # index of the previous section's output state
    for kind, zeta in blocks:
        if kind == "second":  # p' = wc q, q' = wc (u - p - 2 zeta q), y = p
            p, q = i, i + 1
            A[p, q] = wc
            A[q, p] = -wc
            A[q, q] = -2.0 * zeta * wc
            if prev_out is None:
                B[q] = wc
            else:
                A[q, prev_out] += wc
            prev_out, i = p, i + 2
        else:  # p' = wc (u - p)
            p = i
            A[p, p] = -wc
            if prev_out is None:
                B[p] = wc
            else:
                A[p, prev_out] += wc
            prev_out, i = p, i + 1
    C = np.zeros(n)
    C[prev_out] = 1.0
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n] = A, B
    E = expm(aug / fs)
    return np.ascontiguousarray(E[:n, :n]), np.ascontiguousarray(E[:n, n]), C


class AtsState(NamedTuple):
    fs: float
    fs2: float  # f_s^2
    sn: int  # ticks between updates
    nl: int  # rows of the window
    threshold: float
    impl: int  # IMPL_CHAE2013 or IMPL_OPENFRESCO
    A: np.ndarray  # (3,) a0, a1, a2
    A0: np.ndarray  # (3,) the initial a0, a1, a2 (openfresco: the fallback of a non-finite fit)
    lo: np.ndarray  # (3,) bounds
    hi: np.ndarray
    max_step: np.ndarray  # (3,) the largest move of an update: chae2013 mrc_i SN / f_s, openfresco mrc_i
    Ad: np.ndarray  # the low-pass filter
    Bd: np.ndarray
    Cd: np.ndarray
    zx: np.ndarray  # filter state of d^m
    zu: np.ndarray  # filter state of d^c
    zn: np.ndarray  # work
    fit: np.ndarray  # (3,) least-squares solution
    work: np.ndarray  # (3, 4)
    trig: np.ndarray  # (2,) int64: triggered (0/1), the tick of the trigger
    xf: np.ndarray  # (N,) filtered d^m and its backward differences
    xfd: np.ndarray
    xfdd: np.ndarray
    uf: np.ndarray  # (N,) filtered command
    dff: np.ndarray  # (N,) the command
    da: np.ndarray  # (N,) zeros
    dfb: np.ndarray  # (N,) zeros
    xhat_hist: np.ndarray  # (N, 3) a0, a1, a2 after each tick


IMPL_CHAE2013 = 0
IMPL_OPENFRESCO = 1
IMPLEMENTATIONS = {"chae2013": IMPL_CHAE2013, "openfresco": IMPL_OPENFRESCO}


def ats_setup(p: AtsController, ctx) -> AtsState:
    fs, N = float(ctx.fs), int(ctx.n_ticks)
    sn = max(1, int(round(p.update_interval_s * fs)))
    Ad, Bd, Cd = butterworth_zoh(p.filter_order, p.filter_cutoff_hz, fs)
    ranges = np.array([p.a0_range, p.a1_range, p.a2_range], dtype=np.float64)
    impl = IMPLEMENTATIONS[p.implementation]
    mrc = np.asarray(p.mrc, dtype=np.float64)
    max_step = mrc * sn / fs if impl == IMPL_CHAE2013 else mrc.copy()  # per update: a rate per second / per tick
    z = np.zeros(N)
    return AtsState(fs, fs * fs, sn, max(3, int(np.floor(p.window_s * fs))), float(p.threshold_m), impl,
                    np.array(p.initial, dtype=np.float64), np.array(p.initial, dtype=np.float64),
                    ranges[:, 0].copy(), ranges[:, 1].copy(), max_step, Ad, Bd, Cd, np.zeros(len(Bd)),
                    np.zeros(len(Bd)), np.zeros(len(Bd)), np.zeros(3), np.zeros((3, 4)), np.zeros(2, dtype=np.int64),
                    z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), z.copy(), np.zeros((N, 3)))


class AtsBlock(ControllerBlock):
    """``ats``: the adaptive time series compensator (Chae et al. 2013; the paper's variant or
    OpenFresco's)."""

    name = "ats"
    Params = AtsController
    State = AtsState
    histories = CONTROLLER_HISTORIES
    setup = staticmethod(ats_setup)

    @staticmethod
    def step(s, k, d, dm, f):
        # the filtered signals at t_k (inputs up to k-1), then the filters take d^m_k
        xf = ss_output(s.Cd, s.zx)
        s.uf[k] = ss_output(s.Cd, s.zu)
        ss_advance(s.Ad, s.Bd, s.zx, s.zn, dm)
        xf1 = s.xf[k - 1] if k >= 1 else 0.0
        xf2 = s.xf[k - 2] if k >= 2 else 0.0
        s.xf[k] = xf
        s.xfd[k] = (xf - xf1) * s.fs
        if s.impl == IMPL_CHAE2013:
            s.xfdd[k] = (xf - 2.0 * xf1 + xf2) * s.fs2
            if s.trig[0] == 0 and abs(d[k]) > s.threshold:
                s.trig[0] = 1
                s.trig[1] = k
            if s.trig[0] == 1 and k > s.trig[1] and (k - s.trig[1]) % s.sn == 0:
                if ls3(s.xf, s.xfd, s.xfdd, s.uf, max(0, k - s.nl + 1), k + 1, s.work, s.fit) == 1:
                    for i in range(3):
                        move = min(max(s.fit[i] - s.A[i], -s.max_step[i]), s.max_step[i])
                        s.A[i] = min(max(s.A[i] + move, s.lo[i]), s.hi[i])
        else:  # IMPL_OPENFRESCO
            xfd1 = s.xfd[k - 1] if k >= 1 else 0.0
            s.xfdd[k] = (s.xfd[k] - xfd1) * s.fs
            if s.trig[0] == 0 and abs(xf) > s.threshold:
                s.trig[0] = 1
                s.trig[1] = k
            if s.trig[0] == 1:
                gram3_skip(s.xf, s.xfd, s.xfdd, s.uf, k, s.nl, s.sn, s.work)
                if lu3_solve(s.work, s.fit) == 0:
                    for i in range(3):
                        s.fit[i] = s.A0[i]
                for i in range(3):
                    step = s.fit[i] - s.A[i]
                    a = s.fit[i]
                    if abs(step) > s.max_step[i]:
                        a = s.A[i] + s.max_step[i] if step > 0.0 else s.A[i] - s.max_step[i]
                    s.A[i] = min(max(a, s.lo[i]), s.hi[i])
        d1 = d[k - 1] if k >= 1 else 0.0
        d2 = d[k - 2] if k >= 2 else 0.0
        dc = s.A[0] * d[k] + s.A[1] * (d[k] - d1) * s.fs + s.A[2] * (d[k] - 2.0 * d1 + d2) * s.fs2
        ss_advance(s.Ad, s.Bd, s.zu, s.zn, dc)
        s.dff[k] = dc
        for i in range(3):
            s.xhat_hist[k, i] = s.A[i]
        return dc


BLOCKS = {b.name: b for b in (AtsBlock,)}
