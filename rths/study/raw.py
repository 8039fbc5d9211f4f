"""Edits of the raw (parsed, not yet validated) config: defaults merged into studies,
``--set`` overrides (read and scoped by :mod:`rths.study.select`), controller types filled in
from names."""

import copy
import re

from ..controllers import CONTROLLER_TYPES
from ..dotted import _INDEX, DottedKeyError, _list_index
from .locations import _where, set_line


def _fill_controller_types(raw):
    """A controller named after a type may omit ``type`` (``controllers: {im: {}}``)."""
    ctrls = raw.get("controllers") if isinstance(raw, dict) else None
    if isinstance(ctrls, dict):
        for name, spec in list(ctrls.items()):
            if spec is None:
                spec = ctrls[name] = {}
            if isinstance(spec, dict) and "type" not in spec and "block" not in spec and name in CONTROLLER_TYPES:
                spec["type"] = name


def path_of(data, dotted: str) -> tuple:
    """The key path of ``dotted`` in ``data``: its parts, those that address a list element as
    integers (``sensors.0.streams`` -> ``('sensors', 0, 'streams')``, the form of the line map's paths)."""
    parts, node = dotted.split("."), data
    out: list[str | int] = []
    for part in parts:
        if isinstance(node, list) and _INDEX.match(part) and int(part) < len(node):
            out.append(int(part))
            node = node[int(part)]
        else:
            out.append(part)
            node = node.get(part) if isinstance(node, dict) else None
    return tuple(out)


def dotted_problem(data, dotted: str):
    """Why ``set_dotted(data, dotted, ...)`` would fail (a list element that does not exist), or None."""
    parts, node = dotted.split("."), data
    for i, part in enumerate(parts):
        if isinstance(node, list):
            try:
                node = node[_list_index(node, part, parts[:i])]
            except DottedKeyError as exc:
                return str(exc)
        elif isinstance(node, dict):
            node = node.get(part)
        else:
            return None
    return None


def set_dotted(data: dict, dotted: str, value):
    """Set ``data[a][b][c] = value`` for ``dotted = 'a.b.c'``, creating mappings as needed; a part
    after a list is the index of one of its elements (``sensors.0.streams``, ``vrths.scaling.pga_g.1``),
    which must exist (:class:`DottedKeyError` naming the key otherwise)."""
    parts = dotted.split(".")
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            key = _list_index(node, part, parts[:i])
        else:
            key = part
        if last:
            node[key] = value
        else:
            if not isinstance(node[key] if isinstance(node, list) else node.get(key), (dict, list)):
                node[key] = {}
            node = node[key]


DOTTED_KEY = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.@-]*$")


def _set_override(raw, lines, key, parsed, study=None, source=""):
    """Set one checked ``--set`` key (``sweep.`` keys are dotted themselves), marked as the
    command line's in ``lines`` (``study``: the study of a file with ``studies:`` it was applied to):
    the value's own keys too (the file's lines under it are forgotten), and a mapping it made.
    Returns the issues (a key through a list whose element does not exist), at ``FILE (--set)``."""
    if key.startswith("sweep."):
        if not isinstance(raw.get("sweep"), dict):
            raw["sweep"] = {}
        raw["sweep"][key[len("sweep."):]] = parsed
        parts = ("sweep", key[len("sweep."):])
    else:
        try:
            set_dotted(raw, key, parsed)
        except DottedKeyError as exc:
            return [(f"{_where(source, set_line(study))}: {key}", str(exc))]
        parts = path_of(raw, key)
    for p in [p for p in lines if len(p) > len(parts) and p[:len(parts)] == parts]:
        del lines[p]
    for n in range(1, len(parts)):
        lines.setdefault(parts[:n], set_line(study))
    lines[parts] = set_line(study)
    return []


def _deep_merge(base, over):
    out = copy.deepcopy(base)
    for k, v in over.items():
        out[k] = _deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else copy.deepcopy(v)
    return out
