"""What a study kind is: the one object a ``kind:`` names, holding its schema, how its config is
checked and expanded into runs, how it executes and what it writes (see :mod:`rths.study.kinds`)."""

from pathlib import Path
from typing import Any, ClassVar

from pydantic import BaseModel


class StudyKind:
    """A kind of study (``kind: NAME``). A new kind is a subclass in a module of this package,
    registered in :data:`rths.study.kinds.KINDS`; docs/architecture.md says how.

    * ``name``: what ``kind:`` says; ``Config``: the pydantic model of its config (validated once,
      with every problem located ``FILE:LINE: key``);
    * ``runs_study``: its config is a tracking study's (signals, controllers, sweep, perturb),
      whose controller types, user blocks, sweep targets, files and references the loader
      resolves before validation; ``section``: the section it adds to such a study (its runs
      are the study without it: :meth:`plain_raw`);
    * :meth:`check`: problems of the validated config found by the kind (a test's length);
    * :meth:`expand`: the study's runs (their identity and resolved parameters);
    * :meth:`execute`: run what the study needs and write its folder under ``out_dir``;
    * :meth:`describe`: what ``rths validate`` says of a valid study (lines).
    """

    name: ClassVar[str] = ""
    Config: ClassVar[type[BaseModel]] = BaseModel
    runs_study: ClassVar[bool] = True
    section: ClassVar[str | None] = None

    def plain_raw(self, raw: dict[str, Any]) -> dict[str, Any]:
        """The raw config as a plain tracking study (what its runs are, and what each sweep point is
        validated as): without the kind and its section."""
        if "kind" not in raw and self.section not in raw:
            return raw
        return {k: v for k, v in raw.items() if k not in ("kind", self.section)}

    def check(self, config: Any, lines: dict[Any, Any], source: str) -> list[tuple[str, str]]:
        return []

    def expand(self, config: Any, raw: dict[str, Any], lines: dict[Any, Any], source: str, base_dir: Path,
               refs: Any = None) -> list[dict[str, Any]]:
        from ..expand import expand_runs

        return expand_runs(config, self.plain_raw(raw), lines, source, base_dir, refs)

    def execute(self, study: Any, out_dir: Any = "results", jobs: int = 1, progress: Any = None,
                **executor: Any) -> Any:  # pragma: no cover - every kind defines it
        raise NotImplementedError

    def describe(self, study: Any, config_path: str) -> list[str]:  # pragma: no cover - every kind defines it
        raise NotImplementedError
