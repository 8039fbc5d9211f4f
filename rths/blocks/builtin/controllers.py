"""The seed paper's controllers as blocks (model-spec 3): none, im, pe, aem_ac, proposed, kf_adc.

Their parameters are the config models of :mod:`rths.controllers`; their set-up builds the
arrays there (:func:`rths.controllers.build_controller`); their steps are the per-tick
arithmetic of model-spec 3.3, inlined into the composed loop.
"""

import functools
from typing import NamedTuple

import numpy as np

from ...controllers import (
    REGRESSOR_AHEAD,
    REGRESSOR_CAUSAL,
    AemAcController,
    ImController,
    KfAdcController,
    NoneController,
    PeController,
    ProposedController,
    build_controller,
    n_params,
)
from ..kernels.aem_lanes import WORK_ROWS, aem_tick_lanes, generated_step, work_layout
from ..kernels.controllers import _fill_regressor, ss_advance, ss_output
from ..kernels.inverse_model import im_apply
from ..kernels.kalman import kf_update
from ..protocol import ControllerBlock

# the histories every built-in controller keeps (zeros where a term does not exist), so that
# history tables keep their columns
CONTROLLER_HISTORIES = {"dff_m": "dff", "da_m": "da", "dfb_m": "dfb", "xhat": "xhat_hist"}


class NoneState(NamedTuple):
    dff: np.ndarray  # (N,) zeros
    da: np.ndarray
    dfb: np.ndarray
    xhat_hist: np.ndarray  # (N, 0)


class NoneBlock(ControllerBlock):
    """``none``: d^c_k = d_k, the uncompensated plant."""

    name = "none"
    Params = NoneController
    State = NoneState
    histories = CONTROLLER_HISTORIES

    @staticmethod
    def setup(params, ctx):
        return NoneState(ctx.zeros(ctx.n_ticks), ctx.zeros(ctx.n_ticks), ctx.zeros(ctx.n_ticks),
                         np.zeros((ctx.n_ticks, 0)))

    @staticmethod
    def step(s, k, d, dm, f):
        return d[k]


class FirState(NamedTuple):
    w: np.ndarray  # (n+1,) weights on d_k, d_k-L, ...
    L: int  # tap spacing [ticks]
    dff: np.ndarray  # (N,) history of the feedforward
    da: np.ndarray
    dfb: np.ndarray
    xhat_hist: np.ndarray  # (N, 0)


# the histories each step writes at every tick before reading them (Context.history); the
# others are zeros the step reads or never writes (Context.zeros)
FIR_WRITTEN = ("dff",)
AEM_WRITTEN = ("dc", "dff", "r", "da", "dfb", "xhat_hist")
KFADC_WRITTEN = ("dc", "dff", "xhat_hist")


def _fir_setup(params, ctx):
    c, a = build_controller(params, ctx.fs, ctx.n_ticks, ctx.zeros, ctx.history, FIR_WRITTEN)
    return FirState(a.im_w, int(c.L), a.dff, ctx.zeros(ctx.n_ticks), ctx.zeros(ctx.n_ticks),
                    np.zeros((ctx.n_ticks, 0)))


def _fir_step(s, k, d, dm, f):
    dff = im_apply(s.w, s.L, d, k)
    s.dff[k] = dff
    return dff


class ImBlock(ControllerBlock):
    """``im``: the inverse nominal model G0^-1 of d (eqs. 18, 26; model-spec 3.1)."""

    name = "im"
    Params = ImController
    State = FirState
    histories = CONTROLLER_HISTORIES
    setup = staticmethod(_fir_setup)
    step = staticmethod(_fir_step)


class PeBlock(ControllerBlock):
    """``pe``: polynomial extrapolation of d to the delay ahead (eq. 28; model-spec 3.5)."""

    name = "pe"
    Params = PeController
    State = FirState
    histories = CONTROLLER_HISTORIES
    setup = staticmethod(_fir_setup)
    step = staticmethod(_fir_step)


class AemState(NamedTuple):
    im_w: np.ndarray  # (n+1,) inverse-model weights
    L: int
    q: int
    R: float  # measurement-noise variance [m^2]
    regressor: int  # REGRESSOR_AHEAD or REGRESSOR_CAUSAL
    pi: int  # 1: the proposed method's PI term
    kp: float
    ki: float
    integral_step: float
    An: np.ndarray  # nominal model (ZOH): d0 = Cn z
    Bn: np.ndarray
    Cn: np.ndarray
    z: np.ndarray
    z_next: np.ndarray
    xhat: np.ndarray  # (q,) additive-error FIR estimate
    P: np.ndarray  # (q, q) covariance
    h: np.ndarray  # (q,) regressor
    Ph: np.ndarray  # (q,) work
    S: np.ndarray  # (1,) PI integral
    dc: np.ndarray  # (N,) the commands (the regressor's history)
    dff: np.ndarray  # (N,) feedforward
    r: np.ndarray  # (N,) r = -G0^-1 G0^-1 d
    da: np.ndarray  # (N,) adaptive term
    dfb: np.ndarray  # (N,) feedback term
    xhat_hist: np.ndarray  # (N, q)
    work: np.ndarray  # an ensemble's per-lane work (aem_tick_lanes, and the generated step's W)


def _aem_setup(params, ctx):
    c, a = build_controller(params, ctx.fs, ctx.n_ticks, ctx.zeros, ctx.history, AEM_WRITTEN)
    return AemState(a.im_w, int(c.L), int(c.q), float(c.R), int(c.regressor),
                    1 if isinstance(params, ProposedController) else 0, float(c.kp), float(c.ki),
                    float(c.integral_step), a.An, a.Bn, a.Cn, a.z, a.z_next, a.xhat, a.P, a.h, a.Ph, a.S, a.dc,
                    a.dff, a.r, a.da, a.dfb, a.xhat_hist, np.zeros(_work_rows(len(a.xhat), len(a.z), len(a.im_w))))


@functools.cache  # every run's set-up asks: the sizes repeat
def _work_rows(q, n, taps):
    # either kernel's: one size for both regressor modes, so that they share a lane call
    return max(WORK_ROWS, work_layout(q, n, taps, causal=True)[1])


def _aem_step(s, k, d, dm, f):
    # feedforward: the inverse nominal model of d (eqs. 18, 26)
    dff = im_apply(s.im_w, s.L, d, k)
    s.dff[k] = dff
    # additive error d^e = d^m - G0 d^c (eq. 2), from the nominal simulator
    de = dm - ss_output(s.Cn, s.z)
    if s.regressor == REGRESSOR_CAUSAL:
        _fill_regressor(s.h, s.dc, k - 1)
        kf_update(s.xhat, s.P, s.h, de, s.R, s.Ph)
    # adaptive term: r = -G0^-1 G0^-1 d, d^a_k = sum_j xhat_j r_{k-j+1} (eqs. 14, 20; model-spec 3.3)
    s.r[k] = -im_apply(s.im_w, s.L, s.dff, k)
    da = 0.0
    for j in range(min(s.q, k + 1)):
        da += s.xhat[j] * s.r[k - j]
    s.da[k] = da
    dfb = 0.0
    if s.pi == 1:
        # PI on xi = d - d^m, added to the command (eq. 15, model-spec 3.4)
        xi = d[k] - dm
        s.S[0] += xi * s.integral_step
        dfb = s.kp * xi + s.ki * s.S[0]
    s.dfb[k] = dfb
    dc = dff + da + dfb
    s.dc[k] = dc
    ss_advance(s.An, s.Bn, s.z, s.z_next, dc)
    if s.regressor == REGRESSOR_AHEAD:
        # the paper's eq. 19: H_k = [dc_k .. dc_k-q+1]; xhat used from k+1 on
        _fill_regressor(s.h, s.dc, k)
        kf_update(s.xhat, s.P, s.h, de, s.R, s.Ph)
    for j in range(s.q):
        s.xhat_hist[k, j] = s.xhat[j]
    return dc


def _aem_step_lanes(s, k, d, dm, f, alive, dc):
    # an ensemble's block of lanes, every field lane-innermost (the protocol's step_lanes)
    aem_tick_lanes(k, d, dm, alive, dc, s.im_w, s.L, s.R, s.regressor, s.pi, s.kp, s.ki, s.integral_step, s.An,
                   s.Bn, s.Cn, s.z, s.z_next, s.xhat, s.P, s.h, s.Ph, s.S, s.dc, s.dff, s.r, s.da, s.dfb,
                   s.xhat_hist, s.work)


def _aem_lanes_variant(s):
    # the step generated for this block's sizes (vectorised across the lanes), where its lanes
    # share the tap spacing and the regressor mode; else None: step_lanes
    if (s.L != s.L[0]).any() or (s.regressor != s.regressor[0]).any():
        return None
    return generated_step(s.xhat.shape[0], s.z.shape[0], s.im_w.shape[0], int(s.regressor[0]) == REGRESSOR_CAUSAL,
                          bool((s.L == 1).all()))


class AemAcBlock(ControllerBlock):
    """``aem_ac``: IM + the additive-error-model term, its FIR by a Kalman filter (model-spec 3.3)."""

    name = "aem_ac"
    Params = AemAcController
    State = AemState
    histories = CONTROLLER_HISTORIES
    setup = staticmethod(_aem_setup)
    step = staticmethod(_aem_step)
    step_lanes = staticmethod(_aem_step_lanes)
    lanes_variant = staticmethod(_aem_lanes_variant)


class ProposedBlock(ControllerBlock):
    """``proposed``: AEM-AC + a PI on xi = d - d^m added to the command (model-spec 3.4)."""

    name = "proposed"
    Params = ProposedController
    State = AemState
    histories = CONTROLLER_HISTORIES
    setup = staticmethod(_aem_setup)
    step = staticmethod(_aem_step)
    step_lanes = staticmethod(_aem_step_lanes)
    lanes_variant = staticmethod(_aem_lanes_variant)


class KfAdcState(NamedTuple):
    q: int
    L: int
    R: float
    xhat: np.ndarray  # (q,) taps theta
    P: np.ndarray
    h: np.ndarray
    Ph: np.ndarray
    dmh: np.ndarray  # (N,) measured displacements (the regressor's history)
    dc: np.ndarray  # (N,) commands
    dff: np.ndarray  # (N,) the command (KF-ADC is all feedforward)
    da: np.ndarray
    dfb: np.ndarray
    xhat_hist: np.ndarray  # (N, q)


class KfAdcBlock(ControllerBlock):
    """``kf_adc``: d^c_k = theta' [d_k, d_k-L, ...], theta by a Kalman filter from
    d^c_k-1 ~ theta' [d^m_k, d^m_k-L, ...] (eq. 29, model-spec 3.6)."""

    name = "kf_adc"
    Params = KfAdcController
    State = KfAdcState
    histories = CONTROLLER_HISTORIES

    @staticmethod
    def setup(params, ctx):
        c, a = build_controller(params, ctx.fs, ctx.n_ticks, ctx.zeros, ctx.history, KFADC_WRITTEN)
        z = ctx.history(ctx.n_ticks)  # d^m, written before it is read
        return KfAdcState(int(c.q), int(c.L), float(c.R), a.xhat, a.P, a.h, a.Ph, z, a.dc, a.dff, a.da, a.dfb,
                          a.xhat_hist)

    @staticmethod
    def step(s, k, d, dm, f):
        s.dmh[k] = dm
        if k >= 1:
            for j in range(s.q):
                i = k - j * s.L
                s.h[j] = s.dmh[i] if i >= 0 else 0.0
            kf_update(s.xhat, s.P, s.h, s.dc[k - 1], s.R, s.Ph)
        dc = 0.0
        for j in range(min(s.q, k // s.L + 1)):
            dc += s.xhat[j] * d[k - j * s.L]
        s.dff[k] = dc
        for j in range(s.q):
            s.xhat_hist[k, j] = s.xhat[j]
        s.dc[k] = dc
        return dc


BLOCKS = {b.name: b for b in (NoneBlock, ImBlock, PeBlock, AemAcBlock, ProposedBlock, KfAdcBlock)}


def estimated_parameters(spec) -> int:
    """Columns of the controller's xhat history (0 when it estimates nothing)."""
    return n_params(spec)
