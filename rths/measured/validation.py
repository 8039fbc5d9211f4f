"""Model validation (``rths replay``): a measured command replayed through a configured plant.

The command of each file is held (ZOH) over each of its samples and integrated by the plant
of a study's ``plant:`` section, starting at rest at the origin, exactly as in the closed loop
(:func:`replay`); the replayed displacement is compared with the measured one:

* ``fit_pct``: 100 (1 - ||y - y_model|| / ||y - mean(y)||) (the NRMSE fit of MATLAB's compare);
* ``delay_measured_ms``, ``delay_model_ms``: the lag of the response behind the command (J1's
  cross-correlation, parabolically refined), and ``delay_difference_ms`` = model - measured;
* ``frf_error_pct``: the RMS of |H_model - H| / |H| over the frequencies where the measured
  response is coherent with the command (>= 0.9) and the command has power (within 40 dB of
  its peak; :func:`rths.measured.frf.excited_coherence`), H = P_uy / P_uu (Welch);
* ``peak_error_mm``, ``rms_error_mm``: of y - y_model.

``DIR/<study>/`` gets ``validation.parquet`` (one row per file), ``validation.json`` (the same
with how each file was read and the plant), ``replay/<file>.parquet`` (t_s, command_m,
measured_m, model_m, model_force_n), ``frequency_response/<file>.parquet`` and the figures
``figures/replay_<file>.png`` (measured vs replayed with zooms, and the error) and
``figures/replay_bode_<file>.png`` (both frequency responses and the coherence).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel, Field

from ..model_base import STRICT_MODEL
from ..plant import PlantParams
from ..status import RunStatus
from .files import DataSpec, MeasuredRecord, read_measured

NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
MAX_SUBSTEP_S = 1.0 / 2048  # the converged RK4 step of the default plant (README, sub-step study)


@dataclass
class ReplayResult:
    dm: np.ndarray  # replayed displacement x(t_k) [m]
    force: np.ndarray  # damper force at t_k [N]
    status: str
    reason: str
    fail_time_s: float


def replay(plant_params: PlantParams, command, fs: float, substeps: int) -> ReplayResult:
    """The plant's response to ``command`` held over each sample (ZOH) at ``fs``.

    The one entry point of the replay: it runs the closed-loop kernel with the ``none``
    controller (d^c_k = d_k), so the command goes through the same per-tick plant code
    (:func:`rths.blocks.kernels.plant.plant_tick`, or the ideal actuator) as every tracking run.
    Sensor noise and the tracking-error bound of ``plant_params`` are not applied (a replay is
    the model's noise-free response); the stroke limit is.
    """
    from ..controllers import NoneController
    from ..simulate import simulate_tracking

    plant = plant_params.model_copy(update={"sensor_noise": type(plant_params.sensor_noise)(), "error_limit": None})
    res = simulate_tracking(np.ascontiguousarray(command, dtype=np.float64), float(fs), NoneController(type="none"),
                            plant, int(substeps))
    return ReplayResult(res.dm, res.force, res.status, res.reason, res.fail_time_s)


class ReplayConfig(BaseModel):
    """``rths replay``: how to read the files and which plant replays them."""

    model_config = STRICT_MODEL
    study: str = Field("replay", pattern=NAME_PATTERN, description="results go to DIR/<study>/")
    description: str = ""
    data: DataSpec = DataSpec()
    plant: PlantParams = PlantParams()
    substeps: int | None = Field(None, ge=1, le=4096, description="RK4 sub-steps per sample of the file "
                                                                     "(default: a step of at most 1/2048 s)")
    nperseg: int = Field(8192, ge=64, description="Welch segment length of the frequency responses (shorter "
                                                  "where the record holds fewer than 8 segments)")
    frf_band_hz: tuple[float, float] | None = Field(None, description="band of the FRF error (default: all "
                                                                         "coherent frequencies)")
    max_lag_ms: float = Field(50.0, gt=0, description="delay search range [ms]")
    figures: bool = True


def default_substeps(fs, max_step_s=MAX_SUBSTEP_S):
    return max(1, int(math.ceil(1.0 / (fs * max_step_s) - 1e-9)))


def validate_record(rec: MeasuredRecord, cfg: ReplayConfig, substeps: int):
    """(metrics row, replay result, (f, H, H_model, coh))."""
    from .frf import excited_coherence, fit_pct, frequency_response, frf_relative_error_pct, segment_length, xcorr_delay

    u, y = rec.signals["command"], rec.signals["measured"]
    res = replay(cfg.plant, u, rec.fs, substeps)
    row = {"status": res.status, "message": res.reason, "fs_hz": rec.fs, "samples": rec.n, "substeps": substeps}
    nan = float("nan")
    row.update(fit_pct=nan, delay_measured_ms=nan, delay_model_ms=nan, delay_difference_ms=nan,
               delay_measured_j1_ms=nan, delay_model_j1_ms=nan, frf_error_pct=nan, peak_error_mm=nan,
               rms_error_mm=nan)
    if res.status != RunStatus.OK:
        row["message"] = f"the replay {res.status} at t = {res.fail_time_s:.4f} s ({res.reason})"
        return row, res, None
    yh = res.dm
    e = y - yh
    j1_m, d_m = xcorr_delay(u, y, rec.fs, cfg.max_lag_ms)
    j1_h, d_h = xcorr_delay(u, yh, rec.fs, cfg.max_lag_ms)
    nper = segment_length(rec.n, cfg.nperseg)
    f, H, coh = frequency_response(u, y, rec.fs, nper)
    _, Hh, _ = frequency_response(u, yh, rec.fs, nper)
    coh = excited_coherence(u, f, coh, rec.fs, nper)
    row.update(fit_pct=fit_pct(y, yh), delay_measured_ms=d_m, delay_model_ms=d_h, delay_difference_ms=d_h - d_m,
               delay_measured_j1_ms=j1_m, delay_model_j1_ms=j1_h,
               frf_error_pct=frf_relative_error_pct(Hh, H, f, coh, cfg.frf_band_hz),
               peak_error_mm=float(1e3 * np.max(np.abs(e))), rms_error_mm=float(1e3 * np.sqrt(np.mean(e * e))))
    return row, res, (f, H, Hh, coh)


def replay_files(files, cfg: ReplayConfig, out_dir="results", source="command line", max_step_s=MAX_SUBSTEP_S):
    """Replay every file; write ``DIR/<study>/``; returns the rows (list of dicts)."""
    import pyarrow as pa

    from .. import __version__
    from ..results.io import atomic_write_bytes, atomic_write_parquet
    from ..results.tables import library_versions
    from .evaluate import _labels

    recs = [read_measured(f, cfg.data, need=("command", "measured"), optional=("force",)) for f in files]
    root = Path(out_dir) / cfg.study
    rows, details = [], []
    for rec, label in zip(recs, _labels(files)):
        n_sub = cfg.substeps or default_substeps(rec.fs, max_step_s)
        row, res, frf = validate_record(rec, cfg, n_sub)
        row = {"file": label, **row}
        rows.append(row)
        details.append({"row": row, "source": rec.info, "sha256": rec.digest})

        def write(name, cols):
            atomic_write_parquet(root / name, pa.table(cols))

        n = len(res.dm)
        write(f"replay/{label}.parquet", {"t_s": rec.t[:n], "command_m": rec.signals["command"][:n],
                                          "measured_m": rec.signals["measured"][:n], "model_m": res.dm,
                                          "model_force_n": res.force})
        if frf is not None:
            f, H, Hh, coh = frf
            write(f"frequency_response/{label}.parquet", {"f_hz": f, "H_real": H.real, "H_imag": H.imag,
                                                          "H_model_real": Hh.real, "H_model_imag": Hh.imag,
                                                          "coherence": coh})
            if cfg.figures:
                replay_figures(root / "figures", label, cfg.study, rec, res, frf, row)
    provenance = {"config": cfg.model_dump(mode="json"), "source": source, "version": __version__,
                  "libraries": library_versions()}
    meta = {f"rths.{k}": (v if isinstance(v, str) else json.dumps(v, sort_keys=True)) for k, v in provenance.items()}
    cols = list(rows[0])
    atomic_write_parquet(root / "validation.parquet", pa.table({c: [r[c] for r in rows] for c in cols}), meta)
    body = {"files": details, "provenance": provenance}
    atomic_write_bytes(root / "validation.json", json.dumps(body, indent=2, allow_nan=True, default=str).encode())
    return rows


def replay_figures(folder: Path, label, study, rec, res, frf, row):
    """replay_<label>.png (histories, zooms, error) and replay_bode_<label>.png."""
    from ..figures.common import _figure, _save_png, safe_name
    from ..figures.tracking import _plot_zoomed

    folder.mkdir(parents=True, exist_ok=True)
    t = rec.t
    y, yh = 1e3 * rec.signals["measured"], 1e3 * res.dm
    fig = _figure(10, 8.0)
    sub = fig.subfigures(2, 1, height_ratios=[2.2, 1])
    _plot_zoomed(sub[0], t, [(y, "measured", {"color": "k", "lw": 1.1}),
                             (yh, "replayed through the plant", {"color": "tab:red", "lw": 1.0, "ls": "--"})],
                 f"fit {row['fit_pct']:.2f} %, delay difference {row['delay_difference_ms']:+.2f} ms "
                 f"(model - measured), FRF error {row['frf_error_pct']:.2f} %", "displacement [mm]")
    ax = sub[1].add_subplot(1, 1, 1)
    ax.plot(t, y - yh, color="tab:purple", lw=0.7)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("measured - replayed [mm]")
    ax.set_xlim(t[0], t[-1])
    ax.grid(alpha=0.3)
    fig.suptitle(f"{study}: {label}, the measured command replayed through the configured plant", fontsize=11)
    _save_png(fig, folder / f"replay_{safe_name(label)}.png")

    f, H, Hh, coh = frf
    from .frf import coherent

    sel = coherent(f, coh)
    fig = _figure(9, 8.0)
    gs = fig.add_gridspec(3, 1, height_ratios=[1.3, 1.3, 0.7])
    axm, axp, axc = (fig.add_subplot(gs[i]) for i in range(3))
    wide = (f > 0) & (f <= (f[sel].max() * 2 if sel.any() else f.max()))
    keep = sel if sel.any() else wide  # the responses where they are measured; the coherence wider
    for Hx, name, style in ((H, "measured", {"color": "k", "lw": 1.5}),
                            (Hh, "replayed (model)", {"color": "tab:red", "lw": 1.1, "ls": "--"})):
        axm.semilogx(f[keep], 20 * np.log10(np.abs(Hx[keep])), label=name, **style)
        axp.semilogx(f[keep], np.degrees(np.unwrap(np.angle(Hx[keep]))), label=name, **style)
    axc.semilogx(f[wide], coh[wide], color="k", lw=1.0)
    axc.axhline(0.9, color="0.5", ls=":", lw=1)
    for ax in (axm, axp, axc):
        ax.grid(alpha=0.3, which="both")
        if sel.any():
            ax.axvspan(f[sel].min(), f[sel].max(), color="0.92", zorder=0)
    axm.set_ylabel("magnitude [dB]")
    axp.set_ylabel("phase [deg]")
    axc.set_ylabel("coherence [-]")
    axc.set_ylim(0, 1.05)
    axc.set_xlabel("frequency f [Hz]")
    axm.legend(fontsize=8, loc="lower left")
    axm.set_title(f"response / command; shaded: coherence >= 0.9 and the command excited "
                  f"(FRF error {row['frf_error_pct']:.2f} %)",
                  fontsize=10)
    fig.suptitle(f"{study}: {label}, frequency response measured vs replayed", fontsize=11)
    _save_png(fig, folder / f"replay_bode_{safe_name(label)}.png")
