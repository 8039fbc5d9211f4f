"""Edits of the raw (parsed, not yet validated) config: defaults merged into studies,
``--set`` overrides (read and scoped by :mod:`rths.study.select`), controller types filled in
from names."""

import copy
import re

from ..controllers import CONTROLLER_TYPES
from .locations import set_line


def _fill_controller_types(raw):
    """A controller named after a type may omit ``type`` (``controllers: {im: {}}``)."""
    ctrls = raw.get("controllers") if isinstance(raw, dict) else None
    if isinstance(ctrls, dict):
        for name, spec in list(ctrls.items()):
            if spec is None:
                spec = ctrls[name] = {}
            if isinstance(spec, dict) and "type" not in spec and "block" not in spec and name in CONTROLLER_TYPES:
                spec["type"] = name


def set_dotted(data: dict, dotted: str, value):
    """Set ``data[a][b][c] = value`` for ``dotted = 'a.b.c'``, creating mappings as needed."""
    parts = dotted.split(".")
    node = data
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[parts[-1]] = value


DOTTED_KEY = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.@-]*$")


def _set_override(raw, lines, key, parsed, study=None):
    """Set one checked ``--set`` key (``sweep.`` keys are dotted themselves), marked as the
    command line's in ``lines`` (``study``: the study of a file with ``studies:`` it was applied to):
    the value's own keys too (the file's lines under it are forgotten), and a mapping it made."""
    if key.startswith("sweep."):
        if not isinstance(raw.get("sweep"), dict):
            raw["sweep"] = {}
        raw["sweep"][key[len("sweep."):]] = parsed
        parts = ("sweep", key[len("sweep."):])
    else:
        set_dotted(raw, key, parsed)
        parts = tuple(key.split("."))
    for p in [p for p in lines if len(p) > len(parts) and p[:len(parts)] == parts]:
        del lines[p]
    for n in range(1, len(parts)):
        lines.setdefault(parts[:n], set_line(study))
    lines[parts] = set_line(study)


def _deep_merge(base, over):
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out
