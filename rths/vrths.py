"""Virtual RTHS (paper Sec. 3.3.2, model-spec 4.3-4.4): a shear frame (the numerical
substructure, NS) with the physical substructure (the MR damper in the plant) between the
ground and floor 1, compared with a reference structure in which the damper model is driven
directly by the frame's floor 1 (no actuator, no delay).

NS and reference use the same integrator, step and ground-motion discretisation:

* ``cdm`` (default): central difference at f_s, the paper's Sec. 4.1;
* ``zoh``: the exact ZOH discretisation of the state space at f_s (a_g and f held over a step).
"""

from dataclasses import dataclass, field

import numpy as np

from .blocks.kernels import frame as KF
from .controllers import ControllerSpec, NoneController
from .ground_motions import ANALYTIC_RECORD_SPECS, load_record, on_grid, resample, scale_by, scale_to_pga
from .model_base import DEFAULT_SUBSTEPS
from .plant import PlantParams, plant_consts
from .simulate import TrackingResult, block_histories, capacity_limits, compose, error_limit, result_fields
from .status import REASONS, RUN_STATUS, LoopStatus, RunStatus
from .structures import ShearFrame, state_space

INTEGRATORS = ("cdm", "zoh")


@dataclass
class FrameRecursion:
    """y_{k+1} = Phi y_k + Psi y_{k-1} + ga a_g,k + gf f_k, and where to read the floors."""

    Phi: np.ndarray
    Psi: np.ndarray
    ga: np.ndarray
    gf: np.ndarray
    y0: np.ndarray
    y_prev0: np.ndarray
    vel_index: int  # index of floor 1's velocity in y, -1 when y holds displacements only
    n_floors: int


def frame_recursion(frame: ShearFrame, fs: float, integrator: str = "cdm", ag0: float = 0.0,
                    ground_mass=None) -> FrameRecursion:
    """The discrete NS / reference step at ``fs`` for a frame starting at rest.

    ``ag0`` is the ground acceleration at t = 0: the central-difference start needs
    x_{-1} = x_0 - dt v_0 + dt^2/2 a_0 with a_0 = -iota a_g(0) (at rest, no damper force).
    ``ground_mass`` (default the frame's M) is the mass the ground acceleration acts on,
    -ground_mass iota a_g: the whole structure's M for a partitioned NS (:mod:`rths.silva2020`).
    """
    n = frame.n
    dt = 1.0 / fs
    M, C, K = frame.M, frame.C, frame.K
    e1 = np.zeros(n)
    e1[0] = 1.0
    # the ground load per unit of the frame's mass: iota, or M^-1 M_g iota for a partition
    load = frame.influence if ground_mass is None else np.linalg.solve(M, np.asarray(ground_mass) @ frame.influence)
    if integrator == "cdm":
        Kh = M / dt**2 + C / (2 * dt)
        Phi = np.linalg.solve(Kh, 2 * M / dt**2 - K)
        Psi = -np.linalg.solve(Kh, M / dt**2 - C / (2 * dt))
        ga = -np.linalg.solve(Kh, M @ frame.influence if ground_mass is None
                              else np.asarray(ground_mass) @ frame.influence)
        gf = -np.linalg.solve(Kh, e1)
        y0 = np.zeros(n)
        y_prev0 = 0.5 * dt**2 * (-load * ag0)
        vel = -1
    elif integrator == "zoh":
        from scipy import signal as sps  # only here: worker processes start faster without it

        ss = state_space(frame)
        if ground_mass is not None:
            ss.B[n:, 0] = -load
        Ad, Bd, _, _, _ = sps.cont2discrete((ss.A, ss.B, ss.C, ss.D), dt, method="zoh")
        Phi, Psi = Ad, np.zeros_like(Ad)
        ga, gf = Bd[:, 0].copy(), Bd[:, 1].copy()
        y0, y_prev0 = np.zeros(2 * n), np.zeros(2 * n)
        vel = n
    else:
        raise ValueError(f"integrator: expected one of {INTEGRATORS}, found {integrator!r}")
    c = np.ascontiguousarray
    return FrameRecursion(c(Phi), c(Psi), c(ga), c(gf), c(y0), c(y_prev0), vel, n)


@dataclass
class ReferenceResult:
    floors: np.ndarray  # (N, n) floor displacements [m]
    force: np.ndarray  # (N,) damper force [N]
    status: str = RunStatus.OK.value  # a RunStatus's value
    reason: str = ""
    fail_time_s: float = float("nan")


def simulate_reference(frame: ShearFrame, ag, fs: float, plant: PlantParams = PlantParams(),
                       integrator: str = "cdm", substeps: int = DEFAULT_SUBSTEPS,
                       bound: float = 1.0) -> ReferenceResult:
    """The reference structure under ``ag`` [m/s^2 at t_k]: the damper model of ``plant``
    (with its current, or none when the damper is disabled) driven by floor 1."""
    ag = np.ascontiguousarray(ag, dtype=np.float64)
    N = len(ag)
    rec = frame_recursion(frame, fs, integrator, float(ag[0]))
    y, y_prev = rec.y0.copy(), rec.y_prev0.copy()
    floors = np.full((N, rec.n_floors), np.nan)
    force = np.full(N, np.nan)
    status, k = KF.run_reference(ag, float(fs), int(substeps), plant_consts(plant), rec.vel_index, float(bound),
                                 rec.Phi, rec.Psi, rec.ga, rec.gf, y, y_prev, np.zeros_like(y), floors, force)
    fail = float("nan") if status == LoopStatus.OK else k / fs
    return ReferenceResult(floors[:k], force[:k], RUN_STATUS[status].value, REASONS[status], fail)


@dataclass
class VrthsResult(TrackingResult):
    """A tracking result whose desired displacement came from the NS, plus the floors."""

    ns_floors: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    ref_floors: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    ref_force: np.ndarray = field(default_factory=lambda: np.zeros(0))


def simulate_partition_reference(frame: ShearFrame, ag, fs: float, integrator: str = "cdm",
                                 bound: float = 1.0) -> ReferenceResult:
    """The reference of a partitioned vRTHS (:mod:`rths.silva2020`): the whole linear structure
    (M, C, K, the specimen included) under ``ag``, no actuator and no force."""
    return simulate_reference(frame, ag, fs, PlantParams(damper={"enabled": False}), integrator, 1, bound)


def substructure_block(partitioned: bool):
    """The numerical substructure's block of a vRTHS run: the shear frame, or the benchmark's
    partitioned frame (``vrths.partition``)."""
    from .blocks.builtin.substructures import ShearFrameBlock, Silva2020PartitionBlock

    return Silva2020PartitionBlock if partitioned else ShearFrameBlock


def prepare_vrths(frame: ShearFrame, ag, fs: float, controller: ControllerSpec = NoneController(type="none"),
                  plant: PlantParams = PlantParams(), substeps: int = DEFAULT_SUBSTEPS, integrator: str = "cdm",
                  bound: float = 1.0, reference: ReferenceResult | None = None, sensors=(), partition=None,
                  seed: int | None = None):
    """:func:`simulate_vrths`, up to the loop (a :class:`rths.simulate.PreparedRun`).

    The NS floor-1 displacement is the desired displacement of the tracking loop, and the NS
    is driven by the ground motion and the damper force measured in the plant. The reference
    structure (computed here unless given) shares the integrator and ground motion.

    ``partition`` (a :class:`rths.silva2020.PartitionSpec`): the benchmark's partition instead,
    the NS ``frame`` minus the specimen at DOF 1 (the run's physical specimen, ``plant.silva2020``,
    with ``specimen: drawn``; the partition's nominal one with ``nominal``), driven by -M iota a_g and
    the measured force ``partition.force_delay_ticks`` late; the reference the whole linear ``frame``.
    """
    ag = np.ascontiguousarray(ag, dtype=np.float64)
    if ag.ndim != 1 or len(ag) < 2 or not np.all(np.isfinite(ag)):
        raise ValueError("ag: expected a 1-D finite array of at least 2 samples")
    N = len(ag)
    from .blocks.builtin.substructures import FrameParams
    from .blocks.protocol import Context
    from .simulate import PreparedRun

    if partition is None:
        if reference is None:
            reference = simulate_reference(frame, ag, fs, plant, integrator, substeps, bound)
        rec = frame_recursion(frame, fs, integrator, float(ag[0]))
    else:
        from .silva2020 import partition as split

        if reference is None:
            reference = simulate_partition_reference(frame, ag, fs, integrator, bound)
        if partition.specimen == "drawn":
            if plant.silva2020 is None:
                raise ValueError(f"partition.specimen: drawn takes the specimen from the plant's (plant.silva2020); "
                                 f"the plant is model {plant.model!r}: expected model silva2020, or specimen: nominal")
            partition = partition.of_specimen(plant.silva2020)
        ns, _ = split(frame, partition)
        rec = frame_recursion(ns, fs, integrator, float(ag[0]), ground_mass=frame.M)
    block = substructure_block(partition is not None)
    comp, params = compose(controller, plant, sensors, (block, FrameParams()))
    delay = 0 if partition is None else int(partition.force_delay_ticks)
    ctx = Context(float(fs), N, int(substeps), seed, extra={"recursion": rec, "ag": ag, "bound": bound,
                                                      "force_delay_ticks": delay})

    def finish(loop):
        fields = result_fields(loop, fs)
        ns_floors = block_histories(block, loop.states[-1], loop.k_stop)["ns_floor"]
        if reference.status != RunStatus.OK and not fields["fail_time_s"] <= reference.fail_time_s:
            # J4.. compare with the reference: a reference that diverged first ends the run too
            fields.update(status=RunStatus.DIVERGED.value, reason=f"the reference structure: {reference.reason}",
                          fail_time_s=reference.fail_time_s, capacity_limit=float("nan"), capacity_value=float("nan"))
        return VrthsResult(**fields, ns_floors=ns_floors, ref_floors=reference.floors, ref_force=reference.force)

    return PreparedRun(comp, params, ctx, np.zeros(N), float(plant.stroke_limit), error_limit(plant), finish,
                       capacity_limits(plant, comp))


def simulate_vrths(frame: ShearFrame, ag, fs: float, controller: ControllerSpec = NoneController(type="none"),
                   plant: PlantParams = PlantParams(), substeps: int = DEFAULT_SUBSTEPS, integrator: str = "cdm",
                   bound: float = 1.0, reference: ReferenceResult | None = None, sensors=(),
                   partition=None) -> VrthsResult:
    """Virtual RTHS of ``frame`` under the ground acceleration ``ag`` (sampled at ``fs``); see
    :func:`prepare_vrths` (``partition``: the RTHS benchmark's, :mod:`rths.silva2020`)."""
    return prepare_vrths(frame, ag, fs, controller, plant, substeps, integrator, bound, reference, sensors,
                         partition).run()


# --------------------------------------------------------------------------------------------
# config side


def prepare_ground_motion(spec, base_dir, fs, name, pga_g=None, factor=None, pad_s=0.0, duration_s=None):
    """Load, scale (to a PGA in g or by a factor) and resample a record onto the f_s grid.

    An analytic record (chirp, sine) is evaluated at the grid's own t_k = k / f_s instead of
    resampled (:func:`rths.ground_motions.on_grid`): the same count floor(T f_s) + 1, rest
    beyond its end and ``pad_s`` of zeros, and a PGA scaling taken on those samples."""
    gm = load_record(spec, base_dir, name=name, fs=fs)
    gm = scale_to_pga(gm, pga_g) if pga_g is not None else scale_by(gm, factor if factor is not None else 1.0)
    place = on_grid if isinstance(spec, ANALYTIC_RECORD_SPECS) else resample
    return place(gm, fs, duration_s=duration_s, pad_s=pad_s), gm
