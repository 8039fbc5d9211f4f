"""The study configuration: one frozen, typed schema (pydantic models), and :class:`Study`,
a loaded study with its expanded runs.

A study YAML names signals and controllers; every (signal, controller) pair is a run, and an
optional ``sweep`` of dotted keys multiplies them (cartesian product).
"""

import math
import sys
from pathlib import Path
from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, Discriminator, Field, Tag, field_validator, model_validator

from ..controllers import ControllerSpec
from ..dotted import DottedKeyError, _list_index, dotted_value
from ..ground_motions import RecordSpec
from ..indicators import IndicatorSettings
from ..model_base import DEFAULT_SAMPLE_RATE_HZ, DEFAULT_SUBSTEPS, STRICT_MODEL
from ..plant import PlantParams
from ..robust.settings import INDICATOR_PATTERN
from ..sensors import SensorSpec
from ..signals import SignalSpec
from ..silva2020 import PartitionSpec
from ..structures import StructureSpec
from ..sweep import SweepError, perturbation_group, sweep_groups

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"


class Distribution(BaseModel):
    """``{dist: normal, mean, std | rel_std}`` or ``{dist: uniform, low, high | rel}``; a missing
    mean or range is centred on the parameter's configured value."""

    model_config = STRICT_MODEL
    dist: Literal["normal", "uniform"]
    mean: float | None = None
    std: float | None = Field(None, ge=0)
    rel_std: float | None = Field(None, ge=0, description="std as a fraction of the centre")
    low: float | None = None
    high: float | None = None
    rel: float | None = Field(None, ge=0, description="uniform on centre * (1 -/+ rel)")

    @model_validator(mode="after")
    def _complete(self):
        if self.dist == "normal":
            if (self.std is None) == (self.rel_std is None) or self.low is not None or self.high is not None \
                    or self.rel is not None:
                raise ValueError("normal: expected std or rel_std (one of them), and optionally mean")
        else:
            given = (self.low is not None, self.high is not None, self.rel is not None)
            if given not in ((True, True, False), (False, False, True)) or self.std is not None \
                    or self.rel_std is not None or self.mean is not None:
                raise ValueError("uniform: expected low and high, or rel")
            if self.low is not None and self.high <= self.low:
                raise ValueError(f"uniform: expected low < high, found {self.low}, {self.high}")
        return self

    def problem(self, base):
        """Why the draws around the configured value ``base`` cannot be made in finite numbers
        (a range or spread beyond the floats: 1e308 * (1 + rel)), or None."""

        if self.dist == "normal":
            centre = self.mean if self.mean is not None else base
            spread = self.std if self.std is not None else self.rel_std * abs(centre)
            values = {"mean": centre, "std": spread}
        elif self.rel is not None:
            values = {"low": base * (1 - self.rel), "high": base * (1 + self.rel)}
        else:
            values = {"low": self.low, "high": self.high}
        if self.dist == "uniform":
            values["high - low"] = values["high"] - values["low"]
        bad = [k for k, v in values.items() if not math.isfinite(v)]
        if bad:
            shown = ", ".join(f"{k} {v:g}" for k, v in values.items())
            return (f"the {self.dist} distribution around {base:g} has {shown}; expected finite numbers (a smaller "
                    f"{'rel' if self.rel is not None else 'rel_std' if self.rel_std is not None else 'range'})")
        return None

    def draw(self, rng, base):
        if self.dist == "normal":
            centre = self.mean if self.mean is not None else base
            std = self.std if self.std is not None else self.rel_std * abs(centre)
            return rng.normal(centre, std)
        if self.rel is not None:
            return rng.uniform(base * (1 - self.rel), base * (1 + self.rel))
        return rng.uniform(self.low, self.high)


class PerturbSpec(BaseModel):
    """``perturb: {samples: N, params: {dotted.key: distribution}}``: N seeded draws, each a
    group of runs; the draw's seed (from the study ``seed``) is stored in the ``seed`` column."""

    model_config = STRICT_MODEL
    samples: int = Field(ge=1, le=100_000)
    params: dict[str, Distribution] = Field(min_length=1)
    include_nominal: bool = Field(
        False, description="true: a nominal trial (the configured values) before the draws; the column `trial` "
                           "numbers them, 0 the nominal, 1..samples the draws")


class SelectSpec(BaseModel):
    """``select: {minimize: j3_peak_pct, controller: proposed}``: the sweep point whose metric,
    averaged over the study's signals and records, is smallest; written to selection.json and
    usable by later studies as ``{from: study:NAME, selected: AXIS}``."""

    model_config = STRICT_MODEL
    minimize: str = Field(pattern=INDICATOR_PATTERN, description="an indicator column")
    controller: str | None = Field(None, description="only this controller's runs")


class ComparisonSpec(BaseModel):
    """``comparison:`` of a perturbed study: the paired summary ``paired.parquet``
    (:mod:`rths.results.paired`): per controller and indicator, the mean (ok runs), quantiles
    (failures as +inf), the failure rate and the win rates of each pair, with percentile
    bootstrap intervals over the samples."""

    model_config = STRICT_MODEL
    indicators: list[str] | None = Field(
        None, min_length=1, description="indicator columns (default: j2_nrms_pct, j3_peak_pct and, in vRTHS, "
                                        "j4_nrms_floor1_pct and the floor-1 peak: j7_peak_floor1_pct, "
                                        "j5_peak_floor1_pct in the silva2020 profile)")
    quantiles: list[float] = Field([0.5, 0.9, 0.95], min_length=1, description="quantiles, each in (0, 1)")
    bootstrap: int = Field(1000, ge=10, le=100_000, description="bootstrap resamples of the samples (seeded "
                                                                  "from the study seed)")
    level: float = Field(0.95, gt=0, lt=1, description="confidence level of the intervals")

    @field_validator("indicators")
    @classmethod
    def _indicator_names(cls, v):
        import re

        for name in v or []:
            if not re.match(INDICATOR_PATTERN, name):
                raise ValueError(f"expected indicator columns (j2_nrms_pct, ate_max_mm, ...), found {name!r}")
        return v

    @field_validator("quantiles")
    @classmethod
    def _quantiles(cls, v):
        for q in v:
            if not 0 < q < 1:
                raise ValueError(f"expected quantiles in (0, 1), found {q}")
        return v


class _RunStudy(BaseModel):
    """What tracking and vRTHS studies share: rate, plant, indicators, controllers, sweep."""

    model_config = STRICT_MODEL

    study: str = Field(pattern=NAME_PATTERN, description="name; results go to DIR/<study>/")
    description: str = ""
    sample_rate_hz: float = Field(DEFAULT_SAMPLE_RATE_HZ, gt=0, description="controller rate f_s [Hz]")
    substeps: int = Field(DEFAULT_SUBSTEPS, ge=1, le=4096,
                          description="RK4 plant sub-steps per controller tick (default measured, README)")
    plant: PlantParams = PlantParams()
    indicators: IndicatorSettings = IndicatorSettings()
    controllers: dict[str, ControllerSpec] = Field(min_length=1)
    sweep: dict[str, Any] = Field(default_factory=dict, description="dotted key -> values (rths.sweep)")
    save_histories: Any = Field(
        False, description="true: every run's time histories; a list: only the runs of these signals "
                           "or vRTHS cases (e.g. dis1, el_centro@0.4g, or a record name for all its scalings)"
    )
    select: Optional["SelectSpec"] = Field(None, description="after the runs, pick the sweep point minimising a metric")
    seed: int = Field(0, ge=0, description="study seed: every random draw of the study derives from it")
    perturb: PerturbSpec | None = None
    comparison: ComparisonSpec = Field(ComparisonSpec(), description="the paired summary of a perturbed study")
    sensors: list[SensorSpec] = Field(
        default_factory=list, description="sensor / converter blocks between plant and controller, after "
                                          "plant.sensor_noise, in order: {type: band_limited_noise}, "
                                          "{type: converter} (rths.sensors) or {block: FILE.py:CLASS, ...}")

    @field_validator("controllers")
    @classmethod
    def _names(cls, v):
        _check_names(v)
        return v

    @field_validator("save_histories")
    @classmethod
    def _histories(cls, v):
        if isinstance(v, bool) or (isinstance(v, list) and all(isinstance(x, str) for x in v)):
            return v
        raise ValueError(f"expected true, false or a list of signal / vRTHS case names, found {v!r}")

    @field_validator("sweep")
    @classmethod
    def _sweep_values(cls, v):
        try:
            sweep_groups(v)
        except SweepError as exc:
            raise ValueError(f"{exc.key}: {exc}") from None
        return v

    @property
    def axes(self):
        """The sweep's (and perturbation's) dotted keys: one results column each."""
        return [k for keys, _ in self.groups() for k in keys]

    def groups(self):
        """The sweep groups, plus the perturbation's draws as one more group."""
        groups = sweep_groups(self.sweep)
        if self.perturb is not None:
            base = {k: dotted_value(self, k) for k in self.perturb.params}
            groups.append(perturbation_group(self.perturb, base, self.seed))
        return groups

    @model_validator(mode="after")
    def _perturbed_keys_are_numbers(self):
        if self.perturb is not None:
            for key in self.perturb.params:
                if key.split(".")[0] in ("study", "sweep", "perturb", "seed", "select", "comparison"):
                    raise ValueError(f"perturb.params.{key}: cannot perturb {key.split('.')[0]!r}")
                if _dotted_problem(self, key):
                    raise ValueError(f"perturb.params.{key}: {_dotted_problem(self, key)}")
                value = dotted_value(self, key)
                if not isinstance(value, (int, float)) or isinstance(value, bool):
                    raise ValueError(f"perturb.params.{key}: expected a numeric parameter, found {value!r}")
                problem = self.perturb.params[key].problem(value) if abs(value) <= sys.float_info.max \
                    else f"expected a value within the floats (at most {sys.float_info.max:g}), found {value!r:.30}"
                if problem:
                    raise ValueError(f"perturb.params.{key}: {problem}")
        return self

    @model_validator(mode="after")
    def _select_needs_sweep(self):
        if self.select is not None:
            if not self.sweep:
                raise ValueError("select: expected a sweep to select from, found none")
            if self.select.controller is not None and self.select.controller not in self.controllers:
                raise ValueError(f"select.controller: no controller named {self.select.controller!r}")
        return self


def _dotted_problem(model, key):
    """Why a dotted key addresses no value of a validated config (a list element beyond its end:
    ``sensors.3.force_power`` with three sensors), or None."""
    node, parts = model, key.split(".")
    for i, part in enumerate(parts):
        if isinstance(node, (list, tuple)):
            try:
                node = node[_list_index(list(node), part, parts[:i])]
            except DottedKeyError as exc:
                return str(exc)
        elif isinstance(node, dict):
            node = node.get(part)
        else:
            node = getattr(node, part, None)
    return None


def _check_names(mapping):
    import re

    for name in mapping:
        if not re.match(NAME_PATTERN, name):
            raise ValueError(f"name {name!r}: expected letters, digits, '_', '.', '-'")


class ScalingSpec(BaseModel):
    """``{pga_g: [...]}`` (scale each record to these PGAs) or ``{factor: [...]}``."""

    model_config = STRICT_MODEL
    pga_g: list[float] | None = Field(None, min_length=1, description="target PGAs [g]")
    factor: list[float] | None = Field(None, min_length=1, description="scale factors [-]")

    def model_post_init(self, _):
        if (self.pga_g is None) == (self.factor is None):
            raise ValueError("expected exactly one of pga_g or factor")
        for v in self.pga_g or self.factor:
            if not v > 0:
                raise ValueError(f"expected positive values, found {v}")

    @property
    def mode(self):
        return "pga_g" if self.pga_g is not None else "factor"

    @property
    def values(self):
        return self.pga_g if self.pga_g is not None else self.factor


def _partition_form(v):
    """The union tag of ``vrths.partition``: the shorthand (text) or the mapping; anything else is
    neither (one error saying both forms, not one per form)."""
    if isinstance(v, str):
        return PARTITION_SHORTHAND
    return PARTITION_MAPPING if isinstance(v, (dict, PartitionSpec)) else None


PARTITION_SHORTHAND, PARTITION_MAPPING = "PartitionShorthand", "PartitionSpec"  # tags; not keys of the data


class VrthsSettings(BaseModel):
    """Virtual RTHS (``vrths:`` of a study): every record at every scaling, every controller."""

    model_config = STRICT_MODEL

    structure: StructureSpec = StructureSpec(preset="paper_3story")
    integrator: Literal["cdm", "zoh"] = Field("cdm", description="NS and reference integrator (model-spec 4.4)")
    bound_m: float = Field(1.0, gt=0, description="|floor displacement| beyond this is a divergence [m]")
    records: dict[str, RecordSpec] = Field(min_length=1)
    scaling: ScalingSpec = ScalingSpec(pga_g=[0.4])
    pad_s: float = Field(0.0, ge=0, description="seconds of zero ground motion appended (free vibration); with "
                                                "the benchmark's partition, default: the protocol's (published 0, "
                                                "rths 10)")
    duration_s: float | None = Field(None, gt=0, description="part of each record used (default: all)")
    partition: Annotated[
        Annotated[Literal["silva2020"], Tag(PARTITION_SHORTHAND)] | Annotated[PartitionSpec, Tag(PARTITION_MAPPING)],
        Discriminator(_partition_form, custom_error_type="partition_form",
                      custom_error_message="expected silva2020 or {type: silva2020, specimen, force_delay_ticks, m_e, "
                                           "k_e, zeta_e}")] | None = Field(
        None, description="silva2020 (or {type: silva2020, specimen, force_delay_ticks, m_e, k_e, zeta_e}): the RTHS "
                          "benchmark's partition (NS = structure - specimen at DOF 1, the reference the whole linear "
                          "structure); default: the seed paper's (the MR damper in the plant between the ground and "
                          "floor 1)")
    protocol: Literal["published", "rths"] | None = Field(
        None, description="with the benchmark's partition: published (default), the benchmark as its code runs it "
                          "(NS from each trial's drawn specimen, the force one sample late, no padding, both sensors' "
                          "noise from one sequence); rths, rths's earlier choices (NS from the nominal specimen, the "
                          "force at t_k, 10 s of zeros appended, independent noise). Each is a default of one switch: "
                          "partition.specimen, partition.force_delay_ticks, pad_s, the band_limited_noise's streams")

    @field_validator("records")
    @classmethod
    def _record_names(cls, v):
        _check_names(v)
        return v

    @field_validator("partition")
    @classmethod
    def _partition_form(cls, v):
        return PartitionSpec(type=v) if isinstance(v, str) else v  # the shorthand: the published defaults

    @model_validator(mode="after")
    def _partition_fits(self):
        if self.partition is not None:
            from ..silva2020 import partition
            from ..structures import build_structure

            partition(build_structure(self.structure), self.partition)  # ValueError: the NS is no structure
        elif self.protocol is not None:
            raise ValueError(f"protocol: {self.protocol!r} is a protocol of the benchmark's partition; expected "
                             f"vrths.partition: silva2020 with it, found no partition")
        return self


def _protocol_defaults(data):
    """The raw study with the switches its ``vrths.protocol`` sets filled in where the config leaves them
    (the benchmark's partition only; :data:`rths.silva2020.PROTOCOL_DEFAULTS`): every run's parameters
    then hold the switches' values, whichever way they were chosen."""
    from ..silva2020 import PROTOCOL_DEFAULTS

    v = data.get("vrths") if isinstance(data, dict) else None
    if not isinstance(v, dict) or v.get("partition") is None:
        return data
    protocol = v.get("protocol") or "published"
    defaults = PROTOCOL_DEFAULTS.get(protocol) if isinstance(protocol, str) else None
    if defaults is None:
        return data  # the field's own validation names the bad protocol
    v = dict(v)
    part = {"type": v["partition"]} if v["partition"] == "silva2020" else v["partition"]  # else: named as written
    if isinstance(part, dict):
        v["partition"] = {"specimen": defaults["specimen"], "force_delay_ticks": defaults["force_delay_ticks"], **part}
    if "pad_s" not in v:
        v["pad_s"] = defaults["pad_s"]
    data = {**data, "vrths": v}
    sensors = data.get("sensors")
    if isinstance(sensors, list):
        data["sensors"] = [{**x, "streams": defaults["noise_streams"]}
                           if isinstance(x, dict) and x.get("type") == "band_limited_noise" and "streams" not in x
                           else x for x in sensors]
    return data


class StudyConfig(_RunStudy):
    """A study: prescribed ``signals`` and/or ``vrths`` cases, each through every controller
    (see README, "Config reference")."""

    kind: Literal["tracking"] = "tracking"
    signals: dict[str, SignalSpec] = Field(default_factory=dict)
    vrths: VrthsSettings | None = None

    @field_validator("signals")
    @classmethod
    def _signal_names(cls, v):
        _check_names(v)
        return v

    @model_validator(mode="before")
    @classmethod
    def _benchmark_protocol(cls, data):
        return _protocol_defaults(data)

    @model_validator(mode="after")
    def _something_to_run(self):
        if not self.signals and self.vrths is None:
            raise ValueError("expected signals (prescribed displacements) or vrths (virtual RTHS), found neither")
        return self

    @model_validator(mode="after")
    def _drawn_specimen_has_a_plant(self):
        part = self.vrths.partition if self.vrths is not None else None
        if part is not None and part.specimen == "drawn" and self.plant.model != "silva2020":
            raise ValueError(f"vrths.partition.specimen: drawn takes the specimen out of the structure from each "
                             f"run's physical specimen (plant.silva2020); the plant is model {self.plant.model!r}: "
                             f"expected plant.model silva2020, or specimen: nominal")
        return self


class Study:
    """A loaded, validated study: the config, its source, and the expanded runs."""

    def __init__(self, config: StudyConfig, raw: dict, source: str, base_dir: Path, runs: list):
        self.deferred = False  # placeholders stand in for results of an earlier study
        self.config = config
        self.raw = raw
        self.source = source
        self.base_dir = base_dir
        self.runs = runs
        self.lines: dict[tuple[str | int, ...], int] = {}  # line numbers, for errors found later (a tune's trials)

    @property
    def name(self):
        return self.config.study

    @property
    def kind(self):
        return self.config.kind
