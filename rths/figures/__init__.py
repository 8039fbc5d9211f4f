"""PNG figures of a results folder (matplotlib, Agg, no display); ``rths plot`` calls
:func:`make_figures`.
RESULTS_DIR is one study folder (it holds ``indicators.parquet`` or, for an identification
study, ``nominal_models.parquet``) or a root whose sub-folders are study folders.

Figures of a tracking / vRTHS study (what the folder has no data for is skipped):

* ``j_bars_<study>.png``: mean of J1-J3 per controller and sweep point as bars, the standard
  deviation over its runs as error bars (``summary.parquet``; paper Figs. 7, 11, 19, 26), the
  value axis logarithmic in a panel where one bar dwarfs the rest (more than
  ``common.DWARF_RATIO`` = 20 times the median of the others); ``ate_bars_<study>.png`` (ATE
  max / mean) and ``jglobal_bars_<study>.png`` (J4-J9, vRTHS) likewise;
* ``j_signals_<study>.png``: J1-J3 per signal and controller (``indicators.parquet``), when each
  (signal, controller) pair is one run (no sweep) and there are at most 20 signals;
* from ``histories/`` (``save_histories: true``), for one run per (signal, controller) (the
  ``selection.json`` point where it names the controller, else the first run with a history),
  at most ``max_runs`` runs: ``tracking_<signal>_<controller>.png`` (desired vs measured with
  zooms at a zero crossing and at the peak; Figs. 6, 9, 18, 23), ``dm_<signal>_<controller>.png``
  (measured vs desired, Figs. 10, 25), ``xhat_<signal>_<controller>.png`` (estimated additive-error
  parameters, Figs. 8, 12, 22, 27), ``hysteresis_<signal>_<controller>.png`` (damper force vs
  displacement, Fig. 24), ``floors_<signal>_<controller>.png`` (vRTHS: NS vs reference floor
  displacements and their difference) and ``ate_<signal>.png`` (|d - d^m| of every plotted
  controller on that signal, Fig. 20).

A perturbed study adds ``j_distribution_<study>.png`` (the ECDF of each indicator per controller
over the plant samples; its bars are per controller over every sample); a sensitivity study
``sobol_<study>.png`` (Sobol indices); a tune's folder ``tune_<study>.png`` (objective per trial
and against each tuned parameter).

Figures of an identification study: ``bode_<study>.png`` (the identified models' frequency
responses, Bode magnitude / phase, against the measured Welch estimate and its coherence) and
``identification_<study>.png`` (the open-loop command and response).
"""

from __future__ import annotations

from pathlib import Path

from .common import DEFAULT_MAX_RUNS, INDICATORS_FILE, MODELS_FILE, ResultsError, _Writer, find_studies, study_kind
from .identify import _identify_study
from .tracking import _tracking_study

# ----------------------------------------------------------------------------------------------
# workers
# ----------------------------------------------------------------------------------------------

def study_figures(folder: Path, out_dir: Path, max_runs: int = DEFAULT_MAX_RUNS) -> list[tuple[Path, str]]:
    """The figures of one study folder, written into ``out_dir``: [(path, caption)]."""
    w = _Writer(Path(out_dir))
    kind = study_kind(Path(folder))
    if kind == "tracking":
        _tracking_study(w, Path(folder), max_runs)
    elif kind == "identify":
        _identify_study(w, Path(folder))
    elif kind == "tune":
        from .robust import tune_figures

        tune_figures(w, Path(folder))
    else:
        raise ResultsError(folder, f"no rths results in it (expected {INDICATORS_FILE} or {MODELS_FILE})")
    return w.items


def make_figures(results_dir, out_dir=None, max_runs: int = DEFAULT_MAX_RUNS) -> list[Path]:
    """Write the PNG figures of every study under ``results_dir``; return their paths.

    ``out_dir`` None: each study's figures go to ``<study folder>/figures/``. Given: into
    ``out_dir`` for a single study folder, into ``out_dir/<study folder name>/`` for a root
    with several. ``max_runs`` caps the runs whose histories are plotted (per study).
    """
    studies = find_studies(results_dir)
    written: list[Path] = []
    for folder in studies:
        if out_dir is None:
            dest = folder / "figures"
        elif len(studies) == 1:
            dest = Path(out_dir)
        else:
            dest = Path(out_dir) / folder.name
        written.extend(p for p, _ in study_figures(folder, dest, max_runs))
    return written
