"""How a study names a record (a file, a synthetic record, a chirp or sine, a built-in one) and turns
it into a :class:`GroundMotion`; the built-in records shipped as package data."""

import dataclasses
import functools
import hashlib
import json
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
from pydantic import BaseModel, Discriminator, Field, StrictInt, Tag, computed_field, field_validator, model_validator

from ..errors import ConfigError, InputFileError
from ..model_base import STRICT_MODEL
from .analytic import (
    DEFAULT_RATE_HZ,
    MAX_ANALYTIC_DURATION_S,
    MAX_ANALYTIC_FREQUENCY_HZ,
    chirp_acceleration,
    grid_times,
    sine_acceleration,
)
from .motion import SUPPORTED_FORMATS, GroundMotion
from .readers import read_csv_record, read_record
from .synthetic import MAX_SYNTHETIC_SAMPLES, _too_many_samples, synthetic_record

# ----------------------------------------------------------------------------------------------
# config models
# ----------------------------------------------------------------------------------------------


class _Frozen(BaseModel):
    model_config = STRICT_MODEL


class FileRecordSpec(_Frozen):
    """A record read from a file (``.csv``, ``.mat``, ``.at2``); a relative path is taken from
    the config file's folder."""

    type: Literal["file"]
    path: str = Field(min_length=1, description="record file; format by extension")
    variable: str | None = Field(None, description="MATLAB variable (.mat only; default: the only one)")
    name: str | None = Field(None, description="label (default: the file's stem)")

    @field_validator("variable")
    @classmethod
    def _variable_only_for_mat(cls, v, info):
        path = info.data.get("path")
        if v is not None and path is not None and Path(path).suffix.lower() != ".mat":
            raise ValueError(f"applies only to .mat files, found path {path!r}")
        return v


class SyntheticRecordSpec(_Frozen):
    """A Kanai-Tajimi synthetic record (:func:`synthetic_record`)."""

    type: Literal["synthetic"]
    seed: StrictInt = Field(ge=0, description="random seed; same seed, same record")
    duration_s: float = Field(20.0, gt=0, description="record length [s]")
    dt: float = Field(0.005, gt=0, validate_default=True, description="record step [s]")
    # upper bounds far beyond any ground motion, below what overflows the filter (omega_g^2, 2 zeta_g omega_g)
    pga_g: float = Field(0.4, gt=0, le=100.0, description="PGA of the generated record [g]")
    omega_g: float = Field(15.6, gt=0, le=1.0e6, description="ground filter frequency [rad/s]")
    zeta_g: float = Field(0.6, gt=0, le=1.0e3, description="ground filter damping ratio [-]")
    envelope: tuple[float, float, float] = Field((2.0, 10.0, 0.3), description="(t1 [s], t2 [s], c [1/s])")
    name: str | None = Field(None, description="label (default: synthetic-<seed>)")

    @field_validator("dt")
    @classmethod
    def _dt_below_duration(cls, v, info):  # the default dt too (validate_default): duration_s: 1e-6 with no dt
        T = info.data.get("duration_s")
        if T is not None and v >= T:
            raise ValueError(f"expected a step shorter than duration_s = {T:g} s (dt defaults to "
                             f"{cls.model_fields['dt'].default:g} s), found {v:g}")
        return v

    @field_validator("envelope")
    @classmethod
    def _envelope(cls, v):
        t1, t2, c = v
        if not (0 <= t1 <= t2 and c >= 0):
            raise ValueError(f"expected (t1, t2, c) with 0 <= t1 <= t2 and c >= 0, found {list(v)}")
        return v

    @model_validator(mode="after")
    def _bounded(self):
        if self.duration_s / self.dt > MAX_SYNTHETIC_SAMPLES:  # checked here: dt may be the default
            raise ValueError(_too_many_samples(self.duration_s, self.dt))
        return self


class _AnalyticRecordSpec(_Frozen):
    """A ground acceleration given by a formula: evaluated at the run's own t_k = k / f_s
    (:meth:`sample`), never interpolated from another grid."""

    if TYPE_CHECKING:  # fields of every subclass, declared there (in each one's own order)
        duration_s: float
        name: str | None

    def at(self, t):
        """The acceleration [m/s^2] at the times ``t`` [s] (unscaled)."""
        raise NotImplementedError

    def label(self) -> str:
        raise NotImplementedError

    def describe(self) -> str:
        raise NotImplementedError

    def sample(self, fs: float, name: str | None = None) -> GroundMotion:
        """The record at t_k = k / fs for k = 0 .. floor(duration_s fs) (the count a resampled
        record of that length has), as a :class:`GroundMotion` on that grid.

        Raises
        ------
        ValueError
            ``fs`` not positive, or fewer than 2 or more than ``MAX_ANALYTIC_SAMPLES`` samples.
        """
        t = grid_times(self.duration_s, fs)
        return GroundMotion(name or self.name or self.label(), t, self.at(t),
                            f"{self.describe()}, at t_k = k / {float(fs)!r} Hz over {self.duration_s!r} s")


class ChirpRecordSpec(_AnalyticRecordSpec):
    """The RTHS benchmark's chirp ground acceleration (Simulink's "Chirp Signal" block):
    a(t) = A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T))), T = ``target_time_s``; the frequency
    f0 + (f1 - f0) t / T keeps changing at the same rate after T."""

    type: Literal["chirp"]
    f0_hz: float = Field(ge=0, le=MAX_ANALYTIC_FREQUENCY_HZ,
                         description="frequency at t = 0 [Hz] (0: the benchmark's main script)")
    f1_hz: float = Field(gt=0, le=MAX_ANALYTIC_FREQUENCY_HZ, description="frequency at target_time_s [Hz]")
    duration_s: float = Field(gt=0, le=MAX_ANALYTIC_DURATION_S, description="record length [s]")
    target_time_s: float | None = Field(None, gt=0, description="time the frequency is f1_hz [s] (default: "
                                                                   "duration_s); the sweep keeps its rate after it")
    amplitude_m_s2: float = Field(1.0, gt=0, description="amplitude A [m/s^2] (before the study's scaling)")
    name: str | None = Field(None, description="label (default: chirp-<f0>-<f1>Hz)")

    @property
    def target_s(self) -> float:
        """T: ``target_time_s``, or ``duration_s`` when it is not given."""
        return self.duration_s if self.target_time_s is None else self.target_time_s

    def instantaneous_frequency_hz(self, t):
        """The instantaneous frequency f0 + (f1 - f0) t / T [Hz] (the phase's derivative / 2 pi)."""
        return self.f0_hz + (self.f1_hz - self.f0_hz) * np.asarray(t, dtype=np.float64) / self.target_s

    @model_validator(mode="after")
    def _end_frequency_bounded(self):
        end = self.f0_hz + (self.f1_hz - self.f0_hz) * (self.duration_s / self.target_s)
        if not abs(end) <= MAX_ANALYTIC_FREQUENCY_HZ:
            raise ValueError(f"target_time_s: the frequency reaches {end:.3g} Hz at duration_s = {self.duration_s:g} s "
                             f"(it keeps its rate after target_time_s = {self.target_s:g} s); expected at most "
                             f"{MAX_ANALYTIC_FREQUENCY_HZ:g} Hz in magnitude")
        return self

    def at(self, t):
        return chirp_acceleration(t, self.f0_hz, self.f1_hz, self.target_s, self.amplitude_m_s2)

    def label(self) -> str:
        return f"chirp-{self.f0_hz:g}-{self.f1_hz:g}Hz"

    def describe(self) -> str:
        return (f"analytic chirp: {self.amplitude_m_s2!r} sin(2 pi ({self.f0_hz!r} t + ({self.f1_hz!r} - "
                f"{self.f0_hz!r}) t^2 / (2 x {self.target_s!r}))) m/s^2")


class SineRecordSpec(_AnalyticRecordSpec):
    """A sine ground acceleration a(t) = A sin(2 pi f t)."""

    type: Literal["sine"]
    frequency_hz: float = Field(gt=0, le=MAX_ANALYTIC_FREQUENCY_HZ, description="frequency f [Hz]")
    amplitude_m_s2: float = Field(gt=0, description="amplitude A [m/s^2] (before the study's scaling)")
    duration_s: float = Field(gt=0, le=MAX_ANALYTIC_DURATION_S, description="record length [s]")
    name: str | None = Field(None, description="label (default: sine-<f>Hz)")

    def at(self, t):
        return sine_acceleration(t, self.frequency_hz, self.amplitude_m_s2)

    def label(self) -> str:
        return f"sine-{self.frequency_hz:g}Hz"

    def describe(self) -> str:
        return f"analytic sine: {self.amplitude_m_s2!r} sin(2 pi {self.frequency_hz!r} t) m/s^2"


ANALYTIC_RECORD_SPECS = (ChirpRecordSpec, SineRecordSpec)
"""The record forms given by a formula, sampled at the run's own rate (:meth:`_AnalyticRecordSpec.sample`)."""


# ----------------------------------------------------------------------------------------------
# built-in records (package data)
# ----------------------------------------------------------------------------------------------

BUILTIN_PACKAGE_DIR = ("data", "ground_motions")
"""Where the built-in records lie inside the ``rths`` package."""
BUILTIN_MANIFEST = "records.json"


def _builtin_dir():
    node = resources.files("rths")
    for part in BUILTIN_PACKAGE_DIR:
        node = node / part
    return node


@functools.lru_cache(maxsize=1)
def builtin_catalog() -> dict:
    """``rths/data/ground_motions/records.json``: ``description``, ``reference``, ``format``,
    ``units`` and ``records``."""
    return json.loads((_builtin_dir() / BUILTIN_MANIFEST).read_text(encoding="utf-8"))


def builtin_manifest() -> dict:
    """The built-in records: ``{name: {file, title, description, source, units, dt_s, sha256}}``."""
    return builtin_catalog()["records"]


BUILTIN_RECORDS = tuple(builtin_manifest())
"""Names of the built-in records, as a config writes them: ``record: {builtin: NAME}``."""


def _unknown_builtin(name) -> str:
    return f"expected one of {', '.join(BUILTIN_RECORDS)}, found {name!r}"


def _builtin_entry(name) -> dict:
    if not isinstance(name, str) or name not in builtin_manifest():
        raise ConfigError([("builtin record", _unknown_builtin(name) + " (`rths records` lists them)")])
    return builtin_manifest()[name]


@functools.cache
def builtin_data(name: str) -> bytes:
    """The bytes of a built-in record's data file (as shipped)."""
    return (_builtin_dir() / _builtin_entry(name)["file"]).read_bytes()


@functools.cache
def builtin_digest(name: str) -> str:
    """sha256 (16 hex digits) of a built-in record's data file: part of every run's parameters, the
    same digest ``type: file`` records get (so the same bytes give the same digest either way)."""
    return hashlib.sha256(builtin_data(name)).hexdigest()[:16]


@functools.cache
def _builtin_record(name: str) -> GroundMotion:
    entry = _builtin_entry(name)
    with resources.as_file(_builtin_dir() / entry["file"]) as path:
        gm = read_csv_record(path)
    return dataclasses.replace(gm, name=name, source=f"rths built-in record {name!r}: {entry['source']}")


def builtin_record(name: str) -> GroundMotion:
    """A built-in record by name (:data:`BUILTIN_RECORDS`), read with :func:`read_csv_record`.

    Raises
    ------
    ConfigError
        ``name`` is not a built-in record (the message lists them).
    """
    _builtin_entry(name)
    return _builtin_record(name)


class BuiltinRecordSpec(_Frozen):
    """A record that ships with rths: ``{builtin: el_centro}`` (``rths records`` lists them)."""

    builtin: str = Field(description="built-in record: " + ", ".join(BUILTIN_RECORDS),
                         json_schema_extra={"enum": list(BUILTIN_RECORDS)})
    name: str | None = Field(None, description="label (default: the built-in name)")

    @field_validator("builtin")
    @classmethod
    def _known(cls, v):
        if v not in BUILTIN_RECORDS:
            raise ValueError(f"expected one of {', '.join(BUILTIN_RECORDS)}")
        return v

    @computed_field(  # type: ignore[prop-decorator]  # mypy takes no decorator over @property (pydantic's docs)
        description="sha256 of the shipped data file (16 hex digits): part of the run's parameters")
    @property
    def sha256(self) -> str:
        return builtin_digest(self.builtin)


def _resolve(path: str, base_dir: Path) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else Path(base_dir) / p


def _record_kind(v):
    """The union tag of a record spec: its ``type``, or builtin for ``{builtin: NAME}``."""
    if isinstance(v, dict):
        if "type" in v:
            return v["type"] if v["type"] in ("file", "synthetic", "chirp", "sine") else None
        return BUILTIN_TAG if "builtin" in v else None
    if isinstance(v, BuiltinRecordSpec):
        return BUILTIN_TAG
    return getattr(v, "type", None)


# a model-like tag (capitalised) so that error locations drop it: `builtin` is also the field's name
BUILTIN_TAG = "BuiltinRecordSpec"
RECORD_FORMS = ("{type: file, path: ...}, {type: synthetic, seed: ...}, {type: chirp, f0_hz: ..., f1_hz: ..., "
                "duration_s: ...}, {type: sine, frequency_hz: ..., amplitude_m_s2: ..., duration_s: ...} or "
                "{builtin: NAME}")

RecordSpec = Annotated[
    Annotated[FileRecordSpec, Tag("file")] | Annotated[SyntheticRecordSpec, Tag("synthetic")]
    | Annotated[ChirpRecordSpec, Tag("chirp")] | Annotated[SineRecordSpec, Tag("sine")]
    | Annotated[BuiltinRecordSpec, Tag(BUILTIN_TAG)],
    Discriminator(_record_kind, custom_error_type="record_form",
                  custom_error_message=f"expected a record: {RECORD_FORMS}"),
]


def load_record(spec, base_dir=Path("."), name: str | None = None, fs: float | None = None) -> GroundMotion:
    """The :class:`GroundMotion` a :data:`RecordSpec` describes.

    Parameters
    ----------
    spec : FileRecordSpec, SyntheticRecordSpec, ChirpRecordSpec, SineRecordSpec or BuiltinRecordSpec
    base_dir : Path
        Folder that a relative ``path`` is taken from (the config file's folder).
    name : str, optional
        The record's name in the study; overrides ``spec.name`` and names the record in errors.
    fs : float, optional
        The rate an analytic record (chirp, sine) is sampled at, on t_k = k / fs (a run passes
        its own f_s; default :data:`rths.ground_motions.analytic.DEFAULT_RATE_HZ`, 1024 Hz, the
        default study rate). The other records have their own samples and ignore it.

    Raises
    ------
    InputFileError
        A missing or malformed file; the message names the path and the record.
    """
    if isinstance(spec, SyntheticRecordSpec):
        return synthetic_record(spec.seed, spec.duration_s, spec.dt, spec.pga_g, spec.omega_g, spec.zeta_g,
                                spec.envelope, name=name or spec.name)
    if isinstance(spec, BuiltinRecordSpec):
        return dataclasses.replace(builtin_record(spec.builtin), name=name or spec.name or spec.builtin)
    if isinstance(spec, ANALYTIC_RECORD_SPECS):
        return spec.sample(DEFAULT_RATE_HZ if fs is None else fs, name=name)
    if not isinstance(spec, FileRecordSpec):
        raise TypeError(f"expected a FileRecordSpec, SyntheticRecordSpec, ChirpRecordSpec, SineRecordSpec or "
                        f"BuiltinRecordSpec, found {type(spec).__name__}")
    path = _resolve(spec.path, Path(base_dir))
    label = name or spec.name or Path(spec.path).stem
    if not path.is_file():
        if path.is_dir():
            raise InputFileError(path, f"record {label!r}: expected a record file ({SUPPORTED_FORMATS}), "
                                       "found a folder")
        raise InputFileError(path, f"record {label!r}: file not found (expected one of {SUPPORTED_FORMATS})")
    gm = read_record(path, spec.variable)
    return dataclasses.replace(gm, name=label)
