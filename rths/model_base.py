"""The one configuration every typed config model shares."""

from pydantic import ConfigDict

STRICT_MODEL = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, defer_build=True)
"""Unknown keys rejected, instances immutable, and no NaN or infinity where a number is meant
(``.nan`` and ``.inf`` in a YAML file are errors at validation, not surprises at run time).
A model's validator is built at its first use (``defer_build``): a command that never meets a
study kind does not pay for its schema (40 ms of ``rths validate``)."""
