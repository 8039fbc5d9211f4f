"""Writers of lab-like measured files with known content, for the tests (and scripts/measured_example.py).

Nothing here is hand-edited data: every file is written from arrays that rths (or a known linear
model) computed, in the formats a DAQ exports: CSV / text with a header block (``# ...``
comments, ``Sample rate: N Hz``), names with units (``Measured [mm]``), an optional units line,
MATLAB v5 and Parquet; in m or mm.
"""

from pathlib import Path

import numpy as np

HEADER = ["# rths generated test: simulated rig", "# Date: 2024-05-01, 10:00:00", "Operator: nobody",
          "Channels: {n}"]


def fmt_values(a):
    """Shortest repr of each float: the file holds the arrays exactly (in its unit)."""
    return [repr(float(x)) if np.isfinite(x) else "" for x in a]


def write_text(path, columns: dict, fs=None, header=True, delimiter=",", units_row=None, extra_header=()):
    """A DAQ-style text export: header block, names line, optional units line, data.

    ``columns``: name -> array (already in the unit the name says). ``units_row``: list of unit
    strings written under the names. ``fs``: written as ``Sample rate: fs Hz`` when given.
    """
    path = Path(path)
    lines = []
    if header:
        lines += [h.format(n=len(columns)) for h in HEADER]
    if fs is not None:
        lines.append(f"Sample rate: {fs:g} Hz")
    lines += list(extra_header)
    names = list(columns)
    sep = delimiter
    lines.append(sep.join(names))
    if units_row is not None:
        lines.append(sep.join(units_row))
    cols = [fmt_values(np.asarray(columns[n], float)) for n in names]
    n = max(len(c) for c in cols)
    for k in range(n):
        lines.append(sep.join(c[k] if k < len(c) else "" for c in cols).rstrip(sep) if delimiter != " " else
                     " ".join(c[k] for c in cols if k < len(c)))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_mat(path, columns: dict, **scalars):
    import scipy.io

    data = {k: np.asarray(v, float) for k, v in columns.items()}
    data.update(scalars)
    scipy.io.savemat(path, data)
    return Path(path)


def write_parquet(path, columns: dict, metadata=None):
    import pyarrow as pa
    import pyarrow.parquet as pq

    t = pa.table({k: np.asarray(v, float) for k, v in columns.items()})
    if metadata:
        t = t.replace_schema_metadata({k: str(v) for k, v in metadata.items()})
    pq.write_table(t, path)
    return Path(path)


def tracking_run(fs=1024.0, duration_s=10.0, controller="proposed", noise=True, seed=3):
    """A closed-loop run of rths's plant with sensor noise: the 'rig' of the evaluate tests."""
    from rths.controllers import ImController, NoneController, ProposedController
    from rths.plant import PlantParams, SensorNoise
    from rths.signals import ChirpSignal
    from rths.simulate import simulate_tracking

    d = ChirpSignal(type="chirp", f0_hz=0.2, f1_hz=8.0, amplitude_m=0.005, duration_s=duration_s,
                    ramp_s=0.5).generate(fs)
    ctrl = {"proposed": ProposedController(type="proposed"), "im": ImController(type="im"),
            "none": NoneController(type="none")}[controller]
    plant = PlantParams(sensor_noise=SensorNoise(displacement_rms_m=2e-6 if noise else 0.0,
                                                 force_rms_n=2.0 if noise else 0.0, seed=seed))
    return simulate_tracking(d, fs, ctrl, plant)


def linear_rig(num, den, fs, duration_s=60.0, delay_samples=0, noise_rms=0.0, f0=0.1, f1=20.0, amplitude=0.005,
               seed=7):
    """An open-loop chirp test of a known linear model G = num/den (ZOH at fs) with a pure delay
    and white noise on the response: (t, command, response, noise-free response) in metres."""
    from scipy import signal as sps

    from rths.signals import ChirpSignal

    u = ChirpSignal(type="chirp", f0_hz=f0, f1_hz=f1, amplitude_m=amplitude, duration_s=duration_s).generate(fs)
    nd, dd, _ = sps.cont2discrete((np.atleast_1d(num), np.asarray(den)), 1.0 / fs, method="zoh")
    u_del = np.concatenate([np.zeros(delay_samples), u[: len(u) - delay_samples]]) if delay_samples else u
    y0 = sps.lfilter(np.ravel(nd), dd, u_del)
    rng = np.random.default_rng(seed)
    y = y0 + noise_rms * rng.standard_normal(len(y0))
    return np.arange(len(u)) / fs, u, y, y0


def damper_rig(folder, currents=(0.0, 2.0, 5.0), cases=((0.005, 1.0), (0.01, 2.0), (0.003, 5.0)), fs=1000.0,
               force_noise=0.005, disp_noise=1e-6, seed=3, damper=None, cycles=3.0):
    """Displacement-driven MR-damper tests of known parameters (rths's Bouc-Wen damper, the
    plant's defaults unless ``damper``): sinusoids of amplitude A [m] and frequency f [Hz],
    simulated on a 16x finer grid with the exact velocity, sampled at ``fs``, noise added
    (``force_noise`` times the peak force, ``disp_noise`` m), written as mm / kN CSVs with a
    header. Returns the config's tests list [{path, current_a}]."""
    from rths.measured.damper_fit import bouc_wen_E
    from rths.plant import DamperParams

    folder = Path(folder)
    rng = np.random.default_rng(seed)
    tests = []
    for i in currents:
        d = (damper or DamperParams()).model_copy(update={"i": i})
        for A, f in cases:
            fine = 16 * fs
            t = np.arange(int((cycles / f + 0.25) * fine)) / fine
            x = A * np.sin(2 * np.pi * f * t)
            v = A * 2 * np.pi * f * np.cos(2 * np.pi * f * t)
            F = d.zeta * bouc_wen_E(x, fine, d.C, d.beta, d.gamma, d.n, 4) + d.lam * v
            xs, Fs = x[::16], F[::16]
            Fs = Fs + force_noise * np.max(np.abs(Fs)) * rng.standard_normal(len(Fs))
            xs = xs + disp_noise * rng.standard_normal(len(xs))
            name = folder / f"mr_i{i:g}_A{A * 1e3:g}_f{f:g}.csv"
            write_text(name, {"Time [s]": np.arange(len(xs)) / fs, "Disp [mm]": 1e3 * xs, "Force [kN]": 1e-3 * Fs},
                       fs=fs, extra_header=[f"# Current: {i:g} A"])
            tests.append({"path": str(name), "current_a": i})
    return tests
