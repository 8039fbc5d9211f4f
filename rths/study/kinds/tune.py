"""``kind: tune``: a robust calibration. Each trial of an optimiser sets the tuned controller's
parameters, runs the study's cases over its plant samples and noise seeds as a plain study, and
scores them by the objective (:mod:`rths.robust.tune`); writes ``trials.parquet``, ``best.json``
and ``selection.json``."""

import copy
from pathlib import Path
from typing import Any, Literal

from pydantic import ValidationError, model_validator

from ...errors import ConfigError
from ...robust.settings import TuneSpec, configured_values, tuned_axes
from ..expand import expand_runs
from ..locations import _validation_issues
from ..schema import Study, StudyConfig
from ..user_blocks import _resolve_blocks
from .base import StudyKind
from .tracking import describe_runs


class TuneConfig(StudyConfig):
    """A robust calibration (``kind: tune``): the study's cases, plant samples and noise seeds
    are the set each trial's parameters are judged on (:mod:`rths.robust.tune`)."""

    kind: Literal["tune"]  # type: ignore[assignment]  # pydantic: each subclass its own discriminator tag
    tune: TuneSpec

    @model_validator(mode="after")
    def _tuned_fields(self):
        t = self.tune
        if t.controller not in self.controllers:
            raise ValueError(f"tune.controller: no controller named {t.controller!r} "
                             f"(have: {', '.join(self.controllers)})")
        spec = self.controllers[t.controller]
        fields = [f for f in type(spec).model_fields if f not in ("type",)]
        for name in t.params:
            if name not in fields:
                raise ValueError(f"tune.params.{name}: not a parameter of controller {t.controller!r} "
                                 f"(type {getattr(spec, 'type', '?')}; has {', '.join(fields)})")
            key = f"controllers.{t.controller}.{name}"
            if key in self.axes:
                raise ValueError(f"tune.params.{name}: {key} is also a sweep or perturbation axis")
        if self.select is not None:
            raise ValueError("select: a tune study writes its own selection (best.json, selection.json)")
        return self


class Tune(StudyKind):
    name = "tune"
    Config = TuneConfig
    section = "tune"

    def expand(self, config: Any, raw: dict[str, Any], lines: dict[Any, Any], source: str, base_dir: Path,
               refs: Any = None) -> list[dict[str, Any]]:
        return tune_trial_runs(config, raw, lines, source, base_dir, refs)  # the configured values' runs

    def execute(self, study: Any, out_dir: Any = "results", jobs: int = 1, progress: Any = None,
                **executor: Any) -> Any:
        """:func:`rths.robust.tune.run_tune` (``executor``: ``fresh`` only; a tune runs its trials'
        runs in processes when ``jobs`` > 1)."""
        from ...robust.tune import run_tune

        return run_tune(study, out_dir, jobs, progress, bool(executor.get("fresh", False)), trial_study=trial_study)

    def describe(self, study: Any, config_path: str) -> list[str]:
        c = study.config
        t = c.tune
        return [f"{config_path}: tune study {c.study!r} is valid: {t.optimiser.trials} trials"
                + (" + the configured values" if t.baseline else "") + f" of {t.optimiser.name} "
                f"(seed {t.optimiser.seed}) over {', '.join(t.params)} of {t.controller}, "
                f"objective {t.objective.describe()}; each trial is the runs below", *describe_runs(study, config_path)]


def trial_raw(raw: dict, tune, values: dict) -> dict:
    """The raw config of one trial: a tracking study of the tuned controller at ``values``."""
    out = copy.deepcopy(TUNE.plain_raw(raw))
    out["controllers"] = {tune.controller: out["controllers"][tune.controller]}
    sweep = dict(out.get("sweep") or {})
    for name, key in tuned_axes(tune).items():
        sweep[key] = [values[name]]
    out["sweep"] = sweep
    out["save_histories"] = False
    out.pop("select", None)
    return out


def _expand(raw_t, lines, source, base_dir, refs=None):
    checked = copy.deepcopy(raw_t)
    issues = _resolve_blocks(checked, lines, source, base_dir)
    try:
        cfg = StudyConfig.model_validate(checked)
    except ValidationError as exc:
        issues += _validation_issues(exc, checked, lines, source, model=StudyConfig)
    if issues:
        raise ConfigError(issues)
    return cfg, expand_runs(cfg, raw_t, lines, source, base_dir, refs)


def tune_trial_runs(config, raw, lines, source, base_dir, refs=None, values=None):
    """The runs of the trial at ``values`` (default: the configured values)."""
    values = configured_values(config) if values is None else values
    return _expand(trial_raw(raw, config.tune, values), lines, source, base_dir, refs)[1]


def trial_study(study, values: dict) -> Study:
    """The plain study of one trial of the tune ``study`` (raises ConfigError for a value the
    controller rejects)."""
    raw_t = trial_raw(study.raw, study.config.tune, values)
    cfg, runs = _expand(raw_t, study.lines, study.source, study.base_dir)
    out = Study(cfg, raw_t, study.source, study.base_dir, runs)
    out.lines = study.lines
    return out


TUNE = Tune()
