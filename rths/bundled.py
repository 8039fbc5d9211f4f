"""The example configs that ship inside the package (``rths/examples/``), named ``example:NAME``.

The paper's studies, the quickstart and the regression baseline are package data, so a wheel
install runs them as a clone does: ``rths examples`` lists them, ``rths run example:paper/vrths``
runs one (results go to ``--out``, by default ``results/`` in the current folder, never into the
package), ``rths examples copy NAME`` copies one to edit. NAME is the file's path below
``rths/examples/`` without ``.yaml`` (``quickstart``, ``paper/vrths``). The examples name their
records by ``{builtin: NAME}`` and earlier results by ``{from: "study:NAME"}``, so they hold no
path that depends on where they lie.

Kept import-light (no yaml, numpy or pydantic at import): ``rths.cli`` imports it.
"""

from importlib import resources
from pathlib import Path

from .errors import ConfigError

EXAMPLE_PREFIX = "example:"
"""A config argument ``example:NAME`` names a bundled example instead of a file."""
EXAMPLES_PACKAGE_DIR = "examples"
SCHEMA_FILE = "schema.json"
"""The config's JSON Schema, shipped beside the examples (``rths schema`` prints it)."""
SUFFIX = ".yaml"


def examples_dir() -> Path:
    """The folder of the bundled examples (inside the installed package)."""
    node = resources.files("rths") / EXAMPLES_PACKAGE_DIR
    path = Path(str(node))
    if not path.is_dir():  # a zipped install: no folder to read the configs from
        raise ConfigError([(EXAMPLE_PREFIX, f"the bundled examples are not a folder on disk ({node}); "
                                            f"install rths unzipped (pip install rths)")])
    return path


def example_names() -> list:
    """Every bundled example's name: top-level ones first, then by folder, each sorted."""
    root = examples_dir()
    names = [p.relative_to(root).with_suffix("").as_posix() for p in root.rglob(f"*{SUFFIX}") if p.is_file()]
    return sorted(names, key=lambda n: (n.count("/"), n))


def example_path(name: str) -> Path:
    """The file of the bundled example ``name`` (``paper/vrths``; ``example:`` before it and
    ``.yaml`` after it are allowed).

    Raises
    ------
    ConfigError
        No such example; the message lists the examples.
    """
    names = example_names()
    key = name.strip() if isinstance(name, str) else name
    if isinstance(key, str):
        key = key.removeprefix(EXAMPLE_PREFIX).removesuffix(SUFFIX)  # `copy example:NAME` and NAME.yaml too
    if key not in names:  # only a listed name becomes a path: nothing outside the folder is reachable
        raise ConfigError([(f"{EXAMPLE_PREFIX}{name}", f"no bundled example named {name!r}: expected one of "
                                                      f"{', '.join(names)} (`rths examples` lists them)")])
    return examples_dir() / f"{key}{SUFFIX}"


def is_example(arg) -> bool:
    return str(arg).startswith(EXAMPLE_PREFIX)


def resolve_config(arg) -> Path:
    """A config argument as a file: ``example:NAME`` -> the bundled file; anything else as given."""
    text = str(arg)
    if text.startswith(EXAMPLE_PREFIX):
        return example_path(text[len(EXAMPLE_PREFIX):])
    return Path(arg)


def schema_path() -> Path:
    """The shipped JSON Schema file (``rths/examples/schema.json``)."""
    return examples_dir() / SCHEMA_FILE


def example_summary(name: str) -> dict:
    """``{name, description, studies: [(study, kind)], records: [builtin names]}`` of an example."""
    import yaml

    text = example_path(name).read_text(encoding="utf-8")
    data = yaml.safe_load(text) or {}
    listed, shared = data.get("studies"), data.get("defaults")
    entries = listed if isinstance(listed, list) else [data]
    defaults = shared if isinstance(shared, dict) else {}
    studies = [(e.get("study"), e.get("kind", defaults.get("kind", "tracking")))
               for e in entries if isinstance(e, dict)]
    desc = data.get("description")
    if not desc and len(entries) == 1 and isinstance(entries[0], dict):
        desc = entries[0].get("description")
    return {"name": name, "description": desc or "", "studies": studies,
            "records": sorted(set(_builtin_names(data)))}


def _builtin_names(node):
    if isinstance(node, dict):
        if isinstance(node.get("builtin"), str):
            yield node["builtin"]
        for v in node.values():
            yield from _builtin_names(v)
    elif isinstance(node, list):
        for v in node:
            yield from _builtin_names(v)


# ----------------------------------------------------------------------------------------------
# stored baselines: the results of a bundled example, shipped for `rths check`

BASELINES_PACKAGE_DIR = "data/baselines"
"""``rths/data/baselines/NAME/``: the stored results of the bundled example NAME (one folder per
study), which ``rths check RESULTS --baseline example:NAME`` compares with."""


def baselines_dir() -> Path:
    """The folder of the shipped baselines (inside the installed package)."""
    return Path(str(resources.files("rths"))) / BASELINES_PACKAGE_DIR


def baseline_names() -> list:
    """The bundled examples that ship with their results as a baseline (``baseline``)."""
    root = baselines_dir()
    return sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []


def resolve_baseline(arg) -> Path:
    """A ``--baseline`` argument as a folder: ``example:NAME`` -> the stored results of example
    NAME shipped with rths (``rths/data/baselines/NAME/``); anything else as given.

    Raises
    ------
    ConfigError
        ``example:NAME`` with no shipped baseline; the message lists those there are.
    """
    text = str(arg)
    if not text.startswith(EXAMPLE_PREFIX):
        return Path(arg)
    name = text[len(EXAMPLE_PREFIX):].strip().removesuffix(SUFFIX)
    names = baseline_names()
    if name not in names:  # only a listed name becomes a path
        raise ConfigError([(f"--baseline {text}", f"no baseline ships with rths for {name!r}: expected "
                                                  + (", ".join(EXAMPLE_PREFIX + n for n in names) or "none")
                            + " (or a results folder)")])
    return baselines_dir() / name
