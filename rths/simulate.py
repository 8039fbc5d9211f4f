"""Python API for one closed-loop run: choose the blocks, set them up, run their composed loop.

The loop itself is :mod:`rths.blocks.compose`; this module maps the config's plant,
controller and sensor settings to blocks and wraps the loop's histories as a result.
"""

from dataclasses import dataclass, field

import numpy as np

from .blocks.builtin import BUILTIN
from .blocks.compose import Composition
from .blocks.protocol import Context
from .blocks.run import run_composition
from .blocks.user import block_of
from .controllers import ControllerSpec, NoneController
from .model_base import DEFAULT_SUBSTEPS
from .plant import PlantParams
from .status import REASONS, RUN_STATUS, LoopStatus, RunStatus


def error_limit(plant: PlantParams) -> float:
    return float("inf") if plant.error_limit is None else float(plant.error_limit)


def plant_composition(plant: PlantParams, sensors=()):
    """(plant block, its parameters, [(sensor block, parameters)]) of a plant config: the
    built-in model or a user's plant block, then its sensor noise, then ``sensors``."""
    if plant.block is not None:
        pblock, pparams = block_of(plant.block, "plant")
    else:
        pblock, pparams = BUILTIN["plant"][plant.model], plant
    chain = []
    if plant.sensor_noise.active:
        chain.append((BUILTIN["sensor"]["white_noise"], plant.sensor_noise))
    for spec in sensors:
        if getattr(spec, "type", None) in BUILTIN["sensor"]:  # rths.sensors: band_limited_noise, converter
            if spec.enabled:
                chain.append((BUILTIN["sensor"][spec.type], spec))
        else:
            chain.append(block_of(spec, "sensor"))
    return pblock, pparams, chain


def controller_of(spec):
    """(block, parameters) of a controller spec: a built-in by its type, or a user's block."""
    if getattr(spec, "type", None) == "block":
        return block_of(spec, "controller")
    return BUILTIN["controller"][spec.type], spec


def compose(controller, plant: PlantParams, sensors=(), substructure=None):
    """The composition of a run and each block's parameters."""
    pblock, pparams, chain = plant_composition(plant, sensors)
    cblock, cparams = controller_of(controller)
    sub = None if substructure is None else substructure[0]
    comp = Composition(pblock, cblock, [b for b, _ in chain], sub)
    params = {"plant": pparams, "controller": cparams, "sensors": [p for _, p in chain],
              "substructure": None if substructure is None else substructure[1]}
    return comp, params


# history columns every tracking result carries (zeros where a controller has no such term)
FIXED_HISTORIES = ("dff_m", "da_m", "dfb_m")


@dataclass
class TrackingResult:
    """Time histories of one tracking run (SI units), truncated at a divergence.

    ``xhat`` is (N, q) with the estimated additive-error parameters after each tick
    (empty columns for controllers that estimate nothing); ``histories`` holds what a user
    block declares besides (column -> (N,) or (N, m) array).
    """

    fs: float
    d: np.ndarray
    dc: np.ndarray
    dm: np.ndarray
    force: np.ndarray
    dff: np.ndarray
    da: np.ndarray
    dfb: np.ndarray
    xhat: np.ndarray
    status: str = RunStatus.OK.value  # a RunStatus's value
    reason: str = ""
    fail_time_s: float = float("nan")
    kernel_s: float = 0.0
    histories: dict = field(default_factory=dict)
    capacity_limit: float = float("nan")  # the capacity limit reached (a capacity status), in its SI unit
    capacity_value: float = float("nan")  # the actuator's force, position or velocity that reached it
    x_true: np.ndarray | None = None  # the true piston position where a sensor measures (else it is dm)
    n_ticks: int = field(init=False)

    def __post_init__(self):
        self.n_ticks = len(self.dm)

    @property
    def t(self):
        return np.arange(self.n_ticks) / self.fs


def block_histories(block, state, n) -> dict:
    """{column: its first n rows} of the histories a block declares."""
    return {col: getattr(state, fname)[:n] for col, fname in block.histories.items()}


_RESERVED_HISTORIES = frozenset({"t_s", "d_m", "dc_m", "dm_m", "force_n", "x_m", *FIXED_HISTORIES, "xhat"})
"""The history table's own columns (rths.run.execute): no block history may take them."""


def result_fields(loop, fs):
    """The TrackingResult fields of a finished loop (the histories its controller declares, and
    those of a user's other blocks)."""
    n = loop.k_stop
    cblock = dict(loop.blocks)["controller"]
    cstate = loop.states[[role for role, _ in loop.blocks].index("controller")]
    hist = block_histories(cblock, cstate, n)
    fixed = {k: hist.pop(k, np.zeros(n)) for k in FIXED_HISTORIES}
    xhat = hist.pop("xhat", np.zeros((n, 0)))
    # a user's plant, sensor or substructure keeps its declared histories too (the built-ins'
    # are the loop's own columns: the frame's floors are vRTHS's ns_floor columns)
    for (role, block), state in zip(loop.blocks, loop.states):
        if role == "controller" or block.__module__.startswith("rths."):
            continue
        for col, values in block_histories(block, state, n).items():
            if col in hist or col in _RESERVED_HISTORIES:
                raise ValueError(f"{role} block {block.name!r}: history column {col!r} is taken (by the "
                                 f"controller or the loop); expected another name in its histories")
            hist[col] = values
    culprit = loop.user_culprit()
    reason = REASONS[loop.status] + (f" ({culprit})" if culprit else "")
    if loop.capacity_value == loop.capacity_value:  # a capacity status: the limit and the value in the reason too
        reason += f": {loop.capacity_value:.6g} at t = {n / fs:.6g} s (limit {loop.capacity_limit:.6g})"
    return {"fs": fs, "d": loop.d[:n], "dc": loop.dc[:n], "dm": loop.dm[:n], "force": loop.force[:n],
            "dff": fixed["dff_m"], "da": fixed["da_m"], "dfb": fixed["dfb_m"], "xhat": xhat,
            "status": RUN_STATUS[loop.status].value, "reason": reason,
            "fail_time_s": float("nan") if loop.status == LoopStatus.OK else n / fs,
            "kernel_s": loop.kernel_s, "histories": hist, "capacity_limit": loop.capacity_limit,
            "capacity_value": loop.capacity_value,
            "x_true": None if loop.x_true is None else loop.x_true[:n]}


@dataclass
class PreparedRun:
    """A run ready for its loop: the blocks, their parameters, the context and the inputs, and
    how the loop's result becomes the run's result (an ensemble runs many of these at once)."""

    comp: object
    params: dict
    ctx: object
    d: np.ndarray
    stroke_limit: float
    error_limit: float
    finish: object  # callable(LoopResult) -> TrackingResult
    capacity: tuple = (None, None, None)  # the actuator's force, stroke and velocity limits (None: off)

    def run(self):
        return self.finish(run_composition(self.comp, self.params, self.ctx, self.d, self.stroke_limit,
                                           self.error_limit, self.capacity))


def capacity_limits(plant: PlantParams, comp) -> tuple:
    """The actuator's capacity limits of a run (``plant.capacity``), checked against its plant block:
    a force or velocity limit needs a plant that reports them (its ``actuator(s)``)."""
    limits = plant.capacity.limits
    if (limits[0] is not None or limits[2] is not None) and "actuator" not in comp.plant.functions():
        which = " and ".join(n for n, v in (("force_n", limits[0]), ("velocity_m_s", limits[2])) if v is not None)
        raise ValueError(f"plant.capacity.{which}: the plant block {comp.plant.name!r} reports no actuator force and "
                         f"velocity (it defines no actuator(s) -> (force, velocity)); expected null there, or a "
                         f"plant block that defines actuator()")
    return limits


def prepare_tracking(d, fs: float, controller: ControllerSpec = NoneController(type="none"),
                     plant: PlantParams = PlantParams(), substeps: int = DEFAULT_SUBSTEPS, sensors=(),
                     seed: int | None = None) -> PreparedRun:
    """:func:`simulate_tracking`, up to the loop; ``seed``: the run's seed for its blocks' set-ups
    (``Context.seed``: a perturbation's sample seed, where the run has one)."""
    d = np.ascontiguousarray(d, dtype=np.float64)
    if d.ndim != 1 or len(d) < 2:
        raise ValueError(f"d: expected a 1-D array of at least 2 samples, found shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("d: expected finite values, found NaN or inf")
    if fs <= 0 or substeps < 1:
        raise ValueError(f"expected fs > 0 and substeps >= 1, found fs={fs}, substeps={substeps}")
    comp, params = compose(controller, plant, sensors)
    ctx = Context(float(fs), len(d), int(substeps), seed)
    return PreparedRun(comp, params, ctx, d, float(plant.stroke_limit), error_limit(plant),
                       lambda loop: TrackingResult(**result_fields(loop, fs)), capacity_limits(plant, comp))


def simulate_tracking(d, fs: float, controller: ControllerSpec = NoneController(type="none"),
                      plant: PlantParams = PlantParams(), substeps: int = DEFAULT_SUBSTEPS,
                      sensors=()) -> TrackingResult:
    """Track the desired displacement ``d`` [m] at ``fs`` [Hz] through the plant.

    Parameters
    ----------
    d : (N,) desired displacement [m], sampled at ``fs``.
    fs : controller rate [Hz].
    controller : a validated controller spec (:mod:`rths.controllers`), a user block's included.
    plant : plant parameters (:class:`rths.plant.PlantParams`).
    substeps : plant sub-steps per controller tick.
    sensors : sensor blocks after the plant's sensor noise, in order (:data:`rths.sensors.SensorSpec`:
        the built-in noise and converters, or a user's blocks).
    """
    return prepare_tracking(d, fs, controller, plant, substeps, sensors).run()
