"""The offline identification test (model-spec 5; paper Sec. 3.2 and 4.2): the plant driven by a
chirp, the fits, the uncompensated 2 Hz delay, the additive-error x0 (model-spec 5.4), the
KF-ADC theta0 (model-spec 3.6) and the PE delay."""

from dataclasses import dataclass

import numpy as np

from ..blocks.kernels.correlation import lag_products
from ..blocks.kernels.kalman import kf_pass
from ..blocks.kernels.open_loop import run_open_loop
from ..controllers import NoneController
from ..indicators import IndicatorSettings, tracking_indicators
from ..model_base import DEFAULT_SUBSTEPS
from ..plant import PlantParams, plant_consts
from ..signals import ChirpSignal, SineSignal
from ..simulate import simulate_tracking
from ..status import REASONS, RUN_STATUS, RunStatus
from .fit import fit_nominal_models, simulate_model
from .results import USABLE
from .settings import DelayTest, ErrorModelSettings, IdentificationSettings


@dataclass
class IdentificationData:
    fs: float
    u: np.ndarray  # command sampled at t_k [m]
    y: np.ndarray  # measured displacement x(t_k) [m]
    force: np.ndarray  # damper force at t_k [N]
    status: str = RunStatus.OK.value  # a RunStatus's value
    reason: str = ""

    @property
    def t(self):
        return np.arange(len(self.y)) / self.fs


def run_identification_test(sig: ChirpSignal, fs: float, plant: PlantParams = PlantParams(),
                            substeps: int = DEFAULT_SUBSTEPS, input_mode: str = "continuous") -> IdentificationData:
    """Drive the open-loop plant with ``sig``; the input is continuous or held (ZOH).

    ``held``: the samples are held over each tick by the composed loop with the ``none``
    controller, so any plant block can be identified; ``continuous``: the chirp is evaluated at
    every RK4 stage inside the sub-steps (the built-in servo-hydraulic plant only).
    """
    u = sig.generate(fs)
    if input_mode != "continuous":
        # the open-loop test of the plant itself, as the continuous one: no sensor noise, no
        # tracking-error bound (the uncompensated lag is the point of the test)
        from ..plant import SensorNoise

        bare = plant.model_copy(update={"error_limit": None, "sensor_noise": SensorNoise()})
        res = simulate_tracking(u, fs, NoneController(type="none"), bare, substeps)
        return IdentificationData(fs, res.d, res.dm, res.force, res.status, res.reason)
    if plant.block is not None or plant.model != "servo_hydraulic":
        raise ValueError("identification.input: continuous evaluates the chirp inside the servo-hydraulic plant's "
                         "RK4 stages; expected input: held for this plant")
    N = int(round(sig.duration_s * fs))
    y = np.full(N, np.nan)
    force = np.full(N, np.nan)
    t_fine = np.arange(2 * substeps * N + 1) / (2 * substeps * fs)
    status, k = run_open_loop(np.ascontiguousarray(sig.at(t_fine)), float(fs), int(substeps), plant_consts(plant),
                              float(plant.stroke_limit), np.zeros(6), y, force)
    return IdentificationData(fs, u[:k], y[:k], force[:k], RUN_STATUS[status].value, REASONS[status])


def fir_regressors(x, q, first_lag=0, spacing=1):
    """Rows h_k = [x_{k-first_lag}, x_{k-first_lag-L}, ..., x_{k-first_lag-(q-1)L}], L = ``spacing``
    (zeros before the start)."""
    n = len(x)
    H = np.zeros((n, q))
    for j in range(q):
        lag = first_lag + j * spacing
        H[lag:, j] = x[: n - lag] if lag < n else 0.0
    return H


def error_model_x0(u, y, fs, nominal, settings: ErrorModelSettings):
    """x0 by batch LS and by one Kalman pass (model-spec 5.4), on d^e = d^m - G0 d^c."""
    num, den = nominal
    de = y - simulate_model(num, den, u, fs)
    H = fir_regressors(u, settings.q)  # [d^c_k .. d^c_{k-q+1}], the paper's eq. 19
    x_ls = np.linalg.lstsq(H, de, rcond=None)[0]
    xhat = np.zeros(settings.q)
    P = settings.P0 * np.eye(settings.q)
    hist = np.zeros((len(de), settings.q))
    kf_pass(np.ascontiguousarray(H), np.ascontiguousarray(de), xhat, P, settings.R, hist)
    return list(map(float, x_ls)), list(map(float, xhat))


def kfadc_theta0(u, y, q=4, spacing=1):
    """theta0 by LS of d^c_{k-1} on [d^m_k, d^m_{k-L}, .., d^m_{k-(q-1)L}] (the causal KF-ADC form,
    spec 3.6; L = ``spacing``, the controller's tap spacing)."""
    first = q if spacing == 1 else (q - 1) * spacing + 1  # spacing 1: the rows it always used
    H = fir_regressors(y, q, spacing=spacing)[first:]
    z = u[first - 1 : len(u) - 1]
    return list(map(float, np.linalg.lstsq(H, z, rcond=None)[0]))


def delay_by_correlation(test: DelayTest, fs, plant=PlantParams(), substeps=DEFAULT_SUBSTEPS):
    """Uncompensated delay (J1, ms) and its parabolic refinement, on a sine with ZOH commands."""
    sig = SineSignal(type="sine", frequency_hz=test.frequency_hz, amplitude_m=test.amplitude_m,
                     duration_s=test.duration_s)
    res = simulate_tracking(sig.generate(fs), fs, NoneController(type="none"), plant, substeps)
    if res.status != RunStatus.OK:
        return float("nan"), float("nan")
    j1 = tracking_indicators(res.d, res.dm, fs, IndicatorSettings())["j1_delay_ms"]
    h = int(round(j1 * 1e-3 * fs))
    # the same lagged products that J1 maximised, at h - 1, h, h + 1
    L = abs(h) + 1
    sums = np.empty(2 * L + 1)
    lag_products(np.ascontiguousarray(res.d), np.ascontiguousarray(res.dm), L, sums)
    c_m, c_0, c_p = sums[h - 1 + L], sums[h + L], sums[h + 1 + L]
    den = c_m - 2 * c_0 + c_p
    frac = 0.5 * (c_m - c_p) / den if den != 0 else 0.0
    return j1, float(1e3 * (h + frac) / fs)


def identify(settings: IdentificationSettings, fs: float, plant: PlantParams = PlantParams(),
             substeps: int = DEFAULT_SUBSTEPS, base_dir=None):
    """Run the whole offline procedure; returns (data, fits, frf, summary dict).

    With ``settings.data`` the test is a measured file (relative paths from ``base_dir``) and the
    plant is not simulated (:func:`rths.identification.measured.identify_measured`).
    """
    if settings.data is not None:
        from .measured import identify_measured

        return identify_measured(settings, base_dir)
    data = run_identification_test(settings.signal, fs, plant, substeps, settings.input)
    if data.status != RunStatus.OK:
        raise RuntimeError(f"the identification test {data.status} at t = {len(data.y) / fs:.3f} s ({data.reason})")
    fits, frf = fit_nominal_models(data.u, data.y, fs, settings.orders, settings.band, settings.nperseg,
                                   settings.max_rel_std_err, settings.min_residual_gain)
    by_order = {f.order: f for f in fits}
    em = settings.error_model
    nominal = by_order[em.nominal_order]
    if nominal.status in USABLE:
        x0_ls, x0_kf = error_model_x0(data.u, data.y, fs, (nominal.numerator, nominal.denominator), em)
    else:
        x0_ls = x0_kf = None
    delay, delay_refined = delay_by_correlation(settings.delay_test, fs, plant, substeps)
    summary = {
        "delay_2hz_ms": delay,
        "delay_2hz_refined_ms": delay_refined,
        "pe_delay_ms": delay,
        "x0_ls": x0_ls,
        "x0_kf": x0_kf,
        "x0_nominal_order": em.nominal_order,
        "kfadc_theta0": kfadc_theta0(data.u, data.y, settings.kfadc.q, settings.kfadc.spacing),
        "fits": {str(f.order): {"fit_pct": f.fit_pct, "frf_error_pct": f.frf_error_pct, "status": f.status}
                 for f in fits},
    }
    return data, fits, frf, summary
