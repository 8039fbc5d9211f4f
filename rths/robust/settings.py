"""Settings of the robustness studies: ``tune:`` (robust calibration of a controller's
parameters) and ``sensitivity:`` (Sobol indices of an indicator to the plant parameters).

Kept light (pydantic only): the config schema imports it.
"""

from typing import Literal

from pydantic import BaseModel, Field, StrictBool, model_validator

from ..model_base import STRICT_MODEL

INDICATOR_PATTERN = r"^(j\d+_[a-z0-9_]+|ate_(max|mean)_mm)$"


class FailurePenalty(BaseModel):
    """``{penalty: VALUE}``: a failed run (diverged or error) counts as this indicator value."""

    model_config = STRICT_MODEL
    penalty: float = Field(description="the indicator value a failed run counts as")


class ObjectiveSpec(BaseModel):
    """``objective: {indicator, statistic: mean | quantile | max, q, failure: inf | {penalty: X}}``:
    a statistic of one indicator over every run of a trial (records x plant samples x noise
    seeds). A failed run is never dropped: it counts as +inf (``failure: inf``, the default, so
    that one divergence makes a mean or a max infinite) or as the penalty."""

    model_config = STRICT_MODEL
    indicator: str = Field("j2_nrms_pct", pattern=INDICATOR_PATTERN, description="an indicator column")
    statistic: Literal["mean", "quantile", "max"] = "mean"
    q: float | None = Field(None, gt=0, lt=1, description="the quantile (statistic: quantile)")
    failure: Literal["inf"] | FailurePenalty = Field("inf", description="inf, or {penalty: VALUE}")
    bootstrap: int = Field(1000, ge=10, le=100_000, description="bootstrap resamples of the plant samples "
                                                                  "for the objective's interval")
    level: float = Field(0.95, gt=0, lt=1, description="confidence level of the interval")

    @model_validator(mode="after")
    def _q(self):
        if self.statistic == "quantile" and self.q is None:
            raise ValueError("statistic quantile: expected q, the quantile in (0, 1)")
        if self.statistic != "quantile" and self.q is not None:
            raise ValueError(f"q: only with statistic quantile, found statistic {self.statistic}")
        return self

    @property
    def penalty(self) -> float:
        return float("inf") if self.failure == "inf" else float(self.failure.penalty)

    def describe(self) -> str:
        stat = f"q{self.q:g}" if self.statistic == "quantile" else self.statistic
        return f"{stat} {self.indicator}"


class ParamRange(BaseModel):
    """A tuned parameter: ``{low, high}`` (``log: true`` searches log(value)) or ``{choices: [...]}``."""

    model_config = STRICT_MODEL
    low: float | None = None
    high: float | None = None
    log: StrictBool = False
    choices: list[int | float | str] | None = Field(None, min_length=1)

    @model_validator(mode="after")
    def _form(self):
        if self.choices is not None:
            if self.low is not None or self.high is not None or self.log:
                raise ValueError("expected {low, high, log} or {choices}, not both")
            if len({repr(c) for c in self.choices}) != len(self.choices):
                raise ValueError(f"choices: expected distinct values, found {self.choices}")
            return self
        if self.low is None or self.high is None:
            raise ValueError("expected low and high (or choices)")
        if not self.low < self.high:
            raise ValueError(f"expected low < high, found {self.low}, {self.high}")
        if self.log and self.low <= 0:
            raise ValueError(f"log: expected low > 0, found {self.low}")
        return self

    def from_unit(self, u: float):
        """The value at ``u`` in [0, 1] (the unit cube the CMA-ES and DE drivers search)."""
        import math

        u = min(max(float(u), 0.0), 1.0)
        if self.choices is not None:
            return self.choices[min(int(u * len(self.choices)), len(self.choices) - 1)]
        low, high = self.low, self.high
        assert low is not None and high is not None  # without choices: both (the validator)
        if self.log:
            return float(math.exp(math.log(low) + u * (math.log(high) - math.log(low))))
        return float(low + u * (high - low))


class OptimiserSpec(BaseModel):
    """``optimiser: {name, trials, seed}``: Optuna's TPE sampler, CMA-ES (the ``cma`` package) or
    scipy's differential evolution; each is seeded, so a tune is reproducible."""

    model_config = STRICT_MODEL
    name: Literal["optuna-tpe", "cma", "differential_evolution"] = "optuna-tpe"
    trials: int = Field(ge=1, le=100_000, description="evaluations (each a set of runs)")
    seed: int = Field(0, ge=0, le=2**32 - 1, description="the optimiser's seed")
    popsize: int | None = Field(None, ge=2, le=10_000, description="cma, differential_evolution: population "
                                                                       "size (default: the library's)")
    startup_trials: int = Field(10, ge=1, le=10_000, description="optuna-tpe: random trials before TPE")


class TuneSpec(BaseModel):
    """``tune: {controller, params, objective, optimiser}``: robust calibration of one controller's
    parameters over every case and plant sample of the study (see README, "Robustness")."""

    model_config = STRICT_MODEL
    controller: str = Field(description="the controller whose parameters are tuned")
    params: dict[str, ParamRange] = Field(min_length=1, description="controller field -> search range")
    objective: ObjectiveSpec = ObjectiveSpec()
    optimiser: OptimiserSpec
    baseline: StrictBool = Field(True, description="also evaluate the configured values (objective and interval)")


class SobolRange(BaseModel):
    """An uncertain parameter of a sensitivity study: uniform on ``[low, high]`` or on
    ``centre * (1 -/+ rel)`` (centre: the configured value)."""

    model_config = STRICT_MODEL
    low: float | None = None
    high: float | None = None
    rel: float | None = Field(None, gt=0, lt=1)

    @model_validator(mode="after")
    def _form(self):
        if (self.rel is None) == (self.low is None or self.high is None) or \
                (self.rel is not None and (self.low is not None or self.high is not None)):
            raise ValueError("expected {low, high} or {rel}")
        if self.rel is None and not self.low < self.high:
            raise ValueError(f"expected low < high, found {self.low}, {self.high}")
        return self

    def bounds(self, centre):
        if self.rel is not None:
            lo, hi = centre * (1 - self.rel), centre * (1 + self.rel)
            return [min(lo, hi), max(lo, hi)]
        return [self.low, self.high]


class SensitivitySpec(BaseModel):
    """``sensitivity: {params, samples, indicator, ...}``: Saltelli / Sobol sampling of the
    uncertain parameters (SALib), every sample a run of each case and controller, and the Sobol
    first-order and total indices of the indicator with bootstrap intervals."""

    model_config = STRICT_MODEL
    params: dict[str, SobolRange] = Field(min_length=1, description="dotted key -> {low, high} or {rel}")
    samples: int = Field(ge=2, le=65_536, description="N, base samples (a power of 2); runs per case and "
                                                        "controller: N (D + 2), D parameters")
    indicator: str = Field("j2_nrms_pct", pattern=INDICATOR_PATTERN)
    failure: Literal["inf"] | FailurePenalty = Field(
        "inf", description="a failed run: inf (the indices are then not computed) or {penalty: VALUE}")
    resamples: int = Field(100, ge=10, le=10_000, description="bootstrap resamples of the intervals")
    level: float = Field(0.95, gt=0, lt=1)

    @model_validator(mode="after")
    def _power_of_two(self):
        if self.samples & (self.samples - 1):
            raise ValueError(f"samples: expected a power of 2 (Sobol sequence), found {self.samples}")
        return self


def tuned_axes(tune) -> dict:
    """``{param: dotted key}`` of a tune: ``kp -> controllers.proposed.kp``."""
    return {name: f"controllers.{tune.controller}.{name}" for name in tune.params}


def configured_values(config) -> dict:
    """The tuned parameters' values as configured (the baseline a tune is compared with)."""
    spec = config.controllers[config.tune.controller]
    return {name: getattr(spec, name) for name in config.tune.params}
