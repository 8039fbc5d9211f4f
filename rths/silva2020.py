"""The RTHS benchmark of Silva et al. (2020): its transfer system (a linear servo-hydraulic actuator
with control-structure interaction driving a specimen, the actuator force saturated), and the
partition of a building case into the numerical substructure (NS) and the specimen at DOF 1.

Signal flow of the transfer system (the benchmark's Simulink model, ``x`` the true specimen
displacement, ``u`` the command [m])::

    e = gain u - x
    servo-valve   xv'' + b1 xv' + b2 xv = a1b0 e
    actuator      F' + a3 F = xv - a2 x'                (control-structure interaction)
    saturation    F_s = clip(F, -force_limit, force_limit)
    specimen      m_e x'' + c_e x' + k_e x = F_s,        c_e = 2 zeta_e sqrt(k_e m_e)

Without saturation x/u = gain Gs G0 / (1 + Gs G0), Gs = a1b0 / (s^2 + b1 s + b2),
G0 = Ga Ge / (1 + Ga Ge a2 s), Ga = 1/(s + a3), Ge = 1/(m_e s^2 + c_e s + k_e): fifth order,
all-pole (DC gain 1.00751, poles -8.00 +/- 421.81j, -184.0 +/- 229.91j, -48.21 at the nominal values).

The measured force is f = m_e x'' + c_e x' + k_e x of the plant's own states (which equals F_s).

Config side only (pydantic, numpy); the plant block is :mod:`rths.blocks.builtin.silva2020`.
"""

import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from .model_base import STRICT_MODEL


class Silva2020Params(BaseModel):
    """The benchmark's transfer system (``plant: {model: silva2020, silva2020: {...}}``); defaults are
    the nominal values of Silva et al. (2020). b1, b2, a3 and k_e are the perturbed ones of the
    benchmark's Monte Carlo (``perturb:``); c_e follows k_e (zeta_e fixed)."""

    model_config = STRICT_MODEL

    gain: float = Field(1.0261, gt=0, description="command gain [-]")
    a1b0: float = Field(2.1283e13, gt=0, description="servo-valve gain a1 b0")
    a2: float = Field(4.2297e6, ge=0, description="control-structure interaction (velocity feedback) a2")
    b1: float = Field(425.0, description="servo-valve b1 [1/s] (perturbed: N(425, 3.3))")
    b2: float = Field(9.9976e4, description="servo-valve b2 [1/s^2] (perturbed: N(9.9976e4, 3.3e3))")
    a3: float = Field(3.3, description="actuator pole a3 [1/s] (perturbed: N(3.3, 1.3))")
    m_e: float = Field(29.13, gt=0, description="specimen mass [kg]")
    k_e: float = Field(1.19e6, gt=0, description="specimen stiffness [N/m] (perturbed: N(1.19e6, 5e4))")
    zeta_e: float = Field(0.0097, ge=0, description="specimen damping ratio [-]; c_e = 2 zeta_e sqrt(k_e m_e)")
    force_limit_n: float = Field(8900.0, gt=0, description="the actuator force saturates at +/- this [N]")
    substeps: int | None = Field(None, ge=1, le=4096,
                                    description="RK4 sub-steps per tick (default: the study's substeps)")

    @property
    def c_e(self) -> float:
        """Specimen damping 2 zeta_e sqrt(k_e m_e) [N s/m] (114.22 at the nominal values)."""
        return 2.0 * self.zeta_e * math.sqrt(self.k_e * self.m_e)


def linear_state_space(p: Silva2020Params):
    """(A, B, C) of the transfer system without saturation: states (xv, xv', F, x, x'), input u,
    output x."""
    m, c, k = p.m_e, p.c_e, p.k_e
    A = np.array([[0.0, 1.0, 0.0, 0.0, 0.0],
                  [-p.b2, -p.b1, 0.0, -p.a1b0, 0.0],
                  [1.0, 0.0, -p.a3, 0.0, -p.a2],
                  [0.0, 0.0, 0.0, 0.0, 1.0],
                  [0.0, 0.0, 1.0 / m, -k / m, -c / m]])
    B = np.array([0.0, p.a1b0 * p.gain, 0.0, 0.0, 0.0])
    C = np.array([0.0, 0.0, 0.0, 1.0, 0.0])
    return A, B, C


def transfer_function(p: Silva2020Params):
    """(num, den), highest power first, of x/u without saturation, assembled from the blocks:
    gain a1b0 / ((s^2 + b1 s + b2) ((s + a3)(m_e s^2 + c_e s + k_e) + a2 s) + a1b0)."""
    servo = np.array([1.0, p.b1, p.b2])
    act_spec = np.polymul([1.0, p.a3], [p.m_e, p.c_e, p.k_e]) + np.array([0.0, 0.0, p.a2, 0.0])
    den = np.polyadd(np.polymul(servo, act_spec), [p.a1b0])
    return np.array([p.gain * p.a1b0]), den


PROTOCOLS = ("published", "rths")
"""The benchmark's protocols (``vrths.protocol``): what each sets, switch by switch, unless the config
sets the switch itself (:data:`PROTOCOL_DEFAULTS`)."""

PROTOCOL_DEFAULTS = {
    # as the benchmark's code runs it (Silva et al. 2020; its Simulink model and scripts)
    "published": {"specimen": "drawn", "force_delay_ticks": 1, "pad_s": 0.0, "noise_streams": "shared"},
    # rths's choices before it reproduced the published protocol: the numerical substructure built
    # from the nominal specimen (what a lab that does not know its specimen's true stiffness does),
    # the force measured at t_k driving the step from t_k (the explicit scheme's own timing), 10 s
    # of free vibration appended, independent LVDT and load-cell noise
    "rths": {"specimen": "nominal", "force_delay_ticks": 0, "pad_s": 10.0, "noise_streams": "independent"},
}


class PartitionSpec(BaseModel):
    """``vrths.partition: silva2020`` (or ``{type: silva2020, specimen, force_delay_ticks, m_e, k_e,
    zeta_e}``): the benchmark's partition of the structure into the specimen at DOF 1 (M_E, C_E, K_E,
    only their (1,1) entries) and the numerical substructure M_N = M - M_E, C_N = C - C_E,
    K_N = K - K_E, driven by the ground acceleration (-M iota a_g, the whole structure's mass: the
    specimen moves relative to the ground) and by the measured force. The reference is the whole
    structure (M, C, K) without actuator.

    ``specimen``: ``drawn`` takes M_E, C_E, K_E from the run's physical specimen (``plant.silva2020``:
    each trial's drawn k_e and its c_e, as the benchmark builds them), so that NS + specimen is the
    reference structure in every trial; ``nominal`` takes them from ``m_e``, ``k_e``, ``zeta_e`` here
    (the nominal specimen: a perturbed trial's NS and physical specimen then add up to another
    structure than the reference). ``force_delay_ticks``: the measured force reaches the NS this many
    loop samples late: 1, the benchmark's Simulink unit delay (the step over [t_k, t_k+1) is driven by
    the force measured at t_k-1); 0, by the force measured at t_k. Both default to the study's
    ``vrths.protocol`` (:data:`PROTOCOL_DEFAULTS`)."""

    model_config = STRICT_MODEL
    type: Literal["silva2020"] = "silva2020"
    specimen: Literal["drawn", "nominal"] = Field(
        "drawn", description="drawn: the NS less the run's physical specimen (plant.silva2020: each trial's drawn "
                             "k_e, the benchmark's); nominal: less m_e, k_e, zeta_e given here")
    force_delay_ticks: int = Field(
        1, ge=0, le=64, description="loop samples between the force measured and the NS step it drives: 1 the "
                                    "benchmark's unit delay, 0 the force at t_k drives the step from t_k")
    m_e: float = Field(29.13, ge=0, description="specimen mass taken out of M at DOF 1 (specimen: nominal) [kg]")
    k_e: float = Field(1.19e6, ge=0, description="specimen stiffness taken out of K at DOF 1 (specimen: nominal) [N/m]")
    zeta_e: float = Field(0.0097, ge=0, description="specimen damping ratio (specimen: nominal); "
                                                    "C_E = 2 zeta_e sqrt(k_e m_e)")

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, v):
        return {"type": v} if isinstance(v, str) else v

    @property
    def c_e(self) -> float:
        return 2.0 * self.zeta_e * math.sqrt(self.k_e * self.m_e)

    def of_specimen(self, plant: "Silva2020Params") -> "PartitionSpec":
        """This partition with the specimen it takes out: the run's physical one (``specimen: drawn``:
        ``plant``'s m_e, k_e, zeta_e) or the nominal one given here."""
        if self.specimen != "drawn":
            return self
        return self.model_copy(update={"m_e": plant.m_e, "k_e": plant.k_e, "zeta_e": plant.zeta_e})


def partition(frame, spec: PartitionSpec):
    """(NS frame, specimen matrices (M_E, C_E, K_E)) of ``frame`` (a :class:`rths.structures.ShearFrame`).

    Raises ValueError when the NS left is not a structure (M_N or K_N not positive definite).
    """
    from .structures import ShearFrame

    n = frame.n
    ME, CE, KE = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
    ME[0, 0], CE[0, 0], KE[0, 0] = spec.m_e, spec.c_e, spec.k_e
    MN, CN, KN = frame.M - ME, frame.C - CE, frame.K - KE
    for key, A in (("M", MN), ("K", KN)):
        lam = float(np.linalg.eigvalsh(0.5 * (A + A.T))[0])
        if not lam > 0:
            raise ValueError(f"partition: {key} - {key}_E is not positive definite (smallest eigenvalue {lam:.6g}): "
                             f"the specimen is larger than the structure's DOF 1")
    return ShearFrame(MN, CN, KN, f"{frame.name}_ns"), (ME, CE, KE)
