"""Built-in sensor and converter blocks of a study's ``sensors:`` list (config side): the RTHS
benchmark's band-limited noise on the LVDT and the load cell, and its A/D and D/A converters
(Silva et al. 2020). A user's sensor block is written ``{block: FILE.py:CLASS, ...}`` beside them.

::

    sensors:
      - {type: band_limited_noise, displacement_power: 6.25e-14, force_power: 1.16e-3}
      - {type: converter, saturation: 3.8, quantum: 3.814697265625e-06}

The blocks are :mod:`rths.blocks.builtin.sensors`; they act in the list's order, after
``plant.sensor_noise``.
"""

import math
from typing import Annotated, Literal

from pydantic import BaseModel, Field, StrictBool

from .model_base import STRICT_MODEL
from .user_block import UserBlockSpec


class BandLimitedNoise(BaseModel):
    """Simulink's band-limited white noise at the loop rate on the measured displacement and force:
    normal samples of RMS sqrt(power f_s) per sample (the benchmark's "noise power"
    6.25e-14 on the LVDT and 1.16e-3 on the load cell: 1.6e-5 m and 2.18 N at 4096 Hz). Drawn in the
    set-up from ``seed``; in a study a missing seed is derived from the study seed, the run's
    perturbation sample and the sensor's place in the list (every controller of a sample sees the
    same noise)."""

    model_config = STRICT_MODEL
    type: Literal["band_limited_noise"]
    displacement_power: float = Field(6.25e-14, ge=0, description="noise power on d^m [m^2 s]")
    force_power: float = Field(1.16e-3, ge=0, description="noise power on the measured force [N^2 s]")
    seed: int | None = Field(None, ge=0, le=2**63 - 1,
                                description="seed of the noise; default: from the study seed and the run's sample")
    streams: Literal["independent", "shared"] = Field(
        "independent", description="independent: the LVDT's and the load cell's noise are two independent sequences "
                                   "(N displacement samples, then N force samples, from the seed); shared: one "
                                   "standard-normal sequence scaled to each (perfectly correlated: the benchmark's "
                                   "Simulink model gives both noise blocks the same seed). With the benchmark's "
                                   "partition, default: the protocol's (published shared, rths independent)")
    enabled: StrictBool = Field(True, description="false: the block is left out of the loop")

    def rms(self, fs: float):
        """(displacement RMS [m], force RMS [N]) per sample at the loop rate ``fs``."""
        return math.sqrt(self.displacement_power * fs), math.sqrt(self.force_power * fs)


class Converter(BaseModel):
    """The benchmark's A/D and D/A around the controller: each converted signal is saturated at
    +/- ``saturation`` and rounded to the nearest multiple of ``quantum`` (halves away from zero), in
    the signal's unit (m). Converted: the desired displacement (before the controller sees it), the
    measured displacement (so the tracking error d - d^m the controllers form is on the same grid)
    and the command (before the plant gets it); the force is not converted."""

    model_config = STRICT_MODEL
    type: Literal["converter"]
    saturation: float | None = Field(3.8, gt=0, description="saturation +/- [m]; null: none")
    quantum: float | None = Field(2.0 ** -18, gt=0, description="quantisation step [m]; null: none")
    desired: StrictBool = Field(True, description="convert the desired displacement (A/D)")
    measured: StrictBool = Field(True, description="convert the measured displacement (A/D)")
    command: StrictBool = Field(True, description="convert the command (D/A)")
    enabled: StrictBool = Field(True, description="false: the block is left out of the loop")


BUILTIN_SENSORS = ("band_limited_noise", "converter")

SensorSpec = Annotated[BandLimitedNoise | Converter | UserBlockSpec, Field(discriminator="type")]
