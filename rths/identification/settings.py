"""The identification study's settings (model-spec 5): the chirp, the input mode, the orders,
the delay test, the error-model and KF-ADC settings, or a measured file instead of the plant."""

from typing import Literal

from pydantic import BaseModel, Field, model_validator

from ..measured.files import MeasuredInput
from ..model_base import STRICT_MODEL
from ..signals import ChirpSignal


class _Frozen(BaseModel):
    model_config = STRICT_MODEL


class DelayTest(_Frozen):
    """Uncompensated sine for the delay by cross-correlation (spec 5.3; also the PE delay)."""

    frequency_hz: float = Field(2.0, gt=0)
    amplitude_m: float = Field(0.005, gt=0)
    duration_s: float = Field(30.0, gt=0)


class ErrorModelSettings(_Frozen):
    """x0 of the additive-error FIR (spec 5.4): d^e = d^m - G0 d^c on [d^c_k .. d^c_{k-q+1}]."""

    nominal_order: int = Field(2, ge=1, le=4, description="identified G0 order used for d^0")
    q: int = Field(4, ge=2, le=5)
    P0: float = Field(1.0, gt=0, description="initial covariance of the Kalman pass (times I)")
    R: float = Field(1e-4, gt=0, description="measurement variance of the Kalman pass [m^2]")


class KfAdcSettings(_Frozen):
    """KF-ADC theta0 (spec 3.6): d^c_{k-1} ~ theta' [d^m_k, d^m_{k-L}, .., d^m_{k-(q-1)L}] by least squares."""

    q: int = Field(4, ge=2, le=8)
    spacing: int = Field(1, ge=1, description="tap spacing L [ticks]: the kf_adc controller's `spacing`")


def _every_order() -> list[Literal[1, 2, 3, 4]]:
    return [1, 2, 3, 4]


class IdentificationSettings(_Frozen):
    signal: ChirpSignal = ChirpSignal(type="chirp", f0_hz=0.1, f1_hz=10.0, amplitude_m=0.005, duration_s=60.0)
    input: Literal["continuous", "held"] = Field(
        "continuous", description="continuous: the chirp evaluated inside the sub-steps; held: ZOH samples"
    )
    orders: list[Literal[1, 2, 3, 4]] = Field(default_factory=_every_order, min_length=1)
    frf_band_hz: tuple[float, float] | None = Field(
        None, description="band of the frequency-response fit; default the chirp's [f0, f1]"
    )
    nperseg: int = Field(8192, ge=64, description="Welch segment length of the spectra")
    max_rel_std_err: float = Field(0.5, gt=0, description="a coefficient less certain than this is ill-determined")
    min_residual_gain: float = Field(
        0.1, ge=0, lt=1,
        description="an order whose residual is not this fraction below the next lower order's is 'weak'",
    )
    delay_test: DelayTest = DelayTest()
    error_model: ErrorModelSettings = ErrorModelSettings()
    kfadc: KfAdcSettings = KfAdcSettings()
    data: MeasuredInput | None = Field(
        None, description="identify from a measured file (command in, measured displacement out) instead of "
                          "the simulated plant; signal and input are then unused (rths.identification.measured)")

    @model_validator(mode="after")
    def _band(self):
        band = self.frf_band_hz
        if self.data is not None and band is not None and not (0 < band[0] < band[1]):
            raise ValueError(f"frf_band_hz: expected 0 < low < high, found {list(self.frf_band_hz)}")
        lo_c, hi_c = sorted((self.signal.f0_hz, self.signal.f1_hz))
        if hi_c <= lo_c:
            raise ValueError("signal: expected f1_hz != f0_hz (a chirp must sweep a band)")
        if self.frf_band_hz is not None and self.data is None:
            lo, hi = self.frf_band_hz
            if not (0 < lo < hi):
                raise ValueError(f"frf_band_hz: expected 0 < low < high, found {list(self.frf_band_hz)}")
            if lo < lo_c * (1 - 1e-9) or hi > hi_c * (1 + 1e-9):
                raise ValueError(
                    f"frf_band_hz: the chirp sweeps {lo_c:g}-{hi_c:g} Hz and does not excite "
                    f"{lo:g}-{hi:g} Hz; expected a band inside the chirp's"
                )
        if len(set(self.orders)) != len(self.orders):
            raise ValueError(f"orders: expected distinct orders, found {self.orders}")
        if self.error_model.nominal_order not in self.orders:
            raise ValueError(
                f"error_model.nominal_order: expected one of the identified orders {self.orders}, "
                f"found {self.error_model.nominal_order}"
            )
        return self

    @property
    def band(self):
        return self.frf_band_hz or tuple(sorted((self.signal.f0_hz, self.signal.f1_hz)))
