"""``kind: tracking`` (the default): every (case, controller) pair and sweep point a run of the
closed loop, the J indicators a row of ``indicators.parquet`` (:func:`rths.run.study.run_study`)."""

from typing import Any

from ..schema import StudyConfig
from .base import StudyKind


class Tracking(StudyKind):
    name = "tracking"
    Config = StudyConfig

    def execute(self, study: Any, out_dir: Any = "results", jobs: int = 1, progress: Any = None,
                **executor: Any) -> Any:
        """:func:`rths.run.study.run_study`: the study's runs, reused or computed, and its tables."""
        from ...run.study import run_study

        return run_study(study, out_dir, jobs, progress, **executor)

    def describe(self, study: Any, config_path: str) -> list[str]:
        return describe_runs(study, config_path)


def describe_runs(study: Any, config_path: str) -> list[str]:
    """The validate lines of a study of runs: its expansion, rate and vRTHS structure."""
    from ...sweep import sweep_groups

    c = study.config
    cases = []
    if c.signals:
        cases.append(f"{len(c.signals)} signals")
    if c.vrths is not None:
        cases.append(f"{len(c.vrths.records)} records x {len(c.vrths.scaling.values)} scalings")
    sweep = (" x sweep " + " x ".join("(" + ", ".join(keys) + f")[{len(rows)}]" for keys, rows in sweep_groups(c.sweep))
             if c.sweep else "")
    out = [f"{config_path}: study {c.study!r} is valid: {len(study.runs)} runs "
           + ("(with placeholders for earlier studies' results) " if study.deferred else "")
           + f"(({' + '.join(cases)}) x {len(c.controllers)} controllers"
           + sweep
           + (f" x perturbation[{c.perturb.samples + int(c.perturb.include_nominal)}"
              + (" trials: the nominal + " + f"{c.perturb.samples} draws]" if c.perturb.include_nominal else "]")
              if c.perturb is not None else "")
           + f"), f_s = {c.sample_rate_hz:g} Hz, {c.substeps} RK4 sub-steps per tick"]
    if c.vrths is not None:
        from ...structures import build_structure

        frame = build_structure(c.vrths.structure)
        freqs = " / ".join(f"{f:.3f}" for f in frame.natural_frequencies_hz())
        ratios = " / ".join(f"{100 * z:.2f}" for z in frame.damping_ratios())
        out.append(f"vRTHS structure {frame.name!r}: {frame.n} floors, natural frequencies {freqs} Hz, "
                   f"damping {ratios} %, integrator {c.vrths.integrator}")
    return out


TRACKING = Tracking()
