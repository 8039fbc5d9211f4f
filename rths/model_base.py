"""The one configuration every typed config model shares, and the defaults every entry point shares."""

from pydantic import ConfigDict

STRICT_MODEL = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, defer_build=True)
"""Unknown keys rejected, instances immutable, and no NaN or infinity where a number is meant
(``.nan`` and ``.inf`` in a YAML file are errors at validation, not surprises at run time).
A model's validator is built at its first use (``defer_build``): a command that never meets a
study kind does not pay for its schema (40 ms of ``rths validate``)."""

DEFAULT_SAMPLE_RATE_HZ = 1024.0
"""f_s when a config or a call gives none: the paper's controller rate [Hz]."""

DEFAULT_SUBSTEPS = 2
"""The plant's RK4 sub-steps per tick when none are given (converged: README, scripts/substep_convergence.py)."""
