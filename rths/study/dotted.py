"""Dotted keys into lists (``sensors.0.streams``): the index check that the raw edits and the
schema both use (a leaf module, so that neither imports the other)."""

import re
from typing import Any


class DottedKeyError(ValueError):
    """A dotted key that addresses no element of a list (``sensors.5.enabled`` with two sensors)."""


_INDEX = re.compile(r"^[0-9]+$")


def _list_index(node: list[Any], part: str, done: list[str]) -> int:
    """The element ``part`` of the list at ``done`` (its dotted key parts), or DottedKeyError."""
    n = len(node)
    at = ".".join(done)
    has = f"{at} is a list of {n} entr{'y' if n == 1 else 'ies'}"
    if not _INDEX.match(part):
        raise DottedKeyError(f"{has}; expected an index ({'0' if n == 1 else f'0..{n - 1}' if n else 'none'}) after "
                             f"{at}, found {part!r}")
    if int(part) >= n:
        raise DottedKeyError(f"{has}; index {part} is out of range (expected "
                             f"{'0' if n == 1 else f'0..{n - 1}' if n else 'no index: the list is empty'})")
    return int(part)
