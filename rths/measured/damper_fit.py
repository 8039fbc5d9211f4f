"""Bouc-Wen MR-damper parameters from measured displacement-force tests (``rths fit-damper``).

Model (model-spec 2.1, the plant's damper)::

    f = zeta(i) E + lambda(i) v,   dE/dt = C v - beta v |E|^n - gamma |v| |E|^(n-1) E

driven by the measured displacement: E is integrated along the measured path (each sample
increment a straight segment, RK4 sub-steps, :func:`rths.blocks.kernels.damper.bouc_wen_path`), from
E = 0 at the first sample (a test that starts at rest); v in the viscous term is the central
difference of the displacement (:func:`numpy.gradient`, one-sided at the ends) or, with
``velocity: savgol``, the derivative of a cubic Savitzky-Golay fit over ``savgol_window``
samples (which then also smooths the path).

The scale of E is arbitrary: (C, beta, gamma, zeta) and (s C, beta s^(1-n), gamma s^(1-n), zeta / s)
give the same force for every s > 0 (E becomes s E), so C is fixed (``C``, default the plant's 5000 1/m) and
beta, gamma, n (and zeta, lambda) are fitted. Given (beta, gamma, n), the force is linear in the
rest, which is solved by linear least squares inside the nonlinear search (variable projection;
scipy.optimize.least_squares over log beta, log gamma, n):

* ``mode: per_level``: each current level (the tests with the same ``current_a``) its own
  beta, gamma, n, zeta, lambda;
* ``mode: current_dependent``: beta, gamma, n shared, zeta(i) = zeta_a + zeta_b (i - 1.2 i_max)^2
  and lambda(i) = lambda_a + lambda_b i across the levels (needs at least 2 currents, and 2
  distinct (i - 1.2 i_max)^2 for zeta_b).

Each test's residual is divided by its force's RMS, so that every test weighs alike. The fit
measure per test is the NRMSE fit of the force, 100 (1 - ||F - F_model|| / ||F - mean(F)||).
``DIR/<study>/`` gets ``damper_fit.json`` (the parameters, as ``plant.damper`` blocks too, and the
fit of every test), ``damper_tests.parquet`` (one row per test), ``model/<test>.parquet`` and
``figures/hysteresis_*.png`` (measured vs model force against displacement, one panel per test).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from ..errors import InputFileError
from ..model_base import STRICT_MODEL
from .files import DataSpec, read_measured

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"


class DamperTest(BaseModel):
    model_config = STRICT_MODEL
    path: str
    current_a: float = Field(ge=0, description="the damper current of this test [A]")


class DamperStart(BaseModel):
    model_config = STRICT_MODEL
    beta: float = Field(200.0, gt=0)
    gamma: float = Field(200.0, gt=0)
    n: float = Field(2.0, ge=1)


class DamperFitConfig(BaseModel):
    """``rths fit-damper``: the tests, their currents, and the fit's settings."""

    model_config = STRICT_MODEL
    study: str = Field("damper_fit", pattern=NAME_PATTERN, description="results go to DIR/<study>/")
    description: str = ""
    data: DataSpec = DataSpec()
    tests: list[DamperTest] = Field(default_factory=list, description="files and currents (or FILE... --current)")
    mode: Literal["per_level", "current_dependent"] = "per_level"
    C: float = Field(5000.0, gt=0, description="Bouc-Wen C [1/m], fixed: it sets the scale of E")
    i_max: float = Field(10.0, gt=0, description="current_dependent: the i_max of zeta(i) [A]")
    start: DamperStart = DamperStart()
    n_bounds: tuple[float, float] = (1.0, 6.0)
    velocity: Literal["central", "savgol"] = "central"
    savgol_window: int = Field(21, ge=5, description="odd number of samples of the Savitzky-Golay fit")
    substeps: int = Field(4, ge=1, le=1000, description="RK4 steps per sample of the Bouc-Wen path")
    fit_offset: bool = Field(False, description="also fit a constant force offset per test (load-cell zero)")
    start_s: float = Field(0.0, ge=0, description="samples before this time are not in the residual [s]")
    figures: bool = True

    @model_validator(mode="after")
    def _check(self):
        if self.savgol_window % 2 == 0:
            raise ValueError(f"savgol_window: expected an odd number, found {self.savgol_window}")
        lo, hi = self.n_bounds
        if not 1.0 <= lo < hi:
            raise ValueError(f"n_bounds: expected 1 <= low < high, found {list(self.n_bounds)}")
        if not lo <= self.start.n <= hi:
            raise ValueError(f"start.n: expected inside n_bounds {list(self.n_bounds)}, found {self.start.n}")
        return self


@dataclass
class _Test:
    label: str
    current: float
    fs: float
    x: np.ndarray  # displacement along which E is integrated [m]
    v: np.ndarray  # velocity of the viscous term [m/s]
    F: np.ndarray  # measured force [N]
    first: int  # first sample in the residual
    info: dict
    digest: str

    @property
    def scale(self):
        return float(np.sqrt(np.mean((self.F[self.first:] - self.F[self.first:].mean()) ** 2))) or 1.0


def _velocity(x, fs, cfg):
    if cfg.velocity == "central":
        return x, np.gradient(x, 1.0 / fs)
    from scipy.signal import savgol_filter

    w = min(cfg.savgol_window, len(x) - (1 - len(x) % 2))
    return savgol_filter(x, w, 3), savgol_filter(x, w, 3, deriv=1, delta=1.0 / fs)


def bouc_wen_E(x, fs, C, beta, gamma, n, substeps=4):
    """E_v along the displacement ``x`` from E = 0 (the kernel)."""
    from ..blocks.kernels.damper import bouc_wen_path
    from ..plant import PlantParams, plant_consts

    P = plant_consts(PlantParams())._replace(C_bw=float(C), beta=float(beta), gamma=float(gamma), n_bw=float(n))
    out = np.empty(len(x))
    bouc_wen_path(np.ascontiguousarray(x, dtype=np.float64), float(fs), int(substeps), P, 0.0, out)
    return out


class _Model:
    """Variable projection over the tests: nonlinear (beta, gamma, n) per group, linear the rest."""

    def __init__(self, tests, cfg: DamperFitConfig):
        self.tests, self.cfg = tests, cfg
        self.q = [(t.current - 1.2 * cfg.i_max) ** 2 for t in tests]

    def columns(self, k, E):
        """Design columns of test k: per level [E, v]; current dependent [E, q E, v, i v]."""
        t = self.tests[k]
        if self.cfg.mode == "per_level":
            return [E, t.v]
        return [E, self.q[k] * E, t.v, t.current * t.v]

    def solve(self, ks, theta):
        """(linear parameters, offsets, per-test model forces) for tests ``ks`` at theta = (beta, gamma, n)."""
        beta, gamma, n = theta
        blocks, rhs, Es = [], [], []
        for k in ks:
            t = self.tests[k]
            E = bouc_wen_E(t.x, t.fs, self.cfg.C, beta, gamma, n, self.cfg.substeps)
            Es.append(E)
        n_lin = 2 if self.cfg.mode == "per_level" else 4
        n_off = len(ks) if self.cfg.fit_offset else 0
        for j, k in enumerate(ks):
            t = self.tests[k]
            cols = self.columns(k, Es[j])
            A = np.zeros((len(t.F) - t.first, n_lin + n_off))
            for c, col in enumerate(cols):
                A[:, c] = col[t.first:]
            if n_off:
                A[:, n_lin + j] = 1.0
            blocks.append(A / t.scale)
            rhs.append(t.F[t.first:] / t.scale)
        A = np.vstack(blocks)
        b = np.concatenate(rhs)
        if not np.all(np.isfinite(A)):
            return None, None, None
        coef = np.linalg.lstsq(A, b, rcond=None)[0]
        lin, off = coef[:n_lin], coef[n_lin:]
        models = []
        for j, k in enumerate(ks):
            cols = self.columns(k, Es[j])
            Fm = sum(c * col for c, col in zip(lin, cols)) + (off[j] if n_off else 0.0)
            models.append(Fm)
        return lin, off, models

    def residual(self, ks, p):
        theta = (math.exp(p[0]), math.exp(p[1]), p[2])
        lin, off, models = self.solve(ks, theta)
        if lin is None:
            return np.full(sum(len(self.tests[k].F) - self.tests[k].first for k in ks), 1e3)
        r = [(m[self.tests[k].first:] - self.tests[k].F[self.tests[k].first:]) / self.tests[k].scale
             for k, m in zip(ks, models)]
        r = np.concatenate(r)
        return r if np.all(np.isfinite(r)) else np.full_like(r, 1e3)

    def fit(self, ks):
        from scipy.optimize import least_squares

        s = self.cfg.start
        lo, hi = self.cfg.n_bounds
        best = None
        for mult, n0 in ((1.0, s.n), (0.3, s.n), (3.0, s.n), (1.0, min(hi, max(lo, s.n + 1))),
                         (1.0, min(hi, max(lo, s.n - 0.5)))):
            p0 = np.array([math.log(s.beta * mult), math.log(s.gamma * mult), n0])
            try:
                sol = least_squares(lambda p: self.residual(ks, p), p0, method="trf",
                                    bounds=([math.log(1e-6), math.log(1e-6), lo], [math.log(1e9), math.log(1e9), hi]),
                                    x_scale=[1.0, 1.0, 0.5], xtol=1e-10, ftol=1e-12, max_nfev=300)
            except (ValueError, np.linalg.LinAlgError):
                continue
            if best is None or sol.cost < best.cost:
                best = sol
        return best


def fit_pct(y, y_hat):
    return float(100.0 * (1.0 - np.linalg.norm(y - y_hat) / np.linalg.norm(y - np.mean(y))))


def load_tests(cfg: DamperFitConfig, base_dir=Path(".")):
    from ..signals import resolve
    from .evaluate import _labels

    if not cfg.tests:
        raise InputFileError("tests", "no tests: give FILE... with --current, or tests: [{path, current_a}]")
    paths = [resolve(t.path, base_dir) for t in cfg.tests]
    out = []
    for spec, path, label in zip(cfg.tests, paths, _labels(paths)):
        rec = read_measured(path, cfg.data, need=("measured", "force"), optional=())
        x, v = _velocity(rec.signals["measured"], rec.fs, cfg)
        first = int(round(cfg.start_s * rec.fs))
        if len(x) - first < 10:
            raise InputFileError(path, f"start_s: {cfg.start_s:g} s leaves {max(len(x) - first, 0)} samples "
                                       f"(expected at least 10)")
        if np.ptp(x) == 0:
            raise InputFileError(path, f"column {rec.info['columns']['measured']!r}: the displacement is constant")
        out.append(_Test(label, spec.current_a, rec.fs, x, v, rec.signals["force"], first, rec.info, rec.digest))
    return out


def _dominant_hz(x, fs):
    """The frequency of the largest spectral peak (Hann window, zero-padded 16 times)."""
    n = 16 * len(x)
    X = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(len(x)), n=n))
    f = np.fft.rfftfreq(n, 1.0 / fs)
    return float(f[1 + int(np.argmax(X[1:]))]) if len(X) > 1 else float("nan")


def fit_damper(tests, cfg: DamperFitConfig):
    """The fitted parameters and per-test results: (parameters dict, rows, model forces)."""
    model = _Model(tests, cfg)
    currents = sorted({t.current for t in tests})
    if cfg.mode == "current_dependent":
        qs = {(c - 1.2 * cfg.i_max) ** 2 for c in currents}
        if len(currents) < 2 or len(qs) < 2:
            raise InputFileError("tests", f"mode: current_dependent needs tests at 2 or more currents with distinct "
                                          f"(i - 1.2 i_max)^2, found currents {currents}")
        groups = {"all": list(range(len(tests)))}
    else:
        groups = {c: [k for k, t in enumerate(tests) if t.current == c] for c in currents}
    params: dict[str, dict[str, Any]] = {}
    forces: list[Any] = [None] * len(tests)  # each test's model force: every test is in one group
    for key, ks in groups.items():
        sol = model.fit(ks)
        if sol is None:
            raise InputFileError(tests[ks[0]].info["file"], "the damper fit failed from every start")
        beta, gamma, n = math.exp(sol.x[0]), math.exp(sol.x[1]), float(sol.x[2])
        lin, off, models = model.solve(ks, (beta, gamma, n))
        for k, m in zip(ks, models):
            forces[k] = m
        common = {"C": cfg.C, "beta": beta, "gamma": gamma, "n": n, "converged": bool(sol.status > 0),
                  "message": sol.message, "nfev": int(sol.nfev)}
        if cfg.fit_offset:
            common["offsets_n"] = {tests[k].label: float(o) for k, o in zip(ks, off)}
        if cfg.mode == "per_level":
            zeta, lam = map(float, lin)
            params[f"{key:g}"] = {"current_a": key, **common, "zeta": zeta, "lambda": lam,
                                  "plant_damper": {"C": cfg.C, "beta": beta, "gamma": gamma, "n": n, "zeta_a": zeta,
                                                   "zeta_b": 0.0, "lambda_a": lam, "lambda_b": 0.0, "i": key}}
        else:
            za, zb, la, lb = map(float, lin)
            params["all"] = {**common, "zeta_a": za, "zeta_b": zb, "lambda_a": la, "lambda_b": lb, "i_max": cfg.i_max,
                             "plant_damper": {"C": cfg.C, "beta": beta, "gamma": gamma, "n": n, "zeta_a": za,
                                              "zeta_b": zb, "lambda_a": la, "lambda_b": lb, "i_max": cfg.i_max}}
    rows = []
    for t, Fm in zip(tests, forces):
        sl = slice(t.first, None)
        e = t.F[sl] - Fm[sl]
        rows.append({"test": t.label, "current_a": t.current, "fs_hz": t.fs, "samples": len(t.F),
                     "amplitude_mm": float(500.0 * np.ptp(t.x)), "frequency_hz": _dominant_hz(t.x, t.fs),
                     "peak_force_kn": float(1e-3 * np.max(np.abs(t.F))), "fit_pct": fit_pct(t.F[sl], Fm[sl]),
                     "rms_error_n": float(np.sqrt(np.mean(e * e)))})
    return params, rows, forces


def fit_damper_files(cfg: DamperFitConfig, out_dir="results", base_dir=Path("."), source="command line"):
    """Read, fit, write ``DIR/<study>/``; returns (parameters, rows)."""
    import pyarrow as pa

    from .. import __version__
    from ..results.io import atomic_write_bytes, atomic_write_parquet
    from ..results.tables import library_versions

    tests = load_tests(cfg, base_dir)
    params, rows, forces = fit_damper(tests, cfg)
    root = Path(out_dir) / cfg.study
    provenance = {"config": cfg.model_dump(mode="json"), "source": source, "version": __version__,
                  "libraries": library_versions()}
    meta = {f"rths.{k}": (v if isinstance(v, str) else json.dumps(v, sort_keys=True)) for k, v in provenance.items()}

    def write(name, table):
        atomic_write_parquet(root / name, table, meta)

    write("damper_tests.parquet", pa.table({c: [r[c] for r in rows] for c in rows[0]}))
    for t, Fm in zip(tests, forces):
        write(f"model/{t.label}.parquet", pa.table({"t_s": np.arange(len(t.F)) / t.fs, "x_m": t.x, "v_m_s": t.v,
                                                    "force_n": t.F, "model_force_n": Fm}))
    body = {"mode": cfg.mode, "parameters": params, "tests": rows,
            "files": [{"test": t.label, "sha256": t.digest, "source": t.info} for t in tests], "provenance": provenance}
    atomic_write_bytes(root / "damper_fit.json", json.dumps(body, indent=2, allow_nan=True, default=str).encode())
    if cfg.figures:
        hysteresis_figures(root / "figures", cfg.study, tests, forces, rows)
    return params, rows


def hysteresis_figures(folder: Path, study, tests, forces, rows, per_page=9):
    """hysteresis_<n>.png: measured and model force against displacement, one panel per test."""
    from ..figures.common import _figure, _save_png

    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for page, start in enumerate(range(0, len(tests), per_page), 1):
        chunk = list(range(start, min(start + per_page, len(tests))))
        ncols = min(3, len(chunk))
        nrows = -(-len(chunk) // ncols)
        fig = _figure(4.2 * ncols, 3.6 * nrows + 0.8)
        for j, k in enumerate(chunk):
            t, Fm, r = tests[k], forces[k], rows[k]
            ax = fig.add_subplot(nrows, ncols, j + 1)
            sl = slice(t.first, None)
            ax.plot(1e3 * t.x[sl], 1e-3 * t.F[sl], color="k", lw=1.3, label="measured")
            ax.plot(1e3 * t.x[sl], 1e-3 * Fm[sl], color="tab:red", lw=1.0, ls="--", label="Bouc-Wen model")
            ax.set_title(f"{t.label}: {t.current:g} A, {r['amplitude_mm']:.3g} mm, {r['frequency_hz']:.3g} Hz\n"
                         f"fit {r['fit_pct']:.2f} %", fontsize=9)
            ax.set_xlabel("displacement [mm]", fontsize=8)
            ax.set_ylabel("force [kN]", fontsize=8)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.legend(fontsize=7, loc="upper left")
        fig.suptitle(f"{study}: MR damper hysteresis, measured vs fitted model"
                     + (f" ({page})" if len(tests) > per_page else ""), fontsize=11)
        path = folder / (f"hysteresis_{page}.png" if len(tests) > per_page else "hysteresis.png")
        _save_png(fig, path)
        written.append(path)
    return written
