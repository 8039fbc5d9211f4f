"""``kind: identify``: the offline identification test (model-spec 5; the paper's Sec. 3.2 and
4.2) of the plant or of a measured file; writes the fitted nominal models, the delay, x0 and the
KF-ADC theta0 that later studies read with ``{from: ...}`` (:mod:`rths.identification`)."""

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, Field

from ... import __version__
from ...identification.settings import IdentificationSettings
from ...model_base import DEFAULT_SAMPLE_RATE_HZ, DEFAULT_SUBSTEPS, STRICT_MODEL
from ...plant import PlantParams
from ..expand import MAX_TICKS
from ..locations import _line_of, _where
from ..schema import NAME_PATTERN
from .base import StudyKind


class IdentifyConfig(BaseModel):
    """An identification study (``kind: identify``): model-spec 5, the paper's Sec. 3.2 and 4.2."""

    model_config = STRICT_MODEL

    study: str = Field(pattern=NAME_PATTERN)
    kind: Literal["identify"]
    description: str = ""
    sample_rate_hz: float = Field(DEFAULT_SAMPLE_RATE_HZ, gt=0)
    substeps: int = Field(DEFAULT_SUBSTEPS, ge=1, le=4096)
    plant: PlantParams = PlantParams()
    identification: IdentificationSettings = IdentificationSettings()

    @property
    def sweep(self):
        return {}

    @property
    def axes(self):
        return []


class Identify(StudyKind):
    name = "identify"
    Config = IdentifyConfig
    runs_study = False

    def check(self, config: Any, lines: dict[Any, Any], source: str) -> list[tuple[str, str]]:
        return identify_issues(config, lines, source)

    def expand(self, config: Any, raw: dict[str, Any], lines: dict[Any, Any], source: str, base_dir: Path,
               refs: Any = None) -> list[dict[str, Any]]:
        return []  # one test, not runs

    def execute(self, study: Any, out_dir: Any = "results", jobs: int = 1, progress: Any = None,
                **executor: Any) -> Any:
        return run_identify_study(study, out_dir)

    def describe(self, study: Any, config_path: str) -> list[str]:
        c = study.config
        ident = c.identification
        test = (f"measured data {ident.data.path}" if ident.data is not None else
                f"{ident.signal.f0_hz:g}-{ident.signal.f1_hz:g} Hz chirp, {ident.signal.duration_s:g} s, "
                f"{ident.input} input")
        return [f"{config_path}: identification study {c.study!r} is valid: {test}, orders {ident.orders}"]


def identify_issues(cfg, lines, source):
    """The simulated tests of an identification study (its chirp and its delay test), checked for
    their length in ticks as a run's is (``sample_rate_hz: 1e308`` would ask for inf samples)."""
    if cfg.identification.data is not None:  # measured: nothing is simulated
        return []
    issues = []
    for name in ("signal", "delay_test"):
        path = ("identification", name)
        duration = getattr(cfg.identification, name).duration_s
        n = duration * cfg.sample_rate_hz
        line = lines.get(path) or lines.get(("sample_rate_hz",)) or _line_of(lines, path)  # the test's, else the rate's
        where = f"{_where(source, line)}: {'.'.join(path)}"
        if not n <= MAX_TICKS:  # inf too
            issues.append((where, f"{duration:g} s at {cfg.sample_rate_hz:g} Hz is {n:.3g} ticks; expected at most "
                                  f"{MAX_TICKS} (shorten duration_s or lower sample_rate_hz)"))
        elif n < 2:
            issues.append((where, f"{duration:g} s at {cfg.sample_rate_hz:g} Hz is fewer than 2 ticks"))
    return issues


def run_identify_study(study, out_dir="results"):
    """Run an identification study; writes DIR/<study>/ and returns (fits, summary)."""
    from ...identification.experiment import identify
    from ...identification.results import write_identification
    from ...results.tables import library_versions

    cfg = study.config
    root = Path(out_dir) / study.name
    root.mkdir(parents=True, exist_ok=True)
    data, fits, frf, summary = identify(cfg.identification, cfg.sample_rate_hz, cfg.plant, cfg.substeps, study.base_dir)
    provenance = {"config": cfg.model_dump(mode="json"), "source": study.source, "version": __version__,
                  "libraries": library_versions()}
    write_identification(root, data, fits, frf, summary, provenance)
    return fits, summary


IDENTIFY = Identify()
