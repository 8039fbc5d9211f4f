"""Sensors as blocks: white noise on the measured displacement and force (``plant.sensor_noise``),
the RTHS benchmark's band-limited noise and its A/D and D/A converters (``sensors:``,
:mod:`rths.sensors`). Random numbers are drawn in the set-up from the run's seed, never inside
the loop."""

from typing import NamedTuple

import numpy as np

from ...plant import SensorNoise
from ...sensors import BandLimitedNoise, Converter
from ..kernels.silva2020 import convert
from ..protocol import SensorBlock


class NoiseState(NamedTuple):
    nd: np.ndarray  # (N,) noise on d^m [m]
    nf: np.ndarray  # (N,) noise on the force [N]


class WhiteNoiseBlock(SensorBlock):
    """Gaussian white noise of the given RMS on d^m and on the force (``plant.sensor_noise``)."""

    role = "measurement"  # part of the reading the lab records

    name = "white_noise"
    Params = SensorNoise
    State = NoiseState

    @staticmethod
    def setup(params, ctx):
        nd, nf = params.draw(ctx.n_ticks)
        return NoiseState(np.ascontiguousarray(nd), np.ascontiguousarray(nf))

    @staticmethod
    def measure(s, k, x, f):
        return x + s.nd[k], f + s.nf[k]


class BandLimitedNoiseBlock(SensorBlock):
    """``{type: band_limited_noise}``: normal samples of RMS sqrt(power f_s) on d^m and the force
    (Simulink's band-limited white noise at the loop rate), from ``numpy.random.default_rng(seed)``:
    the displacement's N samples, then the force's (``streams: independent``), or one sequence of N
    scaled to each (``streams: shared``, the benchmark's model: both noise blocks share a seed)."""

    role = "measurement"  # part of the reading the lab records

    name = "band_limited_noise"
    Params = BandLimitedNoise
    State = NoiseState

    @staticmethod
    def setup(params, ctx):
        seed = params.seed if params.seed is not None else 0  # a study fills it (rths.study.expand.noise_seed)
        rng = np.random.default_rng(seed)
        rd, rf = params.rms(ctx.fs)
        z = rng.standard_normal(ctx.n_ticks)
        nd = rd * z
        nf = rf * (z if params.streams == "shared" else rng.standard_normal(ctx.n_ticks))
        return NoiseState(nd, nf)

    @staticmethod
    def measure(s, k, x, f):
        return x + s.nd[k], f + s.nf[k]


class ConverterState(NamedTuple):
    limit: float  # saturation [m] (inf: none)
    quantum: float  # step [m] (0: none)
    on_desired: int
    on_measured: int
    on_command: int


class ConverterBlock(SensorBlock):
    """``{type: converter}``: the benchmark's A/D (desired and measured displacement) and D/A
    (command): saturation, then quantisation, each signal switchable."""

    role = "measurement"  # part of the reading the lab records

    name = "converter"
    Params = Converter
    State = ConverterState

    @staticmethod
    def setup(params, ctx):
        return ConverterState(float("inf") if params.saturation is None else float(params.saturation),
                              0.0 if params.quantum is None else float(params.quantum), int(params.desired),
                              int(params.measured), int(params.command))

    @staticmethod
    def desired(s, k, d):
        out = d
        if s.on_desired == 1:
            out = convert(d, s.limit, s.quantum)
        return out

    @staticmethod
    def measure(s, k, x, f):
        out = x
        if s.on_measured == 1:
            out = convert(x, s.limit, s.quantum)
        return out, f

    @staticmethod
    def command(s, k, dc):
        out = dc
        if s.on_command == 1:
            out = convert(dc, s.limit, s.quantum)
        return out


BLOCKS = {b.name: b for b in (WhiteNoiseBlock, BandLimitedNoiseBlock, ConverterBlock)}
