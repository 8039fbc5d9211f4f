"""Desired-displacement signals for tracking studies (all in metres, sampled at f_s).

A signal of duration T has ``round(T f_s)`` samples at ``t_k = k / f_s``.
"""

import csv
import math
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from .errors import InputFileError
from .ground_motions import RecordSpec
from .model_base import STRICT_MODEL
from .status import RunStatus
from .structures import StructureSpec


class _Frozen(BaseModel):
    model_config = STRICT_MODEL


class SineSignal(_Frozen):
    """``A sin(2 pi f t)``, optionally multiplied by a cosine ramp-in of ``ramp_s`` seconds."""

    type: Literal["sine"]
    frequency_hz: float = Field(gt=0)
    amplitude_m: float = Field(gt=0)
    duration_s: float = Field(gt=0)
    ramp_s: float = Field(0.0, ge=0, description="cosine ramp-in length [s]; 0 = abrupt start")

    def generate(self, fs: float, base_dir: Path = Path("."), plant=None) -> np.ndarray:
        t = _time(self.duration_s, fs)
        return _ramp(t, self.ramp_s) * self.amplitude_m * np.sin(2 * np.pi * self.frequency_hz * t)


class ChirpSignal(_Frozen):
    """Linear chirp ``A sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))`` (spec 5.1), sine start."""

    type: Literal["chirp"]
    f0_hz: float = Field(gt=0)
    f1_hz: float = Field(gt=0)
    amplitude_m: float = Field(gt=0)
    duration_s: float = Field(gt=0)
    ramp_s: float = Field(0.0, ge=0, description="cosine ramp-in length [s]")

    def phase(self, t):
        rate = (self.f1_hz - self.f0_hz) / self.duration_s
        return 2 * np.pi * (self.f0_hz * t + 0.5 * rate * t * t)

    def at(self, t):
        """The chirp at any times ``t`` [s] (the identification test evaluates it inside sub-steps)."""
        return _ramp(t, self.ramp_s) * self.amplitude_m * np.sin(self.phase(t))

    def generate(self, fs: float, base_dir: Path = Path("."), plant=None) -> np.ndarray:
        return self.at(_time(self.duration_s, fs))


class CsvSignal(_Frozen):
    """A displacement history from a CSV file with columns time [s], displacement [m].

    A non-numeric first line is taken as a header. The history is linearly interpolated
    onto the f_s grid from its first time stamp to its last (``duration_s`` cuts it shorter).
    A relative ``path`` is taken from the config file's folder.
    """

    type: Literal["csv"]
    path: str
    scale: float = Field(1.0, description="multiplies the displacement (e.g. 1e-3 for mm files)")
    duration_s: float | None = Field(None, gt=0)

    def generate(self, fs: float, base_dir: Path = Path("."), plant=None) -> np.ndarray:
        t, x = read_displacement_csv(resolve(self.path, base_dir))
        t = t - t[0]
        T = t[-1] if self.duration_s is None else min(self.duration_s, t[-1])
        n = int(math.floor(T * fs + 1e-9)) + 1
        grid = np.arange(n) / fs
        return self.scale * np.interp(grid, t, x)


class ReferenceResponseSignal(_Frozen):
    """Dis.1-3 (model-spec Defaults): a floor displacement of the reference structure (the frame
    with the damper model of the study's plant, no actuator) under a record scaled to a PGA."""

    type: Literal["reference_response"]
    record: RecordSpec
    pga_g: float = Field(0.4, gt=0, description="target PGA [g]")
    structure: StructureSpec = StructureSpec(preset="paper_3story")
    integrator: Literal["cdm", "zoh"] = "cdm"
    floor: int = Field(1, ge=1, description="which floor's displacement (1 = the damper's)")
    pad_s: float = Field(0.0, ge=0, description="seconds of zero ground motion appended")
    duration_s: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _floor_exists(self):
        from .structures import build_structure

        n = build_structure(self.structure).n
        if self.floor > n:
            raise ValueError(f"floor: the structure has {n} floors, found floor {self.floor}")
        return self

    def generate(self, fs: float, base_dir: Path = Path("."), plant=None) -> np.ndarray:
        from .plant import PlantParams
        from .structures import build_structure
        from .vrths import prepare_ground_motion, simulate_reference

        ag, gm = prepare_ground_motion(self.record, base_dir, fs, None, pga_g=self.pga_g, pad_s=self.pad_s,
                                       duration_s=self.duration_s)
        ref = simulate_reference(build_structure(self.structure), ag, fs, plant or PlantParams(), self.integrator)
        if ref.status != RunStatus.OK:
            raise RuntimeError(f"the reference structure {ref.status} at t = {ref.fail_time_s:.3f} s ({ref.reason})")
        return np.ascontiguousarray(ref.floors[:, self.floor - 1])


SignalSpec = Annotated[SineSignal | ChirpSignal | CsvSignal | ReferenceResponseSignal, Field(discriminator="type")]


def resolve(path: str, base_dir: Path) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else Path(base_dir) / p


def _time(duration_s, fs):
    return np.arange(int(round(duration_s * fs))) / fs


def _ramp(t, ramp_s):
    if ramp_s <= 0:
        return np.ones_like(t)
    return np.where(t < ramp_s, 0.5 * (1 - np.cos(np.pi * t / ramp_s)), 1.0)


def read_displacement_csv(path: Path):
    """Read (time [s], displacement [m]) from a two-column CSV; errors name file and line."""
    path = Path(path)
    if not path.is_file():
        if path.is_dir():
            raise InputFileError(path, "expected a CSV file of time_s, displacement_m, found a folder")
        raise InputFileError(path, "file not found (expected a CSV of time_s, displacement_m)")
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputFileError(path, f"not UTF-8 text (byte 0x{exc.object[exc.start]:02x}); expected a CSV of "
                                   f"time_s, displacement_m", exc.object[: exc.start].count(b"\n") + 1) from None
    except OSError as exc:
        raise InputFileError(path, f"cannot read the file ({exc.strerror or exc})") from None
    if "\x00" in text:
        raise InputFileError(path, "a NUL character; expected a CSV text file",
                             text[: text.index("\x00")].count("\n") + 1)
    times: list[float] = []
    values: list[float] = []
    try:
        for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) < 2:
                raise InputFileError(path, f"expected 2 columns (time, displacement), found {len(row)}", lineno)
            try:
                t, x = float(row[0]), float(row[1])
            except ValueError:
                if not times and lineno == 1:
                    continue  # header
                raise InputFileError(path, f"expected numbers, found {row[0]!r}, {row[1]!r}", lineno) from None
            if not (math.isfinite(t) and math.isfinite(x)):
                raise InputFileError(path, "expected finite numbers, found NaN or inf", lineno)
            if times and t <= times[-1]:
                raise InputFileError(path, f"time must increase, found {t} after {times[-1]}", lineno)
            times.append(t)
            values.append(x)
    except csv.Error as exc:
        raise InputFileError(path, f"not a readable CSV ({exc})") from None
    if len(times) < 2:
        raise InputFileError(path, f"expected at least 2 samples, found {len(times)}")
    return np.asarray(times), np.asarray(values)
