"""Figures of an identification study: Bode of the identified models against the measured response, the test."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .common import FRF_FILE, IDENT_HISTORY_FILE, MODELS_FILE, _figure, _Writer, metadata_json, read_parquet, safe_name
from .tracking import _plot_zoomed

# ----------------------------------------------------------------------------------------------
# identification
# ----------------------------------------------------------------------------------------------

def _identify_study(w: _Writer, folder: Path):
    from scipy.signal import freqs

    models, meta = read_parquet(folder / MODELS_FILE)
    cfg = metadata_json(meta, "rths.config") or {}
    study = str(cfg.get("study") or folder.name)
    ident = cfg.get("identification") or {}
    sig = ident.get("signal") or {}
    f0, f1 = ident.get("frf_band_hz") or sorted((sig.get("f0_hz") or 0, sig.get("f1_hz") or 0)) or (None, None)
    if ident.get("data") and not ident.get("frf_band_hz"):  # measured data: the band its coherence gave
        try:
            f0, f1 = json.loads((folder / "summary.json").read_text())["frf_band_hz"]
        except (OSError, ValueError, KeyError, TypeError):
            f0 = f1 = None
    if not f1:
        f0 = f1 = None
    fr = None
    if (folder / FRF_FILE).is_file():
        fr, _ = read_parquet(folder / FRF_FILE)
    if f0 is None or f1 is None:
        if fr is not None and len(fr):
            good = fr[(fr["f_hz"] > 0) & (fr["coherence"] > 0.9)]["f_hz"]
            f0, f1 = (float(good.min()), float(good.max())) if len(good) else (0.1, 10.0)
        else:
            f0, f1 = 0.1, 10.0
    f0 = max(float(f0), 1e-3)
    f1 = max(float(f1), 2 * f0)
    fig = _figure(9, 8.2)
    gs = fig.add_gridspec(3, 1, height_ratios=[1.3, 1.3, 0.7])
    axm = fig.add_subplot(gs[0])
    axp = fig.add_subplot(gs[1], sharex=axm)
    axc = fig.add_subplot(gs[2], sharex=axm)
    have = False
    if fr is not None:
        band = fr[(fr["f_hz"] >= f0) & (fr["f_hz"] <= f1)]
        H = band["H_real"].to_numpy(float) + 1j * band["H_imag"].to_numpy(float)
        fb = band["f_hz"].to_numpy(float)
        ok = np.isfinite(H) & (np.abs(H) > 0)
        if ok.sum() >= 2:
            axm.semilogx(fb[ok], 20 * np.log10(np.abs(H[ok])), color="k", lw=1.6, label="measured (Welch)")
            axp.semilogx(fb[ok], np.degrees(np.unwrap(np.angle(H[ok]))), color="k", lw=1.6, label="measured (Welch)")
            have = True
        sel = (fr["f_hz"] > 0) & (fr["f_hz"] <= 5 * f1)
        axc.semilogx(fr["f_hz"][sel], fr["coherence"][sel], color="k", lw=1.0)
    fm = np.logspace(np.log10(f0), np.log10(5 * f1), 400)
    for i, (_, m) in enumerate(models.iterrows()):
        num, den = m.get("numerator"), m.get("denominator")
        if num is None or den is None or len(num) == 0 or len(den) == 0:
            continue
        _, G = freqs(np.asarray(num, float), np.asarray(den, float), worN=2 * np.pi * fm)
        fit = m.get("fit_pct")
        label = f"order {int(m['order'])}" + (f" (fit {fit:.2f} %, {m.get('status', '')})" if fit == fit else "")
        style = {"lw": 1.1, "color": f"C{i}", "ls": "--" if m.get("status") not in ("ok", "weak") else "-"}
        axm.semilogx(fm, 20 * np.log10(np.abs(G)), label=label, **style)
        axp.semilogx(fm, np.degrees(np.unwrap(np.angle(G))), label=label, **style)
        have = True
    if not have:
        return
    for ax in (axm, axp, axc):
        ax.axvspan(f0, f1, color="0.9", zorder=0)
        ax.grid(alpha=0.3, which="both")
    axm.set_ylabel("magnitude |G| [dB]")
    axp.set_ylabel("phase [deg]")
    axc.set_ylabel("coherence [-]")
    axc.set_ylim(0, 1.05)
    axc.set_xlabel("frequency f [Hz]")
    from matplotlib.ticker import FuncFormatter

    for ax in (axm, axp, axc):
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axm.set_xlim(f0, 5 * f1)
    axm.set_ylim(bottom=max(axm.get_ylim()[0], -80))
    axp.set_ylim(bottom=max(axp.get_ylim()[0], -540))
    axm.legend(fontsize=8, loc="lower left")
    axm.set_title(f"identified nominal models vs measured frequency response "
                  f"(shaded: fitted band {f0:g}-{f1:g} Hz)", fontsize=10)
    fig.suptitle(f"{study}: Bode diagram of the plant, response y / command u (d$^m$ / d$^c$)", fontsize=11)
    w.save(fig, f"bode_{safe_name(study)}", "identified nominal models' frequency responses vs the measured one")

    if (folder / IDENT_HISTORY_FILE).is_file():
        h, _ = read_parquet(folder / IDENT_HISTORY_FILE)
        if {"t_s", "u_m", "y_m"} <= set(h.columns) and len(h) >= 8:
            t = h["t_s"].to_numpy(float)
            fig = _figure(10, 6.5)
            _plot_zoomed(fig, t, [(1e3 * h["u_m"].to_numpy(float), "command u", {"color": "k", "lw": 1.0}),
                                  (1e3 * h["y_m"].to_numpy(float), "response y",
                                   {"color": "tab:red", "lw": 1.0, "ls": "--"})],
                         "open-loop identification test", "displacement [mm]")
            fig.suptitle(f"{study}: command and measured response", fontsize=11)
            w.save(fig, f"identification_{safe_name(study)}", "open-loop identification test: command and response")
