"""The RTHS benchmark's sample controller (Silva et al. 2020: controller_model.slx,
F2_controller_PI.m) as a controller block (``controllers: {lead_pi: {}}``; parameters
:class:`rths.controllers.LeadPiController`).

Per tick k (T = 1/f_s; G_T and the PI discretised by Tustin, realised as discrete state space
with direct feedthrough: each output at tick k uses its input at tick k)::

    y_k   = G_T(d)_k              the phase lead on the desired displacement (as the controller sees
                                  it: after the ``converter`` sensor's A/D, where there is one)
    y_p,k = sat(quant(y_k))       its D/A: rounded to the nearest multiple of the quantum (halves away
                                  from zero), then saturated
    e_k   = quant(sat(y_p,k - d^m_k))   the tracking error's A/D: saturated, then rounded
    d^c_k = PI(e)_k               kp e + ki integral(e); the command's D/A is the ``converter`` sensor's

G_T(s) = (n1 s + n0)/(d1 s + d0) in its controllable form (A = -d0/d1, B = 1, C = (n0 - n1 d0/d1)/d1,
D = n1/d1) and the PI (A = 0, B = 1, C = ki, D = kp) go through MATLAB's bilinear map of a state
space (``c2dm(..., 'tustin')``, no prewarping): with t1 = 1 + A T/2, t2 = 1 - A T/2,
Ad = t1/t2, Bd = sqrt(T) B/t2, Cd = sqrt(T) C/t2, Dd = D + C B T/(2 t2). So the PI gives
d^c_0 = (kp + ki T/2) e_0 and then the trapezoidal sum.

Histories: y_p (``dff_m``, the PI's reference, not a term added to the command), the command
(``dfb_m``: the PI is the whole command), zeros (``da_m``).
"""

import math
from typing import NamedTuple

import numpy as np

from ...controllers import LeadPiController
from ..kernels import njit
from ..kernels.silva2020 import convert
from ..protocol import ControllerBlock
from .controllers import CONTROLLER_HISTORIES


def tustin_ss(A, B, C, D, T):
    """(Ad, Bd, Cd, Dd) of the continuous state space (A, B, C, D) by Tustin at the step ``T``, no
    prewarping, in MATLAB's form (``bilinear(a, b, c, d, 1/T)``, which ``c2dm(..., 'tustin')`` uses)."""
    A, B, C, D = (np.atleast_2d(np.asarray(v, dtype=np.float64)) for v in (A, B, C, D))
    n = A.shape[0]
    r = math.sqrt(T)
    t1 = np.eye(n) + A * (T / 2.0)
    t2 = np.eye(n) - A * (T / 2.0)
    Ad = np.linalg.solve(t2, t1)
    Bd = (T / r) * np.linalg.solve(t2, B)
    Cd = r * np.linalg.solve(t2.T, C.T).T
    Dd = (C @ np.linalg.solve(t2, B)) * (T / 2.0) + D
    return Ad, Bd, Cd, Dd


def lead_state_space(numerator, denominator):
    """(A, B, C, D) of (n1 s + n0)/(d1 s + d0), the controllable form (one state)."""
    n1, n0 = (float(v) for v in numerator)
    d1, d0 = (float(v) for v in denominator)
    b1, b0, a0 = n1 / d1, n0 / d1, d0 / d1
    return -a0, 1.0, b0 - b1 * a0, b1


@njit(cache=True, inline="always")
def dac(v, limit, quantum):
    """A D/A: rounding to the nearest multiple of ``quantum`` (0: none; halves away from zero), then
    saturation at +/- ``limit`` (inf: none)."""
    return min(max(convert(v, math.inf, quantum), -limit), limit)


class LeadPiState(NamedTuple):
    la: float  # the lead: z0' = la z0 + lb u, y = lc z0 + ld u
    lb: float
    lc: float
    ld: float
    pa: float  # the PI: z1' = pa z1 + pb e, d^c = pc z1 + pd e
    pb: float
    pc: float
    pd: float
    limit: float  # the internal converters' saturation [m] (inf: none)
    quantum: float  # their step [m] (0: none)
    z: np.ndarray  # (2,) the lead's state, the PI's state
    dff: np.ndarray  # (N,) y_p, the lead's output after its D/A
    da: np.ndarray  # (N,) zeros
    dfb: np.ndarray  # (N,) the PI's output, the command
    xhat_hist: np.ndarray  # (N, 0)


def lead_pi_setup(p: LeadPiController, ctx) -> LeadPiState:
    T, N = 1.0 / float(ctx.fs), int(ctx.n_ticks)
    A, B, C, D = lead_state_space(p.lead_numerator, p.lead_denominator)
    la, lb, lc, ld = (float(np.asarray(m).item()) for m in tustin_ss(A, B, C, D, T))
    pa, pb, pc, pd = (float(np.asarray(m).item()) for m in tustin_ss(0.0, 1.0, p.ki, p.kp, T))
    conv = p.converters
    limit = math.inf if conv is None or conv.saturation is None else float(conv.saturation)
    quantum = 0.0 if conv is None or conv.quantum is None else float(conv.quantum)
    return LeadPiState(la, lb, lc, ld, pa, pb, pc, pd, limit, quantum, np.zeros(2), ctx.history(N), ctx.zeros(N),
                       ctx.history(N), np.zeros((N, 0)))


class LeadPiBlock(ControllerBlock):
    """``lead_pi``: the RTHS benchmark's phase lead on d and PI on the error (Silva et al. 2020)."""

    name = "lead_pi"
    Params = LeadPiController
    State = LeadPiState
    histories = CONTROLLER_HISTORIES
    setup = staticmethod(lead_pi_setup)

    @staticmethod
    def step(s, k, d, dm, f):
        u = d[k]
        y = s.lc * s.z[0] + s.ld * u
        s.z[0] = s.la * s.z[0] + s.lb * u
        yp = dac(y, s.limit, s.quantum)
        e = convert(yp - dm, s.limit, s.quantum)
        dc = s.pc * s.z[1] + s.pd * e
        s.z[1] = s.pa * s.z[1] + s.pb * e
        s.dff[k] = yp
        s.dfb[k] = dc
        return dc


BLOCKS = {b.name: b for b in (LeadPiBlock,)}
