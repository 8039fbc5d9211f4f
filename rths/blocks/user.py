"""A user's block in a config: ``{block: my_blocks.py:PhaseLeadPI, kp: 1.2}`` (a file relative
to the config) or ``{block: NAME}`` (an installed package's entry point, group ``rths.blocks``).

While loading a config, :func:`resolve_block` finds the class, checks it (kind, State,
functions that can be inlined) and validates its parameters with its own ``Params``; the run
then carries a :class:`UserBlockSpec`: the reference, the resolved file, the file's digest
(part of the run's parameters, so an edited block is recomputed) and the parameters.
"""

import hashlib
import inspect
from functools import lru_cache
from pathlib import Path

from ..user_block import USER_BLOCK_TYPE, UserBlockSpec
from .loader import ENTRY_POINT_GROUP, BlockRefError, load_block_module
from .protocol import KINDS, Block, sensor_role, state_fields


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _entry_point(name):
    import importlib.metadata as md

    for ep in md.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name == name:
            return ep
    return None


def find_block(ref: object, base_dir: Path):
    """(block class, file path) of a reference; raises BlockRefError saying what was expected."""
    if not isinstance(ref, str) or not ref.strip():
        raise BlockRefError(f"expected FILE.py:CLASS or an entry-point name, found {ref!r}")
    if ":" in ref and ref.split(":", 1)[0].endswith(".py"):
        file, cls_name = ref.rsplit(":", 1)
        path = Path(file).expanduser()
        path = (path if path.is_absolute() else Path(base_dir) / path).resolve()
        if not path.is_file():
            raise BlockRefError(f"{path}: block file not found (the path is relative to the config's folder)")
        try:
            module = load_block_module(path)
        except Exception as exc:  # noqa: BLE001 - a user's file: any error is reported as such
            line = getattr(exc, "lineno", None)
            where = f"{path}:{line}" if line else str(path)
            raise BlockRefError(f"{where}: importing the block file failed: {type(exc).__name__}: {exc}") from None
        cls = getattr(module, cls_name, None)
        if cls is None:
            have = sorted(n for n, v in vars(module).items() if isinstance(v, type) and issubclass(v, Block)
                          and v.__module__ == module.__name__)
            raise BlockRefError(f"{path}: no class {cls_name!r} (blocks in the file: {', '.join(have) or 'none'})")
        return cls, path
    ep = _entry_point(ref)
    if ep is None:
        raise BlockRefError(f"no block {ref!r}: expected FILE.py:CLASS (a file relative to the config) or the "
                            f"name of an installed entry point of group {ENTRY_POINT_GROUP!r}")
    try:
        cls = ep.load()
    except Exception as exc:  # noqa: BLE001 - a lab's entry point: any error is reported as such
        raise BlockRefError(f"entry point {ref!r} ({ep.value}) failed to load: {type(exc).__name__}: {exc}") from None
    source = inspect.getsourcefile(cls)
    if source is None:
        raise BlockRefError(f"entry point {ref!r} ({ep.value}): no Python source file for {cls!r}")
    return cls, Path(source).resolve()


def check_block(cls, kind: str):
    """A class usable as a ``kind`` block (its functions inlined once, and their returns and names
    checked, to report problems now: :func:`rths.blocks.check.check_function`)."""
    from .compose import _body

    if not (isinstance(cls, type) and issubclass(cls, Block)):
        raise BlockRefError(f"{getattr(cls, '__name__', cls)!r} is not a block (expected a subclass of "
                            f"rths.blocks.{kind.capitalize()}Block)")
    if cls.kind != kind:
        raise BlockRefError(f"{cls.__name__} is a {cls.kind or 'block of no kind'}, expected a {kind}")
    if cls.kind not in KINDS or not cls.name:
        raise BlockRefError(f"{cls.__name__}: a block needs a `name`")
    try:
        fields = state_fields(cls)
        fns = cls.functions()
        if kind == "sensor":
            sensor_role(cls)  # a sensor that measures says whether its reading is what the lab records
    except TypeError as exc:
        raise BlockRefError(str(exc)) from None
    from .check import check_function
    from .protocol import FUNCTIONS

    for fname in fns:
        inputs, outputs, _ = FUNCTIONS[kind][fname]
        _body("u_", cls, fname, [f"in_{i}" for i in inputs], outputs if outputs is None or isinstance(outputs, str)
              else tuple(f"out_{o}" for o in outputs), "_m")
        check_function(cls, fname)  # what it returns and the names it reads, from its source
    return fields


def resolve_block(spec: dict, kind: str, base_dir: Path):
    """A config's ``{block: REF, ...params}`` as a :class:`UserBlockSpec` (a dict); raises
    BlockRefError, or pydantic's ValidationError from the block's Params (locations relative to
    the spec)."""
    ref = spec.get("block")
    cls, path = find_block(ref, base_dir)
    check_block(cls, kind)
    params = {k: v for k, v in spec.items() if k not in ("block", "type")}
    validated = cls.Params.model_validate(params)
    return {"type": USER_BLOCK_TYPE, "block": ref, "path": str(path), "cls": cls.__name__, "sha256": _digest(path),
            "params": validated.model_dump(mode="json")}


@lru_cache(maxsize=64)
def _class_at(path: str, cls: str, sha256: str):
    module = load_block_module(Path(path))
    return getattr(module, cls)


def block_of(spec, kind: str):
    """(block class, validated parameters) of a resolved user block, or of a registered name."""
    if isinstance(spec, dict):
        spec = UserBlockSpec.model_validate(spec)
    if isinstance(spec, UserBlockSpec):
        cls = _class_at(spec.path, spec.cls, spec.sha256)
        return cls, cls.Params.model_validate(spec.params)
    raise TypeError(f"expected a user block spec, found {type(spec).__name__}")
