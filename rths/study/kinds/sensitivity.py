"""``kind: sensitivity``: a global sensitivity study. The sampled parameters are one zip group of
a Saltelli sample (SALib) beside the study's sweep; the runs are a tracking study's, and the Sobol
indices of the indicator to each parameter are written to ``sensitivity.parquet``
(:mod:`rths.robust.sensitivity`)."""

import math
import sys
from pathlib import Path
from typing import Any, Literal

from pydantic import model_validator

from ...dotted import dotted_value
from ...robust.settings import SensitivitySpec
from ...sweep import sweep_groups
from ..schema import StudyConfig, _dotted_problem
from .base import StudyKind
from .tracking import describe_runs


class SensitivityConfig(StudyConfig):
    """A global sensitivity study (``kind: sensitivity``): Sobol indices of an indicator to the
    uncertain parameters, sampled by SALib (:mod:`rths.robust.sensitivity`)."""

    kind: Literal["sensitivity"]  # type: ignore[assignment]  # pydantic: each subclass its own discriminator tag
    sensitivity: SensitivitySpec

    @model_validator(mode="after")
    def _sampled_keys(self):
        if self.perturb is not None:
            raise ValueError("perturb: a sensitivity study samples its parameters itself (sensitivity.params)")
        if self.select is not None:
            raise ValueError("select: not for a sensitivity study")
        for key in self.sensitivity.params:
            value = dotted_value(self, key)
            if key.split(".")[0] in ("study", "sweep", "perturb", "seed", "select", "comparison", "sensitivity"):
                raise ValueError(f"sensitivity.params.{key}: cannot sample {key.split('.')[0]!r}")
            if _dotted_problem(self, key):
                raise ValueError(f"sensitivity.params.{key}: {_dotted_problem(self, key)}")
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ValueError(f"sensitivity.params.{key}: expected a numeric parameter, found {value!r}")
            if not abs(value) <= sys.float_info.max:
                raise ValueError(f"sensitivity.params.{key}: expected a value within the floats, found {value!r:.30}")
            lo, hi = self.sensitivity.params[key].bounds(float(value))
            if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(hi - lo) and lo < hi):
                around = f" (rel {self.sensitivity.params[key].rel:g} of the configured {value:g})" \
                    if self.sensitivity.params[key].rel is not None else ""
                raise ValueError(f"sensitivity.params.{key}: the range {lo:g} .. {hi:g}{around} is "
                                 f"{'empty' if lo == hi else 'beyond the floats'}; expected finite low < high "
                                 f"(a parameter configured as 0 needs low and high)")
            if key in [k for keys, _ in sweep_groups(self.sweep) for k in keys]:
                raise ValueError(f"sensitivity.params.{key}: also a sweep axis")
        return self

    def groups(self):
        """The sweep's groups and the Saltelli sample, as one zip group of the sampled keys."""
        from ...robust.sampling import saltelli_group

        base = {k: dotted_value(self, k) for k in self.sensitivity.params}
        return [*sweep_groups(self.sweep), saltelli_group(self.sensitivity, base, self.seed)]


class Sensitivity(StudyKind):
    name = "sensitivity"
    Config = SensitivityConfig
    section = "sensitivity"

    def execute(self, study: Any, out_dir: Any = "results", jobs: int = 1, progress: Any = None,
                **executor: Any) -> Any:
        """The runs (:func:`rths.run.study.run_study`), then the Sobol indices of their table."""
        from ...robust.sensitivity import write_sensitivity
        from ...run.study import run_study

        outcome = run_study(study, out_dir, jobs, progress, **executor)
        write_sensitivity(Path(out_dir) / study.name, outcome.table, study.config, outcome.metadata)
        return outcome

    def describe(self, study: Any, config_path: str) -> list[str]:
        sv = study.config.sensitivity
        return [f"{config_path}: sensitivity study {study.config.study!r}: Sobol indices of {sv.indicator} to "
                f"{len(sv.params)} parameters, {sv.samples} base samples x {len(sv.params) + 2} = "
                f"{sv.samples * (len(sv.params) + 2)} points per case and controller",
                *describe_runs(study, config_path)]


SENSITIVITY = Sensitivity()
