"""YAML loading that keeps line numbers and avoids PyYAML's YAML 1.1 surprises.

* ``1e-3`` is a float (PyYAML would read a string); ``yes``/``no``/``on``/``off`` stay strings
  (only ``true``/``false`` are booleans).
* Duplicate keys are an error instead of "last one wins".
* :func:`load_with_lines` returns the data and a map from key paths to 1-based line numbers.
"""

import re

import yaml

from .errors import ConfigError


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2-like floats and booleans."""


StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _walk(node, path, lines, dups):
    if isinstance(node, yaml.MappingNode):
        seen = set()
        for knode, vnode in node.value:
            key = knode.value
            if key in seen:
                dups.append((knode.start_mark.line + 1, path + (key,)))
            seen.add(key)
            lines[path + (key,)] = knode.start_mark.line + 1
            _walk(vnode, path + (key,), lines, dups)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines[path + (i,)] = item.start_mark.line + 1
            _walk(item, path + (i,), lines, dups)


def load_with_lines(text: str, source: str):
    """Parse ``text``; return ``(data, lines)``. Raises ConfigError with ``source:line``."""
    try:
        root = yaml.compose(text, Loader=StrictLoader)
        data = yaml.load(text, Loader=StrictLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else "?"
        raise ConfigError([(f"{source}:{line}: yaml", f"{exc.problem or exc}")]) from None
    lines: dict = {}
    dups: list = []
    if root is not None:
        _walk(root, (), lines, dups)
    if dups:
        raise ConfigError([(f"{source}:{ln}: {'.'.join(map(str, p))}", "duplicate key") for ln, p in dups])
    return data, lines


def parse_scalar(text: str):
    """A ``--set`` value, read with the same rules as the config file."""
    return yaml.load(text, Loader=StrictLoader) if text.strip() else ""
