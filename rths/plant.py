"""Plant parameters (model-spec sections 1-2, Tables 1-2 of the paper) and their kernel form.

Values are SI; Table 1's per-kPa quantities are converted as model-spec section 0 explains.
"""

from typing import Literal, NamedTuple

from pydantic import BaseModel, Field, StrictBool, model_validator

from .model_base import STRICT_MODEL
from .silva2020 import Silva2020Params
from .user_block import UserBlockSpec


class _Frozen(BaseModel):
    model_config = STRICT_MODEL


class ActuatorParams(_Frozen):
    """Servo-hydraulic actuator, eqs. A1-A6 (paper Table 1; m and c_p calibrated, spec 5.2)."""

    CF: float = Field(78.4, gt=0, description="conversion factor, command and LVDT [V/m]")
    GP: float = Field(3.0, ge=0, description="servo proportional gain [-]")
    GD: float = Field(0.0, ge=0, description="servo derivative gain [s]")
    x_vmax: float = Field(2.79e-3, gt=0, description="main-spool stroke [m]")
    K_vp: float = Field(1.06e-5, gt=0, description="pilot valve flow gain [m^3/(s V)]")
    tau_vp: float = Field(1.4e-3, gt=0, description="pilot time constant [s]")
    A_v: float = Field(1.964e-4, gt=0, description="main-stage spool area [m^2]")
    K3: float = Field(3579.13, gt=0, description="spool LVDT sensitivity [V/m]")
    K_v: float = Field(1.64e-2, gt=0, description="flow gain at full stroke, no load [m^3/s]")
    p_s: float = Field(1.9e7, gt=0, description="supply pressure [Pa]")
    C_l: float = Field(1.3e-11, ge=0, description="leakage coefficient [m^3/(s Pa)]")
    K_a: float = Field(7.56e-13, gt=0, description="compressibility V_t/(4 beta_e) [m^3/Pa]")
    A: float = Field(8.212e-3, gt=0, description="piston area [m^2]")
    m: float = Field(80.0, gt=0, description="moving mass (calibrated, spec 5.2) [kg]")
    c_p: float = Field(0.0, ge=0, description="piston viscous damping [N s/m]")


class DamperParams(_Frozen):
    """Bouc-Wen MR damper, spec 2.1 (paper eq. 16 corrected, Table 2; i and i_max per spec 2.2)."""

    C: float = Field(5000.0, ge=0, description="Bouc-Wen C [1/m]")
    beta: float = Field(200.0, ge=0, description="Bouc-Wen beta [1/m]")
    gamma: float = Field(200.0, ge=0, description="Bouc-Wen gamma [1/m]")
    n: float = Field(2.0, ge=1, description="Bouc-Wen exponent [-]")
    zeta_a: float = Field(4250.0, description="zeta(i) = zeta_a + zeta_b (i - 1.2 i_max)^2 [N]")
    zeta_b: float = Field(-27.78, description="[N/A^2]")
    lambda_a: float = Field(1400.0, description="lambda(i) = lambda_a + lambda_b i [N s/m]")
    lambda_b: float = Field(1000.0, description="[N s/(m A)]")
    i: float = Field(0.0, ge=0, description="current (calibrated, spec 5.2) [A]")
    i_max: float = Field(10.0, gt=0, description="maximum current (inferred, spec 2.2) [A]")
    enabled: StrictBool = Field(True, description="false removes the damper (no force)")

    @property
    def zeta(self) -> float:
        return self.zeta_a + self.zeta_b * (self.i - 1.2 * self.i_max) ** 2

    @property
    def lam(self) -> float:
        return self.lambda_a + self.lambda_b * self.i


class SensorNoise(_Frozen):
    """White noise on the measured displacement and force (model-spec Defaults: off by default).

    Drawn in Python from ``numpy.random.default_rng(seed)`` (never inside a kernel), so a run
    with the same settings sees the same noise. In a study, a missing ``seed`` is derived from
    the study seed and the run's perturbation sample (:func:`rths.study.expand.noise_seed`): every
    controller of a sample sees the same noise, every sample its own.
    """

    displacement_rms_m: float = Field(0.0, ge=0, description="RMS of the noise on d^m [m]")
    force_rms_n: float = Field(0.0, ge=0, description="RMS of the noise on the measured force [N]")
    seed: int | None = Field(None, ge=0, le=2**63 - 1,
                                description="seed of the noise; default: from the study seed and the run's sample")

    @property
    def active(self) -> bool:
        return self.displacement_rms_m > 0 or self.force_rms_n > 0

    def draw(self, n):
        """(noise on d^m, noise on the force), each (n,)."""
        import numpy as np

        rng = np.random.default_rng(0 if self.seed is None else self.seed)
        return self.displacement_rms_m * rng.standard_normal(n), self.force_rms_n * rng.standard_normal(n)


class ActuatorCapacity(_Frozen):
    """The actuator's capacity (``plant.capacity``): a run whose actuator force, piston stroke or
    piston velocity reaches a limit ends there with its own status (``force_capacity``,
    ``stroke_capacity``, ``velocity_capacity``), the limit, the value and the time in its row: a
    result, not a divergence. Each limit is off when null. The benchmark plant (``model: silva2020``)
    checks its force limit by default (its evaluation refuses a run whose actuator force reaches
    8900 N: ``silva2020.force_limit_n``); the stroke and velocity limits are a rig's, off by default."""

    force_n: float | None = Field(None, gt=0, description="|actuator force| reaching this ends the run [N]; "
                                                             "model silva2020: default its force_limit_n")
    stroke_m: float | None = Field(None, gt=0, description="|piston position| reaching this ends the run [m]")
    velocity_m_s: float | None = Field(None, gt=0, description="|piston velocity| reaching this ends the run [m/s]")

    @property
    def limits(self):
        """(force, stroke, velocity), None where off: the loop's order (rths.blocks.status CAP_*)."""
        return (self.force_n, self.stroke_m, self.velocity_m_s)

    @property
    def active(self) -> bool:
        return any(v is not None for v in self.limits)


class PlantParams(_Frozen):
    """The control plant: actuator, damper and the divergence bound."""

    model: Literal["servo_hydraulic", "ideal", "silva2020"] = Field(
        "servo_hydraulic",
        description="servo_hydraulic: model-spec 1; ideal: the piston reaches d^c_k at t_k+1, moving linearly; "
                    "silva2020: the RTHS benchmark's transfer system and specimen (plant.silva2020)",
    )
    actuator: ActuatorParams = ActuatorParams()
    damper: DamperParams = DamperParams()
    stroke_limit: float = Field(0.125, gt=0, description="|d^m| beyond this is a divergence [m]")
    error_limit: float | None = Field(
        None, gt=0, description="|d - d^m| beyond this ends the run as diverged [m]; none: no bound")
    capacity: ActuatorCapacity = Field(
        ActuatorCapacity(), description="the actuator's force, stroke and velocity limits: reaching one ends the run "
                                        "with its own status (null: off; model silva2020: force_n its force limit)")
    sensor_noise: SensorNoise = SensorNoise()
    block: UserBlockSpec | None = Field(
        None, description="a user's plant block instead of the built-in model: `block: FILE.py:CLASS` with its "
                          "parameters in `params:` (docs/extending.md)")
    silva2020: Silva2020Params | None = Field(
        None, description="model silva2020: the benchmark's transfer system (defaults: its nominal values)")

    @model_validator(mode="before")
    @classmethod
    def _silva2020_defaults(cls, data):
        # model silva2020 always carries its parameters (so that perturb: and sweep: reach them)
        if isinstance(data, dict) and data.get("model") == "silva2020" and data.get("silva2020") is None:
            data = {**data, "silva2020": {}}
        # the benchmark's evaluation refuses a run whose actuator force reaches its force limit: its
        # capacity limit unless the config gives one (null: off)
        if isinstance(data, dict) and data.get("model") == "silva2020":
            cap = data.get("capacity")
            if cap is None or (isinstance(cap, dict) and "force_n" not in cap):
                limit = data["silva2020"].get("force_limit_n", 8900.0) if isinstance(data["silva2020"], dict) \
                    else getattr(data["silva2020"], "force_limit_n", 8900.0)
                data = {**data, "capacity": {**(cap or {}), "force_n": limit}}
        return data

    @model_validator(mode="after")
    def _silva2020_only_there(self):
        if self.silva2020 is not None and self.model != "silva2020":
            raise ValueError(f"silva2020: applies to model silva2020, found model {self.model!r}")
        return self


class PlantConsts(NamedTuple):
    """Kernel-side plant constants (all float64, SI). Built by :func:`rths.plant.plant_consts`."""

    gp_cf: float  # GP * CF, servo proportional gain from metres to volts [V/m]
    gd_cf: float  # GD * CF [V s/m]
    x_vmax: float  # spool stroke [m]
    K_vp: float  # pilot flow gain [m^3/(s V)]
    tau_vp: float  # pilot time constant [s]
    A_v: float  # spool area [m^2]
    K3: float  # spool LVDT gain [V/m]
    K_v: float  # rated flow [m^3/s]
    p_s: float  # supply pressure [Pa]
    C_l: float  # leakage [m^3/(s Pa)]
    K_a: float  # compressibility [m^3/Pa]
    A: float  # piston area [m^2]
    m: float  # moving mass [kg]
    c_p: float  # piston viscous damping [N s/m]
    C_bw: float  # Bouc-Wen C [1/m]
    beta: float  # Bouc-Wen beta [1/m]
    gamma: float  # Bouc-Wen gamma [1/m]
    n_bw: float  # Bouc-Wen exponent n [-]
    zeta: float  # zeta(i) [N]
    lam: float  # lambda(i) [N s/m]


def plant_consts(p: PlantParams) -> PlantConsts:
    """Kernel constants from validated parameters."""
    a, dmp = p.actuator, p.damper
    on = 1.0 if dmp.enabled else 0.0
    return PlantConsts(
        gp_cf=a.GP * a.CF,
        gd_cf=a.GD * a.CF,
        x_vmax=a.x_vmax,
        K_vp=a.K_vp,
        tau_vp=a.tau_vp,
        A_v=a.A_v,
        K3=a.K3,
        K_v=a.K_v,
        p_s=a.p_s,
        C_l=a.C_l,
        K_a=a.K_a,
        A=a.A,
        m=a.m,
        c_p=a.c_p,
        C_bw=on * dmp.C,  # no damper: E_v stays 0 too
        beta=on * dmp.beta,
        gamma=on * dmp.gamma,
        n_bw=dmp.n,
        zeta=on * dmp.zeta,
        lam=on * dmp.lam,
    )


def linearised_unloaded_massless_tf(a: ActuatorParams):
    """G(s) = K w_sv / tau / (s^3 + s^2/tau + (w_sv/tau) s + K w_sv/tau), spec 1.2.

    Returns (num, den) with highest power first. Valid with no damper, m, K_a, C_l -> 0.
    """
    K = a.GP * a.CF * a.K_v / (a.K3 * a.x_vmax * a.A)
    w_sv = a.K3 * a.K_vp / a.A_v
    tau = a.tau_vp
    return [K * w_sv / tau], [1.0, 1.0 / tau, w_sv / tau, K * w_sv / tau]


def linearised_state_space(p: PlantParams):
    """Linearisation of eqs. A1-A6 at rest, damper viscous term only (E_v frozen at 0).

    States (q_p, x_v, p_L, x, v); input x_c; output x. With the damper disabled this is the
    "linearised, unloaded plant" of spec 1.2 including mass and compressibility.
    Returns (A, B, C, D) as nested lists.
    """
    a = p.actuator
    lam = p.damper.lam if p.damper.enabled else 0.0
    kq = a.K_v / a.x_vmax  # dQ_L/dx_v at p_L = 0
    A = [
        [-1 / a.tau_vp, -a.K_vp * a.K3 / a.tau_vp, 0.0, -a.K_vp * a.GP * a.CF / a.tau_vp,
         -a.K_vp * a.GD * a.CF / a.tau_vp],
        [1 / a.A_v, 0.0, 0.0, 0.0, 0.0],
        [0.0, kq / a.K_a, -a.C_l / a.K_a, 0.0, -a.A / a.K_a],
        [0.0, 0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, a.A / a.m, 0.0, -(a.c_p + lam) / a.m],
    ]
    B = [[a.K_vp * a.GP * a.CF / a.tau_vp], [0.0], [0.0], [0.0], [0.0]]
    C = [[0.0, 0.0, 0.0, 1.0, 0.0]]
    D = [[0.0]]
    return A, B, C, D
