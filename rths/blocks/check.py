"""What rths checks of a user's block beyond the inlining rules (:mod:`rths.blocks.inline`), and
how an error in a generated module is told in the block's own file and line.

* When a config is loaded (:func:`check_function`, called by :func:`rths.blocks.user.check_block`):
  each per-tick function's source against :data:`rths.blocks.protocol.FUNCTIONS`, without numba:
  its final ``return`` gives as many values as the function has outputs wherever the source says
  how many (a tuple, a number, an arithmetic expression; not a name or a call), and every name it
  reads is one of its parameters, one of its locals, a builtin or a name of the block's module.
* With a run's states (:func:`check_composition`: ``rths validate``, once per composition of blocks
  of a study; and the loop of a run that does not compile): each per-tick function of a user's
  block compiled alone by numba (a *probe*, a generated module in the kernel cache, cached like
  the loops) on the types the loop gives it, and the type it returns checked against the
  protocol's (a number, or a tuple of numbers).
* :func:`explain_loop_error` rewrites an exception raised by the composed loop: numba's messages
  name lines of generated modules in the kernel cache, and each line that the inliner wrote ends
  with the block function and the file:line it came from (:func:`rths.blocks.inline.origin_comment`),
  so the message names the user's file, line and function instead.
"""

import ast
import hashlib
import importlib.util
import linecache
import re
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from .inline import BUILTIN_NAMES, BlockSourceError, _locals, _source, parse_origin
from .protocol import FUNCTIONS, state_fields

OUTPUT_WORDS = {
    ("controller", "step"): "the command d^c_k [m]",
    ("plant", "output"): "the true piston position x [m] and force f [N]",
    ("plant", "actuator"): "the actuator's force [N] and the piston's velocity [m/s]",
    ("substructure", "desired"): "the desired displacement d_k [m] and a status (0, or a rths.status.LoopStatus)",
    ("sensor", "measure"): "x [m] and f [N] as the controller sees them",
    ("sensor", "desired"): "d_k [m] as the controller sees it",
    ("sensor", "command"): "the command the plant receives [m]",
}
"""What each per-tick function returns, in words (the messages)."""


def is_user_block(block) -> bool:
    return not block.__module__.startswith("rths.")


def expected_outputs(kind: str, fname: str):
    """(how many values ``fname`` of a ``kind`` block returns, what they are in words); 0: none."""
    outputs = FUNCTIONS[kind][fname][1]
    if outputs is None:
        return 0, "nothing"
    n = 1 if isinstance(outputs, str) else len(outputs)
    words = OUTPUT_WORDS.get((kind, fname), ", ".join([outputs] if isinstance(outputs, str) else outputs))
    return n, ("one number: " if n == 1 else f"{n} numbers ({', '.join(outputs)}): ") + words


_NOT_NUMBERS = {ast.List: "a list", ast.ListComp: "a list", ast.Dict: "a dict", ast.DictComp: "a dict",
                ast.Set: "a set", ast.SetComp: "a set", ast.GeneratorExp: "a generator", ast.JoinedStr: "a string"}


def _arity(node):
    """How many values the expression ``node`` is, where its source says (else None); a string
    for what is not a number at all."""
    for kind, words in _NOT_NUMBERS.items():
        if isinstance(node, kind):
            return words
    if isinstance(node, ast.Tuple):
        return None if any(isinstance(e, ast.Starred) for e in node.elts) else len(node.elts)
    if isinstance(node, ast.Constant):
        if node.value is None:
            return 0
        return "a string" if isinstance(node.value, (str, bytes)) else 1
    if isinstance(node, (ast.UnaryOp, ast.Compare)):
        return 1
    if isinstance(node, ast.BinOp):  # arithmetic is one value (of arrays too: a probe tells the type)
        return None if any(isinstance(x, (ast.Tuple, ast.List)) for x in (node.left, node.right)) else 1
    if isinstance(node, ast.IfExp):
        a, b = _arity(node.body), _arity(node.orelse)
        return a if a == b else None
    return None


def _count(n) -> str:
    return "nothing" if n == 0 else "one value" if n == 1 else f"{n} values"


def _short(node, limit=60) -> str:
    text = ast.unparse(node)
    if isinstance(node, ast.Tuple) and text.startswith("(") and text.endswith(")"):
        text = text[1:-1]  # as a return statement writes it
    return text if len(text) <= limit else text[:limit - 3] + "..."


def check_function(block, fname: str):
    """Check ``block``'s per-tick function ``fname`` from its source (no numba): what its final
    ``return`` gives, where the source tells, and that every name it reads exists. Raises
    :class:`BlockSourceError` naming the file and line (of the return, of the name)."""
    fn = block.functions()[fname]
    func, path, first = _source(fn)
    label = getattr(fn, "__qualname__", fname)

    def where(node):
        return f"{path}:{first + node.lineno - 1}"

    body = [s for s in func.body if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant)
                                        and isinstance(s.value.value, str))]
    final = body[-1] if body else None
    n, words = expected_outputs(block.kind, fname)
    if n and isinstance(final, ast.Return):
        got = 0 if final.value is None else _arity(final.value)
        if isinstance(got, str):
            raise BlockSourceError(where(final), f"{label} returns {got} (`{_short(final.value)}`), expected {words}")
        if got is not None and got != n:
            shown = "" if final.value is None else f" (`{_short(final.value)}`)"
            raise BlockSourceError(where(final), f"{label} returns {_count(got)}{shown}, expected {words}")
    module = sys.modules.get(block.__module__)
    args = [a.arg for a in func.args.args]
    known = _locals(func) | set(args)
    for node in ast.walk(func):
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Load) and node.id not in known \
                and node.id not in BUILTIN_NAMES and (module is None or not hasattr(module, node.id)):
            inputs = ", ".join(args[1:]) or "none"
            raise BlockSourceError(where(node), f"{label} reads {node.id!r}, which is none of its inputs ({inputs}; "
                                                f"the state is {args[0] if args else 's'}), a local of it, a builtin "
                                                f"or a name of {Path(path).name}")


# --- probes: each user function compiled alone, on the types the loop gives it ---------------------------

_PROBED: dict[tuple[Any, ...], list[str]] = {}  # (composition key, argument types) -> the problems found
_PROBE_MODULES: dict[str, ModuleType] = {}  # source digest -> module


def _probe_source(comp):
    """The source of a module with one ``probe_PREFIX_FUNCTION`` per per-tick function of each
    user block of ``comp`` (its inputs, then the block's state), returning the function's output;
    and [(function name in the module, prefix, block, function name)]."""
    from .compose import _imports

    imports, aliases, digests, _ = _imports(comp)
    lines = ['"""Generated by rths.blocks.check for: ' + comp.describe() + ': each user block function alone. '
             'Do not edit."""', *digests, "import numpy as np",
             "from rths.blocks.kernels import generated_njit as njit",
             "from rths.blocks.loader import load_block_module as _load_block_module",
             *[i for i in imports if not i.startswith("from ")]]
    probes = []
    from .inline import inline_function

    for prefix, block in comp.roles():
        if not is_user_block(block):
            continue
        for fname, fn in block.functions().items():
            inputs, outputs, _ = FUNCTIONS[block.kind][fname]
            out = None if outputs is None else "out"  # one name: its type tells a tuple (and its size) or not
            name = f"probe_{prefix}{fname}"
            body = [f"{prefix}{f} = {prefix}state.{f}" for f in state_fields(block)]
            body += inline_function(fn, prefix, {i: i for i in inputs}, out, aliases[block.__module__],
                                    state_fields(block), origins=True)
            body.append(f"return {out}")
            lines += ["", "", "@njit(cache=True)", f"def {name}({', '.join([*inputs, prefix + 'state'])}):",
                      *["    " + line for line in body]]
            probes.append((name, prefix, block, fname))
    return "\n".join(lines) + "\n", probes


def _probe_module(src):
    digest = hashlib.sha256(src.encode()).hexdigest()[:20]
    if digest in _PROBE_MODULES:
        return _PROBE_MODULES[digest]
    from .kernels import write_generated

    name = f"rths_probe_{digest}"
    path = write_generated(name, src)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    _PROBE_MODULES[digest] = module
    return module


def _is_number(t) -> bool:
    from numba.core import types

    return isinstance(t, (types.Integer, types.Float, types.Boolean, types.IntEnumMember))  # a LoopStatus too


def _describe_type(t, top=True) -> str:
    """A numba type in words: ``a tuple of 2 (float64, float64)``, ``one number (int64)``."""
    from numba.core import types

    if isinstance(t, types.BaseTuple):
        items = ", ".join(_describe_type(e, False) for e in t)  # type: ignore[attr-defined]  # numba's tuple types iterate
        return f"a tuple of {len(t)} ({items})"
    if isinstance(t, types.Array):
        return f"an array ({t.dtype}, {t.ndim}-D)"
    if isinstance(t, types.NoneType):
        return "None"
    if isinstance(t, types.Literal):
        t = t.literal_type
    if _is_number(t) and top:
        return f"one number ({t})"
    return str(t)


def _return_line(fn):
    func, path, first = _source(fn)
    final = [n for n in ast.walk(func) if isinstance(n, ast.Return)]
    return path, first + (final[-1].lineno if final else func.lineno) - 1


def _returns_problem(block, fname, rtype):
    n, words = expected_outputs(block.kind, fname)
    if n == 0:
        return None
    from numba.core import types

    if n == 1 and _is_number(rtype):
        return None
    if n > 1 and isinstance(rtype, types.BaseTuple) and len(rtype) == n and all(_is_number(t) for t in rtype):
        return None
    fn = block.functions()[fname]
    path, line = _return_line(fn)
    return f"{path}:{line}: {fn.__qualname__} returns {_describe_type(rtype)}, expected {words}"


def _argument_types(block, fname, d):
    from numba import typeof
    from numba.core import types

    inputs = FUNCTIONS[block.kind][fname][0]
    out = []
    for name in inputs:
        if name == "d" and block.kind == "controller":
            out.append(typeof(d))  # the desired displacement history
        elif name == "d":
            out.append(types.float64)  # a sensor's desired(s, k, d): d_k
        else:
            out.append(types.int64 if name == "k" else types.float64)
    return out


def check_composition(comp, states, d) -> list:
    """The problems of the user blocks of ``comp`` with the set-up ``states`` (in
    :meth:`Composition.roles` order) and the desired displacement ``d`` of a run, each
    ``FILE:LINE: Class.function ...``: a function numba cannot compile, or one whose return type is
    not the protocol's. Empty where every block is fine, where there is no user block, or in a
    process that runs the kernels as plain Python (nothing to type). Each function is compiled
    once per process and argument types (and cached on disk, as the loops are)."""
    from .kernels import interpreted

    users = [(prefix, block, st) for (prefix, block), st in zip(comp.roles(), states) if is_user_block(block)]
    if not users or interpreted():
        return []
    from numba import typeof
    from numba.core.errors import NumbaError

    state_types = {prefix: typeof(st) for prefix, _, st in users}
    key = (comp.key(), tuple(state_types.items()), typeof(d))
    if key in _PROBED:
        return _PROBED[key]
    src, probes = _probe_source(comp)
    try:
        module = _probe_module(src)
    except Exception as exc:  # noqa: BLE001 - a block's module that cannot be imported
        return [f"{comp.describe()}: the blocks' probe module does not load: {type(exc).__name__}: {exc}"]
    problems = []
    for name, prefix, block, fname in probes:
        disp = getattr(module, name)
        sig = (*_argument_types(block, fname, d), state_types[prefix])
        try:
            disp.compile(sig)
        except NumbaError as exc:
            problems.append(numba_message(exc, fallback=block.functions()[fname]))
            continue
        except Exception as exc:  # noqa: BLE001 - numba re-raises some of a block's errors as they are
            problems.append(_with_origin(exc, fallback=block.functions()[fname]))
            continue
        rtype = disp.overloads[tuple(sig)].signature.return_type
        problem = _returns_problem(block, fname, rtype)
        if problem:
            problems.append(problem)
    _PROBED[key] = problems
    return problems


# --- mapping generated lines back to the blocks' files -----------------------------------------------------

_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_GENERATED = re.compile(r"rths_(?:loop|probe)_[0-9a-f]+\.py$")
_LOCATION = re.compile(r'File "(?P<f1>[^"\n]+)", line (?P<l1>\d+)|(?P<f2>[^\s"(]+\.py) \((?P<l2>\d+)\)')
_LOCAL = re.compile(r"\b(?:p|c|n|s\d+)__([A-Za-z_]\w*?)(?:\.\d+)?\b")  # a block's local, as the inliner renamed it
_SKIP = ("During:", "File ", "There are ", "- Of which", "Overload", "With argument", "raised from", "No match",
         "Rejected as", "<source elided>", "Enable logging", "[1] During", "This error may have been")


def generated_file(path_text):
    """The path of a generated module (a composed loop, a probe) named in a message, else None."""
    name = Path(path_text).name
    if not _GENERATED.search(name):
        return None
    from .kernels import CACHE_DIR

    for p in (Path(path_text), Path(CACHE_DIR) / "composed" / name):
        if p.is_file():
            return p
    return None


def origin(path_text, line: int | str):
    """(label, file, line) of the block source that line ``line`` of a generated module came from."""
    p = generated_file(path_text)
    if p is None:
        return None
    text = linecache.getline(str(p), int(line))
    if not text:
        linecache.checkcache(str(p))
        text = linecache.getline(str(p), int(line))
    return parse_origin(text.rstrip("\n")) if text else None


def _source_line(path, line):
    text = linecache.getline(path, line).strip()
    return f" (line {line}: {text})" if text else ""


def _summary(text: str) -> str:
    """numba's reason in one line: the lines before its locations and candidate lists."""
    lines = [ln.strip() for ln in text.splitlines()]
    while lines and (not lines[0] or lines[0].startswith("Failed in ")):
        lines = lines[1:]
    keep: list[str] = []
    for ln in lines:
        if ln.startswith(_SKIP):
            if keep:
                break
            continue
        if ln:
            keep.append(ln.lstrip("> ").strip())
    out = " ".join(keep)

    def mapped(m):
        f, n = (m.group("f1"), m.group("l1")) if m.group("f1") else (m.group("f2"), m.group("l2"))
        o = origin(f, n)
        return f"{o[1]}:{o[2]}" if o else (Path(f).name if generated_file(f) else m.group(0))

    out = _LOCATION.sub(mapped, out)
    out = _LOCAL.sub(r"\1", out)
    return out if len(out) <= 400 else out[:397] + "..."


def numba_message(exc, fallback=None) -> str:
    """``FILE:LINE: Class.function: numba cannot compile it: REASON (line N: SOURCE)`` of a numba
    error, at the first line of a generated module it names that came from a block; ``fallback``
    (a block function): where to point when it names none."""
    text = _ANSI.sub("", str(exc))
    found = inner = None
    for m in _LOCATION.finditer(text):
        f, n = (m.group("f1"), m.group("l1")) if m.group("f1") else (m.group("f2"), m.group("l2"))
        if generated_file(f) is None:
            if inner is None and Path(f).is_absolute() and not _library(f):
                inner = f"{f}:{n}"  # a helper of the block's module, which numba names itself
            continue
        found = origin(f, n)
        if found:
            break
    if found is None and fallback is not None:
        func, path, first = _source(fallback)
        found = (fallback.__qualname__, path, first)
    reason = _summary(text) or type(exc).__name__
    if inner is not None:
        reason += f" (at {inner})"
    if found is None:
        return f"numba cannot compile the loop: {reason}"
    label, path, line = found
    return f"{path}:{line}: {label}: numba cannot compile it: {reason}{_source_line(path, line)}"


def _library(path) -> bool:
    """Whether ``path`` is numba's, numpy's or rths's own source (not a place in a user's code)."""
    parts = Path(path).parts
    return "site-packages" in parts or "dist-packages" in parts or "numba" in parts \
        or Path(path).resolve().is_relative_to(Path(__file__).resolve().parents[1])


def _with_origin(exc, fallback=None) -> str:
    """``TYPE: MESSAGE``, with the block file and line of the innermost frame of a generated module
    in the exception's traceback (a block run as plain Python), or ``fallback``'s."""
    found = None
    tb = exc.__traceback__
    while tb is not None:
        o = origin(tb.tb_frame.f_code.co_filename, tb.tb_lineno) if generated_file(tb.tb_frame.f_code.co_filename) \
            else None
        found = o or found
        tb = tb.tb_next
    text = f"{type(exc).__name__}: {exc}"
    if found is None and fallback is not None:
        _, path, first = _source(fallback)
        found = (fallback.__qualname__, path, first)
    if found is None:
        return text
    label, path, line = found
    return f"{path}:{line}: {label}: {text}{_source_line(path, line)}"


# (composition key, argument types) -> the message of a loop that numba cannot compile
_FAILED: dict[tuple[tuple[Any, ...], tuple[Any, ...]], str] = {}


def _types(args):
    from numba import typeof

    return tuple(typeof(a) for a in args)


def known_failure(comp, args):
    """The message of the loop of ``comp`` that did not compile for these arguments' types in this
    process (its runs then fail at once rather than compile again, seconds each), else None."""
    if not any(k[0] == comp.key() for k in _FAILED):
        return None
    return _FAILED.get((comp.key(), _types(args)))


def explain_loop_error(comp, exc, args, states, d) -> str:
    """The message of an exception raised by the loop of ``comp`` called with ``args``: for a loop
    numba cannot compile, the user block functions' problems (:func:`check_composition`), else
    numba's own reason at the block's file and line; for an exception raised in a block run as
    plain Python, its message with the block's file and line; else ``TYPE: MESSAGE``."""
    numba = sys.modules.get("numba")
    if numba is not None:
        from numba.core.errors import NumbaError

        if isinstance(exc, NumbaError):
            try:
                problems = check_composition(comp, states, d)
            except Exception:  # noqa: BLE001 - the diagnosis must not hide the error it explains
                problems = []
            message = "; ".join(problems) if problems else numba_message(exc)
            try:
                _FAILED[(comp.key(), _types(args))] = message
            except Exception:  # noqa: BLE001 - arguments numba cannot type: nothing remembered
                pass
            return message
    return _with_origin(exc)
