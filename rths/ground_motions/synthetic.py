"""Synthetic records: Kanai-Tajimi filtered white noise under an envelope, seeded."""

import math

import numpy as np

from .motion import G, GroundMotion

# ----------------------------------------------------------------------------------------------
# synthetic records
# ----------------------------------------------------------------------------------------------


def kanai_tajimi_envelope(t, t1: float, t2: float, c: float) -> np.ndarray:
    """Amplitude envelope: (t/t1)^2 for t < t1, 1 on [t1, t2], exp(-c (t - t2)) after t2."""
    t = np.asarray(t, dtype=np.float64)
    rise = (t / t1) ** 2 if t1 > 0 else np.ones_like(t)
    return np.where(t < t1, rise, np.where(t <= t2, 1.0, np.exp(-c * (t - t2))))


MAX_SYNTHETIC_SAMPLES = 1_000_000
"""A synthetic record has at most this many samples (duration_s / dt; 5000 s at the default dt):
it is generated sample by sample, and a config that asks for 10^9 would exhaust the memory."""


def _too_many_samples(duration_s, dt):
    return (f"duration_s / dt = {duration_s:g} / {dt:g} is {duration_s / dt:.3g} samples; expected at most "
            f"{MAX_SYNTHETIC_SAMPLES} (a longer dt or a shorter record; pad_s appends free vibration)")


def synthetic_record(
    seed: int,
    duration_s: float = 20.0,
    dt: float = 0.005,
    pga_g: float = 0.4,
    omega_g: float = 15.6,
    zeta_g: float = 0.6,
    envelope=(2.0, 10.0, 0.3),
    g: float = G,
    name: str | None = None,
) -> GroundMotion:
    """Kanai-Tajimi filtered white noise with an amplitude envelope, scaled to ``pga_g``.

    Standard-normal white noise w_k from ``numpy.random.default_rng(seed)``, held over each
    step (ZOH), drives the ground filter

        x'' + 2 zeta_g omega_g x' + omega_g^2 x = -w,

    integrated exactly (:func:`scipy.signal.cont2discrete`, ``zoh``) from rest. The output is
    the filter's absolute acceleration a = x'' + w = -(2 zeta_g omega_g x' + omega_g^2 x),
    multiplied by :func:`kanai_tajimi_envelope` and scaled so that max abs(a) = pga_g g.

    Parameters
    ----------
    seed : int
        Seed >= 0; the same seed gives a bit-identical record.
    duration_s, dt : float
        Record length and step [s]; ``round(duration_s / dt) + 1`` samples at ``k dt``.
    pga_g : float
        Target PGA [g].
    omega_g, zeta_g : float
        Ground filter frequency [rad/s] and damping ratio [-] (defaults: firm soil, 15.6, 0.6).
    envelope : (t1, t2, c)
        End of the quadratic rise [s], end of the plateau [s], decay rate [1/s].

    Returns
    -------
    GroundMotion
        Named ``name`` or ``synthetic-<seed>``; ``source`` describes the generator.
    """
    import scipy.signal

    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, found {seed!r}")
    for label, v in (("duration_s", duration_s), ("dt", dt), ("pga_g", pga_g), ("omega_g", omega_g),
                     ("zeta_g", zeta_g)):
        if not (math.isfinite(float(v)) and float(v) > 0):
            raise ValueError(f"{label}: expected a positive number, found {v!r}")
    if dt >= duration_s:
        raise ValueError(f"dt: expected a step shorter than duration_s = {duration_s}, found {dt}")
    if duration_s / dt > MAX_SYNTHETIC_SAMPLES:
        raise ValueError(_too_many_samples(duration_s, dt))
    t1, t2, c = (float(v) for v in envelope)
    if not (0 <= t1 <= t2 and c >= 0 and math.isfinite(t2) and math.isfinite(c)):
        raise ValueError(f"envelope: expected (t1, t2, c) with 0 <= t1 <= t2 and c >= 0, found {tuple(envelope)!r}")

    n = int(round(duration_s / dt)) + 1
    w = np.random.default_rng(int(seed)).standard_normal(n)
    A = np.array([[0.0, 1.0], [-omega_g**2, -2.0 * zeta_g * omega_g]])
    B = np.array([[0.0], [-1.0]])
    Cout = np.array([[-omega_g**2, -2.0 * zeta_g * omega_g]])
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, Cout, np.zeros((1, 1))), dt, method="zoh")
    a11, a12, a21, a22 = (float(v) for v in Ad.ravel())
    b1, b2 = float(Bd[0, 0]), float(Bd[1, 0])
    c1, c2 = float(Cout[0, 0]), float(Cout[0, 1])
    y = np.empty(n)
    x1 = x2 = 0.0
    for k in range(n):
        y[k] = c1 * x1 + c2 * x2
        x1, x2 = a11 * x1 + a12 * x2 + b1 * w[k], a21 * x1 + a22 * x2 + b2 * w[k]
    t = np.arange(n) * dt
    a = y * kanai_tajimi_envelope(t, t1, t2, c)
    a *= pga_g * g / np.max(np.abs(a))
    source = (f"synthetic Kanai-Tajimi: seed={seed}, omega_g={omega_g}, zeta_g={zeta_g}, dt={dt}, "
              f"duration_s={duration_s}, envelope={(t1, t2, c)}, pga_g={pga_g}")
    return GroundMotion(name or f"synthetic-{seed}", t, a, source)
