"""YAML loading that keeps line numbers, avoids PyYAML's YAML 1.1 surprises, and refuses input
that is not a config.

* ``1e-3`` is a float (PyYAML would read a string); ``yes``/``no``/``on``/``off`` stay strings
  (only ``true``/``false`` are booleans); dates stay strings.
* Duplicate keys are an error instead of "last one wins".
* Only plain data: mappings with text keys, lists, text, numbers, booleans and null. Tags that
  build anything else (``!!binary``, ``!!set``, ``!!timestamp``, ``!!python/...``, unknown
  ``!tags``) are errors.
* Bounded: a file of at most :data:`MAX_BYTES`, nesting at most :data:`MAX_DEPTH` deep, and
  aliases that expand to at most :data:`MAX_NODES` values (no "billion laughs").
* :func:`load_with_lines` returns the data and a map from key paths to 1-based line numbers.
"""

import re

import yaml

from ..errors import ConfigError

MAX_BYTES = 4 * 1024 * 1024
MAX_DEPTH = 64
MAX_NODES = 200_000


class StrictLoader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2-like floats and booleans, and only plain data types."""


StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers
            if tag not in ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:timestamp")]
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

_PLAIN_TAGS = {f"tag:yaml.org,2002:{t}" for t in ("str", "int", "float", "bool", "null", "map", "seq")}


def _unsupported(loader, node):
    raise yaml.constructor.ConstructorError(
        None, None, f"unsupported tag {node.tag!r}: a config holds mappings, lists, text, numbers, true/false and null",
        node.start_mark)


for _tag in ("binary", "timestamp", "set", "omap", "pairs"):
    StrictLoader.add_constructor(f"tag:yaml.org,2002:{_tag}", _unsupported)
StrictLoader.add_constructor(None, _unsupported)


def _line(mark):
    return mark.line + 1 if mark is not None else "?"


def _check_nodes(root, source):
    """Depth and expanded size of the node graph (aliases counted as often as they expand),
    without recursion; text keys only."""
    expanded = {}  # id(node) -> values it expands to
    stack = [(root, 1, False)]
    while stack:
        node, depth, done = stack.pop()
        if depth > MAX_DEPTH:
            raise ConfigError([(f"{source}:{_line(node.start_mark)}: yaml",
                                f"nesting deeper than {MAX_DEPTH} levels; expected a config")])
        if isinstance(node, yaml.ScalarNode):
            expanded[id(node)] = 1
            continue
        children = [c for kv in node.value for c in kv] if isinstance(node, yaml.MappingNode) else list(node.value)
        if not done:
            if id(node) in expanded:
                continue
            expanded[id(node)] = None  # in progress: a cycle through aliases is refused below
            stack.append((node, depth, True))
            for child in children:
                if id(child) in expanded and expanded[id(child)] is None:
                    raise ConfigError([(f"{source}:{_line(child.start_mark)}: yaml", "an alias refers to itself")])
                stack.append((child, depth + 1, False))
            continue
        total = 1 + sum(expanded[id(c)] for c in children)
        if total > MAX_NODES:
            raise ConfigError([(f"{source}:{_line(node.start_mark)}: yaml",
                                f"aliases expand to more than {MAX_NODES} values; expected a config")])
        expanded[id(node)] = total


def _walk(node, path, lines, dups, issues, source):
    # iterative (nesting is bounded, but a stack keeps the Python recursion limit out of it)
    stack = [(node, path)]
    while stack:
        node, path = stack.pop()
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for knode, vnode in node.value:
                if isinstance(knode, yaml.ScalarNode) and knode.tag == "tag:yaml.org,2002:merge":
                    stack.append((vnode, path))  # << : *defaults merges into this mapping
                    continue
                if not isinstance(knode, yaml.ScalarNode) or knode.tag != "tag:yaml.org,2002:str":
                    shown = knode.value if isinstance(knode, yaml.ScalarNode) else f"a {knode.id}"
                    issues.append((f"{source}:{_line(knode.start_mark)}: {'.'.join(map(str, path)) or '<top>'}",
                                   f"expected a text key, found {shown!r}"))
                    continue
                key = knode.value
                if key in seen:
                    dups.append((knode.start_mark.line + 1, path + (key,)))
                seen.add(key)
                lines.setdefault(path + (key,), knode.start_mark.line + 1)
                stack.append((vnode, path + (key,)))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                lines.setdefault(path + (i,), item.start_mark.line + 1)
                stack.append((item, path + (i,)))


def _top_level_bulk(data: bytes) -> str:
    """Where the bytes of an oversized file are: the top-level key that holds most of them (its
    lines), or its first line when it does not begin as a mapping of settings."""
    key_line = re.compile(rb"^([A-Za-z_][A-Za-z0-9_.-]*)[ \t]*:(?:[ \t]|$)")
    starts, offset = [], 0
    for number, line in enumerate(data.split(b"\n"), start=1):
        m = key_line.match(line)
        if m:
            starts.append((offset, number, m.group(1).decode("ascii")))
        offset += len(line) + 1
    if not starts:
        first = next((ln for ln in data.split(b"\n", 50)[:50] if ln.strip() and not ln.lstrip().startswith(b"#")), b"")
        shown = first[:60].decode("utf-8", "replace")
        return f"; it does not begin as a YAML mapping of study settings (line 1: {shown!r}); is it a data file?"
    ends = [*starts[1:], (len(data), data.count(b"\n") + 2, "")]
    spans = [(nxt[0] - cur[0], cur, nxt[1] - 1) for cur, nxt in zip(starts, ends)]
    size, (_, first_line, key), last = max(spans)
    return f"; `{key}:` (lines {first_line}-{last}) holds {100 * size / len(data):.0f} % of it"


def decode_config(data: bytes, source: str) -> str:
    """The text of a config file: UTF-8 (a BOM is allowed), at most :data:`MAX_BYTES`. An oversized
    file is refused with its size, where its bulk is, and (read as text) its encoding's problem if it
    has one: what is wrong with a 10 MB "config" is rarely only its size."""
    if len(data) > MAX_BYTES:
        size = (f"the file has {len(data)} bytes ({len(data) / 2**20:.1f} MiB); expected a config of at most "
                f"{MAX_BYTES} bytes ({MAX_BYTES // 2**20} MiB; a study is a few kB)")
        try:
            text = _decode(data, source)
        except ConfigError as exc:  # not UTF-8 text: that, and the size
            raise ConfigError([(source, size), *exc.issues]) from None
        issues = [(source, size + _top_level_bulk(data))]
        if "\x00" in text:
            line = text[: text.index("\x00")].count("\n") + 1
            issues.append((f"{source}:{line}", "a NUL character; expected YAML text (a binary file?)"))
        raise ConfigError(issues)
    return _decode(data, source)


def _decode(data: bytes, source: str) -> str:
    for bom, name in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"), (b"\xff\xfe", "UTF-16"),
                      (b"\xfe\xff", "UTF-16")):
        if data.startswith(bom):
            raise ConfigError([(f"{source}:1", f"the file is {name} text; expected UTF-8 (save it as UTF-8)")])
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError([(f"{source}:{line}",
                            f"byte 0x{data[exc.start]:02x} is not UTF-8 text; expected a UTF-8 YAML file")]) from None
    return text


def load_with_lines(text: str, source: str):
    """Parse ``text``; return ``(data, lines)``. Raises ConfigError with ``source:line``."""
    if "\x00" in text:
        line = text[: text.index("\x00")].count("\n") + 1
        raise ConfigError([(f"{source}:{line}", "a NUL character; expected YAML text (a UTF-16 file saved as UTF-8?)")])
    lines: dict = {}
    dups: list = []
    issues: list = []
    loader = None
    try:
        loader = StrictLoader(text)  # the reader refuses control characters here
        root = loader.get_single_node()
        if root is not None:
            _check_nodes(root, source)
            # before construction, which rewrites merge keys (<<) into their mappings
            _walk(root, (), lines, dups, issues, source)
            issues += [(f"{source}:{ln}: {'.'.join(map(str, p))}", "duplicate key") for ln, p in dups]
            if issues:
                raise ConfigError(issues)
        data = loader.construct_document(root) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        raise ConfigError([(f"{source}:{_line(mark)}: yaml", f"{exc.problem or exc}")]) from None
    except yaml.reader.ReaderError as exc:  # a character YAML does not allow (control characters)
        line = text[: max(0, exc.position)].count("\n") + 1
        code = ord(exc.character) if isinstance(exc.character, str) else int(exc.character)
        raise ConfigError([(f"{source}:{line}: yaml",
                            f"the control character U+{code:04X} is not allowed in YAML text")]) from None
    except yaml.YAMLError as exc:
        raise ConfigError([(f"{source}: yaml", str(exc))]) from None
    except RecursionError:
        raise ConfigError([(f"{source}: yaml", f"nesting deeper than {MAX_DEPTH} levels; expected a config")]) from None
    finally:
        if loader is not None:
            loader.dispose()
    return data, lines


def parse_scalar(text: str, source: str = "--set"):
    """A ``--set`` value, read with the same rules (and bounds) as the config file."""
    if not text.strip():
        return ""
    return load_with_lines(text, source)[0]
