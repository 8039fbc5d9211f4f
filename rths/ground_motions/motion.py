"""A ground-acceleration record, its scaling to a PGA or by a factor, and its resampling onto the
controller grid (model-spec 4.4)."""

import dataclasses
import math

import numpy as np

from ..errors import InputFileError

G = 9.81
"""Standard gravity used to convert g to m/s^2 [m/s^2] (model-spec "Defaults")."""

SUPPORTED_FORMATS = ".csv (time_s, accel_m_s2), .mat (2 x N array [t; a] in m/s^2), .at2 (PEER NGA, g)"

# ----------------------------------------------------------------------------------------------
# the record
# ----------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, eq=False)
class GroundMotion:
    """A ground-acceleration record.

    Parameters
    ----------
    name : str
        Label of the record (by default the file's stem).
    t : ndarray, shape (N,)
        Strictly increasing time stamps [s]; need not start at 0 (:func:`resample` shifts them).
    accel : ndarray, shape (N,)
        Ground acceleration [m/s^2].
    source : str or None
        The file it was read from, or a description of how it was generated.

    Notes
    -----
    The arrays are stored as read-only float64 copies, so a record can be shared safely.
    """

    name: str
    t: np.ndarray
    accel: np.ndarray
    source: str | None = None

    def __post_init__(self):
        t = np.array(self.t, dtype=np.float64)
        a = np.array(self.accel, dtype=np.float64)
        if t.ndim != 1 or a.ndim != 1 or t.shape != a.shape:
            raise ValueError(
                f"GroundMotion {self.name!r}: expected t and accel as 1-D arrays of equal length, "
                f"found shapes {t.shape} and {a.shape}"
            )
        if len(t) < 2:
            raise ValueError(f"GroundMotion {self.name!r}: expected at least 2 samples, found {len(t)}")
        t.setflags(write=False)
        a.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "accel", a)

    def __len__(self):
        return len(self.t)

    @property
    def pga(self) -> float:
        """Peak ground acceleration max abs(a) [m/s^2]."""
        return float(np.max(np.abs(self.accel)))

    def pga_in_g(self, g: float = G) -> float:
        """Peak ground acceleration in units of g."""
        return self.pga / g

    @property
    def dt(self) -> float:
        """Mean sampling step (t[-1] - t[0]) / (N - 1) [s]."""
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))

    @property
    def duration_s(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])


# ----------------------------------------------------------------------------------------------
# scaling and resampling
# ----------------------------------------------------------------------------------------------


def scale_by(gm: GroundMotion, factor: float) -> GroundMotion:
    """The record with every acceleration multiplied by ``factor`` (time unchanged)."""
    factor = float(factor)
    if not math.isfinite(factor):
        raise ValueError(f"scale factor: expected a finite number, found {factor!r}")
    return dataclasses.replace(gm, accel=gm.accel * factor)


def scale_to_pga(gm: GroundMotion, pga_g: float, g: float = G) -> GroundMotion:
    """The record multiplied by ``pga_g g / max abs(a)``, so that its PGA is ``pga_g`` [g].

    Raises
    ------
    ValueError
        ``pga_g`` not positive and finite.
    InputFileError
        The record is all zeros (it has no PGA to scale).
    """
    pga_g = float(pga_g)
    if not (math.isfinite(pga_g) and pga_g > 0):
        raise ValueError(f"target PGA: expected a positive number of g, found {pga_g!r}")
    peak = gm.pga
    if peak == 0.0:
        raise InputFileError(gm.source or gm.name, f"record {gm.name!r} is all zeros: it cannot be scaled to a PGA")
    return scale_by(gm, pga_g * g / peak)


GRID_TOL = 1e-9
"""T f_s within this of an integer counts as that integer (:func:`grid_count`)."""


def grid_count(duration_s: float, fs: float) -> int:
    """``floor(T fs) + 1``: how many of the loop's sample times t_k = k / fs lie in [0, T] (a
    resampled record and an analytic one, :mod:`rths.ground_motions.analytic`, alike)."""
    return int(math.floor(float(duration_s) * float(fs) + GRID_TOL)) + 1


def rate_and_padding(fs, pad_s):
    """(fs, pad_s) as floats, checked: a positive sample rate [Hz] and seconds of zeros >= 0."""
    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs: expected a positive sample rate [Hz], found {fs!r}")
    pad_s = float(pad_s)
    if not (math.isfinite(pad_s) and pad_s >= 0):
        raise ValueError(f"pad_s: expected seconds >= 0, found {pad_s!r}")
    return fs, pad_s


def resample(gm: GroundMotion, fs: float, duration_s: float | None = None, pad_s: float = 0.0) -> np.ndarray:
    """The record linearly interpolated onto ``t_k = k / fs`` (model-spec 4.4), zeros appended.

    Parameters
    ----------
    gm : GroundMotion
        The record; its time is shifted to start at 0.
    fs : float
        Sample rate [Hz].
    duration_s : float, optional
        Length of the part taken [s]: the grid runs from 0 to ``duration_s`` (default: the
        record's end, inclusive). Beyond the record's end the ground is at rest (zeros).
    pad_s : float
        Seconds of zeros appended after that (``round(pad_s fs)`` samples; the RTHS benchmark
        appends about 10 s of free vibration).

    Returns
    -------
    ndarray, shape (floor(T fs) + 1 + round(pad_s fs),)
        Ground acceleration [m/s^2], float64, with T the duration used. At the record's own
        sample times that land on the grid the values are the record's.
    """
    fs, pad_s = rate_and_padding(fs, pad_s)
    t = gm.t - gm.t[0]
    end = float(t[-1])
    T = end if duration_s is None else float(duration_s)
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"duration_s: expected a positive duration [s], found {duration_s!r}")
    n = grid_count(T, fs)
    grid = np.arange(n, dtype=np.float64) / fs
    out = np.zeros(n + int(round(pad_s * fs)), dtype=np.float64)
    inside = grid <= end + GRID_TOL / fs  # the last grid point may exceed the end by round-off
    out[: n][inside] = np.interp(np.minimum(grid[inside], end), t, gm.accel)
    return out
