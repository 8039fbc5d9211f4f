"""The small configs of the measured-data commands, read from YAML and command-line flags.

Each command (``rths evaluate``, ``rths replay``, ``rths fit-damper``) takes an optional YAML
file (``--config``) and flags; a flag sets the same dotted key as the file (``--units mm`` is
``data.units: mm``, ``--column measured=lvdt`` is ``data.columns.measured: lvdt``) and wins over
it; ``--set dotted.key=value`` reaches every other key. Problems are collected and reported as
``FILE:LINE: dotted.key: message`` (``--flag`` for flags), like the study configs.
"""

from __future__ import annotations

from pathlib import Path

from pydantic import ValidationError

from ..errors import ConfigError
from ..study.locations import _line_of

FLAG = "flag"


def _where(source, line):
    # a flag's location is its name (``--units``); a study config's is rths.study.locations._where
    if isinstance(line, str):
        return line
    return f"{source}:{line}" if line else source


def set_dotted(data: dict, dotted, value):
    parts = dotted if isinstance(dotted, (list, tuple)) else dotted.split(".")
    node = data
    for part in parts[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[parts[-1]] = value


def load_settings(model, config=None, flags=(), sets=()):
    """Validate ``model`` from a YAML file, flag values and ``--set`` items.

    ``flags``: [(dotted key or key tuple, value, flag name)] for the flags that were given.
    ``sets``: ["dotted.key=value"]. Returns (settings, base folder for relative paths).
    """
    from ..study.yamlio import load_with_lines, parse_scalar

    raw, lines = {}, {}
    source = "command line"
    base = Path(".")
    if config is not None:
        config = Path(config)
        source = str(config)
        if not config.is_file():
            raise ConfigError([(source, "config file not found")])
        raw, lines = load_with_lines(config.read_text(), source)
        if raw is None:
            raw = {}
        if not isinstance(raw, dict):
            raise ConfigError([(f"{source}:1", "expected a mapping of settings at the top level")])
        base = config.parent
    issues = []
    for key, value, flag in flags:
        parts = tuple(key) if isinstance(key, (list, tuple)) else tuple(key.split("."))
        set_dotted(raw, parts, value)
        lines[parts] = f"{flag} (flag)"
    for item in sets:
        if "=" not in item:
            issues.append((f"--set {item}", "expected dotted.key=value"))
            continue
        key, value = (p.strip() for p in item.split("=", 1))
        parts = tuple(key.split("."))
        set_dotted(raw, parts, parse_scalar(value))
        lines[parts] = f"--set {key}"
    if issues:
        raise ConfigError(issues)
    try:
        settings = model.model_validate(raw)
    except ValidationError as exc:
        for err in exc.errors():
            path = tuple(p for p in err["loc"] if not (isinstance(p, str) and p[:1].isupper()))
            msg = err["msg"].removeprefix("Value error, ")
            if err["type"] == "extra_forbidden":
                from ..study.locations import did_you_mean, keys_at

                msg = "unknown key" + did_you_mean(err["loc"][-1], keys_at(model, tuple(err["loc"])[:-1]))
            elif "input" in err and isinstance(err["input"], (int, float, str, bool)) and err["type"] != "missing":
                msg += f" (found {err['input']!r})"
            issues.append((f"{_where(source, _line_of(lines, path))}: {'.'.join(map(str, path)) or '<top>'}", msg))
        raise ConfigError(issues) from None
    return settings, base
