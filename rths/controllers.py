"""Controller settings (config side) and the kernel arguments they build (model-spec section 3).

``type`` selects the controller:

* ``none``: d^c = d, the uncompensated plant;
* ``im``: inverse nominal model G0^-1 (spec 3.1);
* ``aem_ac``: IM + additive-error-model term, FIR parameters by Kalman filter (spec 3.2-3.3);
* ``proposed``: AEM-AC + PI on xi = d - d^m added to the command (spec 3.4);
* ``pe``, ``kf_adc``: the comparison methods (spec 3.5, 3.6);
* ``ats``: the adaptive time series compensator (Chae et al. 2013);
* ``lead_pi``: the RTHS benchmark's sample controller, a phase lead on d and a PI on the error
  (Silva et al. 2020).
"""

from typing import Annotated, Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, Field, field_validator, model_validator

from .model_base import STRICT_MODEL
from .nominal import NominalSpec, Table4Nominal, im_weights, inverse_coefficients, zoh_state_space
from .user_block import UserBlockSpec


class _Frozen(BaseModel):
    model_config = STRICT_MODEL


class NoneController(_Frozen):
    type: Literal["none"]


class ImController(_Frozen):
    type: Literal["im"]
    nominal: NominalSpec = Table4Nominal(paper_table4=2)
    spacing: int = Field(1, ge=1, description="backward-difference spacing L [ticks]")


class AemAcController(ImController):
    type: Literal["aem_ac"]  # type: ignore[assignment]  # pydantic: each subclass its own discriminator tag
    q: int = Field(4, ge=2, le=5, description="additive-error FIR parameter count")
    x0: list[float] | Literal["paper_eq24"] | None = Field(
        None, description="initial estimate (length q); default zeros; paper_eq24 is eq. 24's vector (q = 4)"
    )
    P0: float | list[float] = Field(1.0, description="initial covariance: scalar * I, or its diagonal")
    R: float = Field(1e-4, gt=0, description="measurement-noise variance [m^2]")
    regressor: Literal["ahead", "causal"] = "ahead"
    # eq. 23: B_f = Q_f B_0, the parameter study of Sec. 3.4.1
    qf_x0: float = Field(1.0, ge=0, description="Q_f factor on x0 (eq. 23)")
    qf_P0: float = Field(1.0, gt=0, description="Q_f factor on P0 (eq. 23)")
    qf_R: float = Field(1.0, gt=0, description="Q_f factor on R (eq. 23)")

    @model_validator(mode="after")
    def _lengths(self):
        if self.x0 is None and self.qf_x0 != 1.0:
            raise ValueError(f"qf_x0: scales x0, which is not given (zeros); expected x0 (a list of q values or "
                             f"paper_eq24) with qf_x0 = {self.qf_x0:g}")
        if self.x0 == "paper_eq24":
            if self.q != 4:
                raise ValueError(f"x0: paper_eq24 has 4 values, expected q = 4, found q = {self.q}")
        elif self.x0 is not None and len(self.x0) != self.q:
            raise ValueError(f"x0: expected {self.q} values (q), found {len(self.x0)}")
        if isinstance(self.P0, list):
            if len(self.P0) != self.q:
                raise ValueError(f"P0: expected {self.q} diagonal values (q), found {len(self.P0)}")
            if any(v <= 0 for v in self.P0):
                raise ValueError("P0: expected positive diagonal values")
        elif self.P0 <= 0:
            raise ValueError(f"P0: expected a positive value, found {self.P0}")
        return self


class ProposedController(AemAcController):
    type: Literal["proposed"]  # type: ignore[assignment]  # pydantic: each subclass its own discriminator tag
    kp: float = Field(2.0, description="proportional gain K_p [-]")
    ki: float = Field(1.0, description="integral gain K_I (1/s for integral 'dt', per tick for 'raw')")
    integral: Literal["dt", "raw"] = Field(
        "dt", description="dt: S_k = S_k-1 + xi dt (default, spec 3.4); raw: S_k = S_k-1 + xi"
    )


class PeController(_Frozen):
    """Polynomial extrapolation (eq. 28, model-spec 3.5): d^c_k = sum_i w_i d_{k-i}, the Lagrange
    extrapolation of d_k .. d_{k-order} to ``delay_ms`` ahead."""

    type: Literal["pe"]
    order: int = Field(3, ge=1, le=4, description="polynomial order (3 is eq. 28)")
    delay_ms: float = Field(gt=0, description="delay tau to compensate [ms]; {from: PATH} takes pe_delay_ms")


class KfAdcController(_Frozen):
    """KF-ADC (eq. 29, model-spec 3.6): d^c_k = theta' [d_k .. d_{k-(q-1)L}], theta by Kalman filter."""

    type: Literal["kf_adc"]
    q: int = Field(4, ge=2, le=8, description="number of taps")
    spacing: int = Field(1, ge=1, description="tap spacing L [ticks]")
    theta0: list[float] = Field(description="initial taps (length q); {from: PATH} takes kfadc_theta0")
    P0: Literal["theta0_squared"] | float | list[float] = Field(
        "theta0_squared", description="initial covariance: diag(theta0^2) (the paper's), scalar * I, or a diagonal"
    )
    R: float = Field(1e-4, gt=0, description="measurement-noise variance [m^2]")

    @model_validator(mode="after")
    def _lengths(self):
        if len(self.theta0) != self.q:
            raise ValueError(f"theta0: expected {self.q} values (q), found {len(self.theta0)}")
        if isinstance(self.P0, list) and len(self.P0) != self.q:
            raise ValueError(f"P0: expected {self.q} diagonal values (q), found {len(self.P0)}")
        if isinstance(self.P0, float) and self.P0 <= 0:
            raise ValueError(f"P0: expected a positive value, found {self.P0}")
        if self.P0 == "theta0_squared" and any(t == 0 for t in self.theta0):
            raise ValueError("P0: diag(theta0^2) is singular when a tap of theta0 is 0; give P0")
        return self


class AtsController(_Frozen):
    """The adaptive time series (ATS) compensator of Chae, Kazemibidokhti and Ricles (2013):
    d^c_k = a0 d_k + a1 d'_k + a2 d''_k (backward differences at the loop rate), with (a0, a1, a2)
    fitted by least squares of the command on the measured displacement and its two derivatives
    over a moving window (both low-pass filtered), every SN samples once |d| exceeds a threshold,
    bounded and rate-limited. Defaults: the public set-up script (ATS_setup.m), its SN = 16 at
    1024 Hz kept as a time (16/1024 s; 64 samples at 4096 Hz).

    ``implementation``: ``chae2013`` (the paper: a fit every SN ticks over the last Nl rows, the
    current one included, mrc a rate per second, triggered by |d|) or ``openfresco`` (OpenFresco's
    Simulink block, HybridControllerD2D2.slx: a fit every tick over every SN-th of the Nl rows
    before the current one, mrc a step per tick, triggered by the filtered |d^m|, a non-finite
    fit replaced by the initial coefficients)."""

    type: Literal["ats"]
    implementation: Literal["chae2013", "openfresco"] = Field(
        "chae2013", description="chae2013: the paper's update (every SN ticks, the last Nl rows, mrc per second, "
                                "trigger on |d|); openfresco: OpenFresco's Simulink block (every tick, rows "
                                "k-Nl, k-Nl+SN, ... < k, mrc per tick, trigger on the filtered |d^m|)")
    window_s: float = Field(1.0, gt=0, description="tl, the moving window [s] (Nl = floor(tl f_s) samples)")
    update_interval_s: float = Field(
        0.015625, gt=0, description="SN / f_s, the time between updates [s]: SN = round(update_interval_s f_s) "
                                    "(the script's SN = 16 at 1024 Hz)")
    threshold_m: float = Field(0.000254, ge=0, description="updates start once |d| (openfresco: the filtered "
                                                           "|d^m|) exceeds this [m] (0.01 in)")
    a0: float = Field(1.0, description="initial a0 [-]")
    a1: float = Field(0.020, description="initial a1 [s] (about the expected delay)")
    a2: float | None = Field(None, description="initial a2 [s^2]; default a1^2 / 2")
    a0_range: tuple[float, float] = Field((0.7, 1.3), description="bounds of a0")
    a1_range: tuple[float, float] = Field((0.0, 0.08), description="bounds of a1 [s]")
    a2_range: tuple[float, float] = Field((0.0, 0.0032), description="bounds of a2 [s^2]")
    mrc: tuple[float, float, float] = Field(
        (2.0, 0.05, 0.001), description="maximum rate of change of (a0, a1, a2): chae2013, per second (an "
                                        "update moves a_i by at most mrc_i SN / f_s); openfresco, per tick (by "
                                        "at most mrc_i)")
    filter_order: int = Field(6, ge=1, le=10, description="Butterworth low-pass order (identification signals)")
    filter_cutoff_hz: float = Field(20.0, gt=0, description="its cut-off [Hz] (analog design, ZOH-discretised)")

    @model_validator(mode="after")
    def _ranges(self):
        for name in ("a0_range", "a1_range", "a2_range"):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise ValueError(f"{name}: expected low <= high, found {[lo, hi]}")
        if any(v < 0 for v in self.mrc):
            raise ValueError(f"mrc: expected rates >= 0, found {list(self.mrc)}")
        return self

    @property
    def initial(self):
        """(a0, a1, a2) at the start, a2 = a1^2 / 2 unless given."""
        return (self.a0, self.a1, self.a2 if self.a2 is not None else 0.5 * self.a1 ** 2)


class LeadPiConverters(_Frozen):
    """The two converters inside the benchmark's sample controller: the D/A of the lead's output
    (rounded to the nearest multiple of ``quantum``, halves away from zero, then saturated at
    +/- ``saturation``) and the A/D of the tracking error (saturated, then rounded)."""

    saturation: float | None = Field(3.8, gt=0, description="saturation +/- [m]; null: none")
    quantum: float | None = Field(2.0 ** -18, gt=0, description="quantisation step [m]; null: none")


def _first_order(v):
    if len(v) != 2:
        raise ValueError(f"expected a first-order s-polynomial, 2 coefficients [c1, c0] (highest power first), "
                         f"found {len(v)}: {list(v)}")
    return v


class LeadPiController(_Frozen):
    """The RTHS benchmark's sample controller (Silva et al. 2020, controller_model.slx and
    F2_controller_PI.m): a phase lead G_T(s) on the desired displacement d, its output y_p, and a
    PI on the error e = y_p - d^m: d^c = kp e + ki integral(e). Both are discretised by Tustin (no
    prewarping) at the loop rate and realised as discrete state space with direct feedthrough.
    ``converters``: the D/A of y_p and the A/D of e inside the controller (the A/D of d and the
    D/A of the command are the ``converter`` sensor's). Defaults: the benchmark's."""

    type: Literal["lead_pi"]
    lead_numerator: list[float] = Field(
        [50.8316, 8570.40], description="numerator of the lead G_T(s), [n1, n0] (highest power first)")
    lead_denominator: list[float] = Field(
        [1.0, 8570.40], description="denominator of the lead G_T(s), [d1, d0]: d1 != 0, pole -d0/d1 < 0")
    kp: float = Field(2.0, description="proportional gain K_p [-]")
    ki: float = Field(95.0, description="integral gain K_i [1/s]")
    converters: LeadPiConverters | None = Field(
        LeadPiConverters(), description="the D/A of the lead's output and the A/D of the error (the "
                                        "benchmark's: +/- 3.8, 2^-18); null: none")

    @field_validator("lead_numerator")
    @classmethod
    def _numerator(cls, v):
        return _first_order(v)

    @field_validator("lead_denominator")
    @classmethod
    def _denominator(cls, v):
        _first_order(v)
        d1, d0 = v
        if d1 == 0:
            raise ValueError(f"expected a nonzero leading coefficient d1 of [d1, d0] (a first-order lead), "
                             f"found {list(v)}")
        if not d0 / d1 > 0:
            raise ValueError(f"expected a stable lead pole, -d0/d1 < 0, found {-d0 / d1 + 0.0:g} rad/s from {list(v)}")
        return v


ControllerSpec = Annotated[
    NoneController | ImController | AemAcController | ProposedController | PeController | KfAdcController
    | AtsController | LeadPiController | UserBlockSpec,
    Field(discriminator="type"),
]

# controller codes (CODES maps the config names to these)
CTRL_NONE = 0
CTRL_IM = 1
CTRL_AEM_AC = 2
CTRL_PROPOSED = 3
CTRL_PE = 4  # polynomial extrapolation: like IM, a fixed FIR on d (weights from rths.controllers)
CTRL_KFADC = 5  # KF-ADC: an FIR on d whose taps a Kalman filter estimates from d^c and d^m
CTRL_ATS = 6  # adaptive time series (Chae et al. 2013): its own block, rths.blocks.builtin.ats
CTRL_LEAD_PI = 7  # the RTHS benchmark's phase lead + PI: its own block, rths.blocks.builtin.lead_pi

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


# paper eq. 24: the x0 of the Sec. 3.4.1 study (signals in metres)
PAPER_EQ24_X0 = [-0.0178, 0.0169, -0.0035, 0.0048]

CODES = {"none": CTRL_NONE, "im": CTRL_IM, "aem_ac": CTRL_AEM_AC, "proposed": CTRL_PROPOSED,
         "pe": CTRL_PE, "kf_adc": CTRL_KFADC, "ats": CTRL_ATS, "lead_pi": CTRL_LEAD_PI}
CONTROLLER_TYPES = tuple(CODES)


def n_params(spec) -> int:
    """Length of the estimated-parameter vector (0 when nothing is estimated)."""
    if isinstance(spec, AtsController):
        return 3  # a0, a1, a2
    return spec.q if isinstance(spec, (AemAcController, KfAdcController)) else 0


def lagrange_extrapolation_weights(order: int, eta: float):
    """w_i, i = 0..order, with p(eta) = sum_i w_i p(-i) for every polynomial p of degree <= order.

    The Lagrange basis on the nodes 0, -1, ..., -order evaluated at eta (eq. 28 for order 3).
    """
    nodes = [-i for i in range(order + 1)]
    w = np.ones(order + 1)
    for i, xi in enumerate(nodes):
        for j, xj in enumerate(nodes):
            if j != i:
                w[i] *= (eta - xj) / (xi - xj)
    return w


def build_controller(spec, fs: float, n_ticks: int, zeros=np.zeros, history=None, written=()):
    """Kernel arguments (CtrlConsts, CtrlArrays) for a validated controller spec; ``zeros(shape)``
    makes the histories (a block's set-up passes its Context.zeros), and ``history(shape)``
    those named in ``written``, which the block's step writes at every tick before reading
    them (its Context.history)."""
    if isinstance(spec, PeController):
        w = lagrange_extrapolation_weights(spec.order, spec.delay_ms * 1e-3 * fs)
        An, Bn, Cn, L = np.zeros((1, 1)), np.zeros(1), np.zeros(1), 1
    elif isinstance(spec, KfAdcController):
        w, An, Bn, Cn, L = np.zeros(1), np.zeros((1, 1)), np.zeros(1), np.zeros(1), spec.spacing
    elif isinstance(spec, ImController):
        num, den = spec.nominal.transfer_function()
        w = im_weights(inverse_coefficients(num, den), fs, spec.spacing)
        if isinstance(spec, AemAcController):  # the nominal simulator of d^0 (IM alone has none)
            An, Bn, Cn = zoh_state_space(num, den, fs)
        else:
            An, Bn, Cn = np.zeros((1, 1)), np.zeros(1), np.zeros(1)
        L = spec.spacing
    else:
        w, An, Bn, Cn, L = np.zeros(1), np.zeros((1, 1)), np.zeros(1), np.zeros(1), 1

    q = n_params(spec) or 1
    xhat = np.zeros(q)
    P = np.eye(q)
    R, regressor, kp, ki, istep = 1.0, REGRESSOR_AHEAD, 0.0, 0.0, 1.0
    if isinstance(spec, AemAcController):
        if spec.x0 is not None:
            xhat[:] = PAPER_EQ24_X0 if spec.x0 == "paper_eq24" else spec.x0
        P = np.diag(np.asarray(spec.P0, float)) if isinstance(spec.P0, list) else spec.P0 * np.eye(q)
        R = spec.R
        # eq. 23 (the factors are 1 unless a study sweeps them)
        xhat *= spec.qf_x0
        P = P * spec.qf_P0
        R = R * spec.qf_R
        regressor = REGRESSOR_CAUSAL if spec.regressor == "causal" else REGRESSOR_AHEAD
    if isinstance(spec, KfAdcController):
        xhat[:] = spec.theta0
        if spec.P0 == "theta0_squared":
            P = np.diag(np.asarray(spec.theta0, float) ** 2)
        elif isinstance(spec.P0, list):
            P = np.diag(np.asarray(spec.P0, float))
        else:
            P = spec.P0 * np.eye(q)
        R = spec.R
    if isinstance(spec, ProposedController):
        kp, ki = spec.kp, spec.ki
        istep = 1.0 / fs if spec.integral == "dt" else 1.0

    consts = CtrlConsts(
        code=CODES[spec.type], L=int(L), q=int(q), R=float(R), regressor=int(regressor),
        kp=float(kp), ki=float(ki), integral_step=float(istep),
    )
    n = len(Cn)
    arrays = CtrlArrays(
        im_w=np.ascontiguousarray(w, dtype=np.float64), An=An, Bn=Bn, Cn=Cn,
        z=np.zeros(n), z_next=np.zeros(n),
        xhat=xhat, P=np.ascontiguousarray(P, dtype=np.float64), h=np.zeros(q), Ph=np.zeros(q), S=np.zeros(1),
        **{name: (history if name in written and history is not None else zeros)(shape) for name, shape in (
            ("dc", n_ticks), ("dff", n_ticks), ("r", n_ticks), ("da", n_ticks), ("dfb", n_ticks),
            ("xhat_hist", (n_ticks, q)))},
    )
    return consts, arrays
