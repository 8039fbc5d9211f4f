"""Where a config problem is: ``FILE:LINE: dotted.path`` from pydantic error locations and
the line map of :mod:`rths.study.yamlio`; the messages in plain words (an unknown key with its
``did you mean``); the switch of the loader's catch-all."""

import difflib
import os
import re
import types
import typing

from pydantic import BaseModel, ValidationError

from ..controllers import CONTROLLER_TYPES
from ..sensors import BUILTIN_SENSORS


def _clean_path(raw, loc):
    """Map a pydantic error location onto the data: drop union tags that are not keys."""
    node, path = raw, []
    for i, part in enumerate(loc):
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        elif isinstance(part, str) and (part in UNION_TAGS or (i < len(loc) - 1 and part[:1].isupper())
                                        or _MEMBER_LABEL.match(part)):
            continue  # a discriminator tag, a model name or a union member's label inside the location
        else:
            node = None
        path.append(part)
    return tuple(path)


_MEMBER_LABEL = re.compile(r"^[a-z][a-z0-9_-]*\[.*\]$", re.S)
"""pydantic's label of a union member in an error location (``literal['silva2020']``,
``list[float]``, ``function-after[...]``): never a key of the data."""


UNION_TAGS = set(CONTROLLER_TYPES) | set(BUILTIN_SENSORS) | {"sine", "chirp", "csv", "reference_response", "table4",
                                                             "explicit", "file", "synthetic", "block",
                                                             "PartitionShorthand", "PartitionSpec"}


SET_LINE = "--set"  # marks a value that came from the command line


def set_line(study=None):
    """The mark of a ``--set`` value in a study's line map: :data:`SET_LINE`, or in a file with
    ``studies:`` ``--set, study NAME``, the study it was applied to (scoped or not)."""
    return SET_LINE if study is None else f"{SET_LINE}, study {study}"


INTERNAL_ERROR = "rths could not check this config"


CATCH_ALL_SWITCH = "RTHS_NO_CATCH_ALL"
"""The environment variable that turns the loader's catch-all off (``RTHS_NO_CATCH_ALL=1``)."""


def catch_all_enabled() -> bool:
    """Whether the loader turns an internal error (a bug of rths) into the issue ``rths could not
    check this config (...); please report it``: yes, unless :data:`CATCH_ALL_SWITCH` (or its
    earlier name ``RTHS_DEBUG``) is set to anything but ``""`` or ``0``. Off, the exception
    propagates with its traceback: the fuzz tests run so, and any internal error fails them."""
    return all(os.environ.get(name, "") in ("", "0") for name in (CATCH_ALL_SWITCH, "RTHS_DEBUG"))


def did_you_mean(word, options):
    """``"; did you mean 'x'?"`` for the closest of ``options`` to ``word`` (difflib), or ``""``."""
    if not isinstance(word, str):
        return ""
    close = difflib.get_close_matches(word, sorted({o for o in options if isinstance(o, str)}), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _where(source, line):
    if isinstance(line, str) and (line == SET_LINE or line.startswith(SET_LINE + ", ")):
        return f"{source} ({line})"
    return f"{source}:{line}" if line else source


def _line_of(lines, path):
    for n in range(len(path), 0, -1):
        if path[:n] in lines:
            return lines[path[:n]]
    return None


_PLAIN = {
    "string_type": "expected text",
    "bool_type": "expected true or false",
    "bool_parsing": "expected true or false",
    "dict_type": "expected a mapping",
    "model_type": "expected a mapping of settings",
    "model_attributes_type": "expected a mapping of settings",
    "list_type": "expected a list",
    "tuple_type": "expected a list",
    "int_parsing_size": "expected an integer of at most 19 digits",
}
"""pydantic's messages that name its internals (``instance of PlantParams``) or Python's types,
in plain words."""


def _found(inp) -> str:
    """`` (found VALUE)``, a long value cut short."""
    shown = repr(inp)
    shown = shown if len(shown) <= 80 else shown[:77] + "..."
    if isinstance(inp, (int, float, str, bool)) or inp is None:
        return f" (found {shown})"
    if isinstance(inp, (list, dict)):
        return f" (found a {'list' if isinstance(inp, list) else 'mapping'} {shown})"
    return ""


def _format_error(err, model=None):
    """An error of pydantic's ``errors()`` in plain words; ``model``: the model validated (an unknown
    key's message then says the closest of the keys allowed where it is)."""
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    kind, ctx = err["type"], err.get("ctx") or {}
    if kind == "literal_error" and "expected" in ctx:
        msg = f"expected {ctx['expected']}"
    elif kind in _PLAIN:
        msg = _PLAIN[kind]
    if kind not in ("missing", "extra_forbidden") and "input" in err:
        inp = err["input"]
        # a check of ours says what it found (once); a model's check of a whole mapping needs no copy of it
        if not re.search(r"\bfound\b", msg) and not (isinstance(inp, (list, dict)) and kind == "value_error"):
            msg += _found(inp)
    if kind == "extra_forbidden":
        loc = tuple(err["loc"])
        options = keys_at(model, loc[:-1]) if model is not None and loc else set()
        if len(loc) == 1 and "study" in options:  # the top of a file: a study, or studies with defaults
            options |= {"studies", "defaults"}
        msg = "unknown key" + did_you_mean(loc[-1], options) if loc else "unknown key"
    return msg


def _alternatives(tp, tags=frozenset()):
    """``[(tags, type)]``: a type with ``Annotated`` unwrapped (its ``Tag`` kept) and unions flattened."""
    from pydantic import Tag

    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        base, *meta = typing.get_args(tp)
        return _alternatives(base, tags | {m.tag for m in meta if isinstance(m, Tag)})
    if origin in (typing.Union, types.UnionType):
        return [alt for arg in typing.get_args(tp) if arg is not type(None) for alt in _alternatives(arg, tags)]
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        field = tp.model_fields.get("type")
        literal = field.annotation if field is not None else None
        if typing.get_origin(literal) is typing.Literal:
            tags = tags | {v for v in typing.get_args(literal) if isinstance(v, str)}
        tags = tags | {tp.__name__}
    return [(tags, tp)]


def _step(tp, part):
    """The types the value at ``part`` of a value of type ``tp`` can have (a field, a mapping's
    entry, a list's item; a union tag selects its member)."""
    alts = _alternatives(tp)
    tagged = [t for tags, t in alts if isinstance(part, str) and part in tags]
    if tagged and not any(isinstance(t, type) and issubclass(t, BaseModel) and part in t.model_fields
                          for _, t in alts):
        return tagged
    out = []
    for _, t in alts:
        origin = typing.get_origin(t)
        if isinstance(t, type) and issubclass(t, BaseModel):
            if part in t.model_fields:
                out.append(t.model_fields[part].annotation)
        elif origin is dict and isinstance(part, str):
            out.append(typing.get_args(t)[1])
        elif origin in (list, tuple) and isinstance(part, int) and typing.get_args(t):
            out.append(typing.get_args(t)[0])
    return out


def keys_at(model, loc) -> set:
    """The keys a mapping at the pydantic location ``loc`` of ``model`` may have: the fields of the
    models it can be (empty when unknown)."""
    try:
        found = [model]
        for part in loc:
            found = [t for tp in found for t in _step(tp, part)]
        return {name for tp in found for _, t in _alternatives(tp)
                if isinstance(t, type) and issubclass(t, BaseModel) for name in t.model_fields}
    except Exception:  # noqa: BLE001 - a suggestion only: never a reason to fail
        return set()


def _validation_issues(exc: ValidationError, raw, lines, source, prefix="", model=None):
    """The located issues of ``exc``; ``model``: the model that was validated (its keys are what
    an unknown key's ``did you mean`` suggests)."""
    issues = []
    for err in exc.errors():
        path = _clean_path(raw, err["loc"])
        msg = _format_error(err, model)
        named = _NAMED.match(msg) if not path else None
        if named:  # a check across fields names its field first: "tune.controller: no controller ..."
            path, msg = _dotted_keys(tuple(named.group(1).split("."))), named.group(2)
        elif path == ("sweep",):  # a sweep check names its key first: "plant.actuator.m: the range ..."
            path, msg = _sweep_key(raw, msg)
        dotted = ".".join(map(str, path)) or "<top>"
        where = _where(source, _line_of(lines, path))
        issues.append((f"{prefix}{where}: {dotted}", msg))
    return issues


def _dotted_keys(path):
    """A path whose sweep, perturbation or sensitivity key is one dotted key of its mapping:
    ``('perturb', 'params', 'plant.actuator.m')``, as the line map has it."""
    for head in (("perturb", "params"), ("sensitivity", "params"), ("sweep", "zip"), ("sweep",)):
        if path[:len(head)] == head and len(path) > len(head) + 1:
            return head + (".".join(path[len(head):]),)
    return path


def _sweep_key(raw, msg):
    """``(path, message)`` of a sweep error whose message begins with its key (``KEY: ...``,
    ``zip.KEY: ...``)."""
    sweep = raw.get("sweep") if isinstance(raw, dict) else None
    head, sep, rest = msg.partition(": ")
    if isinstance(sweep, dict) and sep:
        if head in sweep and head != "zip":
            return ("sweep", head), rest
        if head.startswith("zip.") and "zip" in sweep:
            return ("sweep", "zip", head[len("zip."):]), rest
    return ("sweep",), msg


_NAMED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_@-]+)+): (.+)$", re.S)


def _issue_order(issue):
    # by line number where there is one; command-line and file-level problems last
    head = issue[0].split(": ")[0]
    tail = head.rsplit(":", 1)[-1]
    return (0, int(tail)) if tail.isdigit() else (1, 0)
