"""Dotted keys (``plant.actuator.m``, ``sensors.0.streams``): the index check that the raw edits and
the schema both use, and the value a key addresses in a validated config (a leaf module, so that
neither the schema nor the robust studies import the other for it)."""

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


def dotted_value(model: Any, key: str) -> Any:
    """The value at a dotted key of a validated config (attributes and mapping entries)."""
    node = model
    for part in key.split("."):
        if isinstance(node, (list, tuple)):  # a list element: sensors.0.displacement_power
            if not (part.isascii() and part.isdigit() and int(part) < len(node)):
                return None
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node:
                return None
            node = node[part]
        else:
            if not hasattr(node, part):
                return None
            node = getattr(node, part)
    return node
