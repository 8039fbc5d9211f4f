"""Python API for one closed-loop run: validate, allocate, call the kernel, wrap the result."""

from dataclasses import dataclass, field
from time import perf_counter

import numpy as np

from .controllers import ControllerSpec, NoneController, build_controller, n_params
from .kernels import tracking as TK
from .plant import PlantParams, plant_consts

STATUS_WORDS = {TK.STATUS_OK: "ok", TK.STATUS_NONFINITE: "diverged", TK.STATUS_STROKE: "diverged",
                TK.STATUS_BOUND: "diverged", TK.STATUS_ERROR: "diverged"}
STATUS_REASONS = {TK.STATUS_OK: "", TK.STATUS_NONFINITE: "non-finite command, plant or structure state",
                  TK.STATUS_STROKE: "piston beyond the stroke limit",
                  TK.STATUS_BOUND: "a floor displacement beyond the structure's bound",
                  TK.STATUS_ERROR: "tracking error beyond plant.error_limit"}
PLANT_MODES = {"servo_hydraulic": TK.PLANT_SERVO, "ideal": TK.PLANT_IDEAL}


def error_limit(plant: PlantParams) -> float:
    return float("inf") if plant.error_limit is None else float(plant.error_limit)


def sensor_noise_arrays(plant: PlantParams, n: int):
    """(noisy flag, noise on d^m, noise on the force) for the kernel."""
    if not plant.sensor_noise.active:
        return 0, np.zeros(1), np.zeros(1)
    nd, nf = plant.sensor_noise.draw(n)
    return 1, nd, nf


def no_frame():
    """Size-1 placeholders for the kernel's NS arguments (prescribed tracking)."""
    one = np.zeros(1)
    return TK.FrameArrays(Phi=np.zeros((1, 1)), Psi=np.zeros((1, 1)), ga=one.copy(), gf=one.copy(), y=one.copy(),
                          y_prev=one.copy(), y_next=one.copy(), ag=one.copy(), floors=np.zeros((1, 1)))


@dataclass
class TrackingResult:
    """Time histories of one tracking run (SI units), truncated at a divergence.

    ``xhat`` is (N, q) with the estimated additive-error parameters after each tick
    (empty columns for controllers that estimate nothing).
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
    status: str = "ok"
    reason: str = ""
    fail_time_s: float = float("nan")
    kernel_s: float = 0.0
    n_ticks: int = field(init=False)

    def __post_init__(self):
        self.n_ticks = len(self.dm)

    @property
    def t(self):
        return np.arange(self.n_ticks) / self.fs


def simulate_tracking(d, fs: float, controller: ControllerSpec = NoneController(type="none"),
                      plant: PlantParams = PlantParams(), substeps: int = 2) -> TrackingResult:
    """Track the desired displacement ``d`` [m] at ``fs`` [Hz] through the nonlinear plant.

    Parameters
    ----------
    d : (N,) desired displacement [m], sampled at ``fs``.
    fs : controller rate [Hz].
    controller : a validated controller spec (:mod:`rths.controllers`).
    plant : plant parameters (:class:`rths.plant.PlantParams`).
    substeps : RK4 sub-steps per controller tick.
    """
    d = np.ascontiguousarray(d, dtype=np.float64)
    if d.ndim != 1 or len(d) < 2:
        raise ValueError(f"d: expected a 1-D array of at least 2 samples, found shape {d.shape}")
    if not np.all(np.isfinite(d)):
        raise ValueError("d: expected finite values, found NaN or inf")
    if fs <= 0 or substeps < 1:
        raise ValueError(f"expected fs > 0 and substeps >= 1, found fs={fs}, substeps={substeps}")
    N = len(d)
    c, a = build_controller(controller, fs, N)
    P = plant_consts(plant)
    s = np.zeros(6)
    dm = np.full(N, np.nan)
    force = np.full(N, np.nan)
    t0 = perf_counter()
    status, k_stop = TK.run_tracking(d, float(fs), int(substeps), P, PLANT_MODES[plant.model],
                                     float(plant.stroke_limit), c, a, s, dm, force, 0, 0.0, no_frame(),
                                     *sensor_noise_arrays(plant, N), error_limit(plant))
    kernel_s = perf_counter() - t0
    q = n_params(controller)
    n = k_stop
    return TrackingResult(
        fs=fs, d=d[:n], dc=a.dc[:n], dm=dm[:n], force=force[:n], dff=a.dff[:n], da=a.da[:n],
        dfb=a.dfb[:n], xhat=a.xhat_hist[:n, :q], status=STATUS_WORDS[status], reason=STATUS_REASONS[status],
        fail_time_s=float("nan") if status == TK.STATUS_OK else k_stop / fs, kernel_s=kernel_s,
    )
