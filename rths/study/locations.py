"""Where a config problem is: ``FILE:LINE: dotted.path`` from pydantic error locations and
the line map of :mod:`rths.study.yamlio`."""

import re

from pydantic import ValidationError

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
        elif isinstance(part, str) and (part in UNION_TAGS or (i < len(loc) - 1 and part[:1].isupper())):
            continue  # a discriminator tag or a model name inside the location
        else:
            node = None
        path.append(part)
    return tuple(path)


UNION_TAGS = set(CONTROLLER_TYPES) | set(BUILTIN_SENSORS) | {"sine", "chirp", "csv", "reference_response", "table4",
                                                             "explicit", "file", "synthetic", "block"}


SET_LINE = "--set"  # marks a value that came from the command line


def set_line(study=None):
    """The mark of a ``--set`` value in a study's line map: :data:`SET_LINE`, or in a file with
    ``studies:`` ``--set, study NAME``, the study it was applied to (scoped or not)."""
    return SET_LINE if study is None else f"{SET_LINE}, study {study}"


INTERNAL_ERROR = "rths could not check this config"


def _where(source, line):
    if isinstance(line, str) and (line == SET_LINE or line.startswith(SET_LINE + ", ")):
        return f"{source} ({line})"
    return f"{source}:{line}" if line else source


def _line_of(lines, path):
    for n in range(len(path), 0, -1):
        if path[:n] in lines:
            return lines[path[:n]]
    return None


def _format_error(err):
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, "):]
    if err["type"] not in ("missing", "extra_forbidden") and "input" in err:
        inp = err["input"]
        if isinstance(inp, (int, float, str, bool)) or inp is None:
            msg += f" (found {inp!r})"
    if err["type"] == "extra_forbidden":
        msg = "unknown key"
    return msg


def _validation_issues(exc: ValidationError, raw, lines, source, prefix=""):
    issues = []
    for err in exc.errors():
        path = _clean_path(raw, err["loc"])
        msg = _format_error(err)
        named = _NAMED.match(msg) if not path else None
        if named:  # a check across fields names its field first: "tune.controller: no controller ..."
            path, msg = tuple(named.group(1).split(".")), named.group(2)
        dotted = ".".join(map(str, path)) or "<top>"
        where = _where(source, _line_of(lines, path))
        issues.append((f"{prefix}{where}: {dotted}", msg))
    return issues


_NAMED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_@-]+)+): (.+)$", re.S)


def _issue_order(issue):
    # by line number where there is one; command-line and file-level problems last
    head = issue[0].split(": ")[0]
    tail = head.rsplit(":", 1)[-1]
    return (0, int(tail)) if tail.isdigit() else (1, 0)
