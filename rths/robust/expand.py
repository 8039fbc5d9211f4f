"""A tune's trials as plain studies: the base study with only the tuned controller, the trial's
values as one-value sweep axes (so that every trial's runs have their own ids, and resume by
provenance like any study's), and no histories."""

import copy

from pydantic import ValidationError

from ..errors import ConfigError
from ..study.expand import expand_runs
from ..study.locations import _validation_issues
from ..study.schema import Study, StudyConfig, plain_raw
from ..study.user_blocks import _resolve_blocks


def tuned_axes(tune) -> dict:
    """``{param: dotted key}`` of a tune: ``kp -> controllers.proposed.kp``."""
    return {name: f"controllers.{tune.controller}.{name}" for name in tune.params}


def configured_values(config) -> dict:
    """The tuned parameters' values as configured (the baseline a tune is compared with)."""
    spec = config.controllers[config.tune.controller]
    return {name: getattr(spec, name) for name in config.tune.params}


def trial_raw(raw: dict, tune, values: dict) -> dict:
    """The raw config of one trial: a tracking study of the tuned controller at ``values``."""
    out = copy.deepcopy(plain_raw(raw))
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
        issues += _validation_issues(exc, checked, lines, source)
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
