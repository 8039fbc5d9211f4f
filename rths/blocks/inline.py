"""Source inlining of a block's per-tick functions into the composed loop.

numba increments and decrements the reference count of every array handed to a function, at
every call, even a function inlined with ``inline="always"``: a controller step taking its
~17 arrays cost about as much as the controller's arithmetic (measured: the 60 s chirp
through ``proposed`` took 2.0-2.9x the hand-written loop). So a block's step is not called: its
body is written into the loop, as the hand-written kernel had it, with

* ``s.FIELD`` (the block's state, the first parameter) -> a local unpacked before the loop;
* the other parameters -> the loop's variables for them;
* the block's own locals -> prefixed names (no clash between blocks);
* the block module's globals (helpers, constants, ``np``) -> attributes of the module;
* the final ``return X`` -> an assignment of X to the loop's output variables.

Calls a block makes to its own helpers stay calls (a helper with a few arrays costs nothing
measurable). What a step may not do is listed in :func:`inline_function`'s errors.
"""

import ast
import builtins
import inspect
import textwrap

from ..errors import RthsError

BUILTIN_NAMES = frozenset(dir(builtins))


class BlockSourceError(RthsError, ValueError):
    """A block function that cannot be inlined; names the file, line and the rule."""

    def __init__(self, where, message):
        self.where = where
        super().__init__(f"{where}: {message}")


def _source(fn):
    try:
        lines, first = inspect.getsourcelines(fn)
        path = inspect.getsourcefile(fn) or "<unknown>"
    except (OSError, TypeError) as exc:
        raise BlockSourceError(getattr(fn, "__qualname__", repr(fn)), f"its source cannot be read ({exc})") from None
    tree = ast.parse(textwrap.dedent("".join(lines)))
    func = tree.body[0]
    if not isinstance(func, ast.FunctionDef):
        raise BlockSourceError(f"{path}:{first}", "expected a plain function (def)")
    return func, path, first


def _lane_at(array, lane, elts, axis=0):
    """``array[lane, *elts]``: one index expression (no view)."""
    m = ast.Name(id=lane, ctx=ast.Load())
    index = [m, *elts]
    return ast.Subscript(value=ast.Name(id=array, ctx=ast.Load()), slice=ast.Tuple(elts=index, ctx=ast.Load()),
                         ctx=ast.Load())


def _lane_whole(array, lane, axis=0):
    """The lane's whole array, ``array[lane]`` (a view; the ensemble loop counts no references,
    so a view costs nothing)."""
    return ast.Subscript(value=ast.Name(id=array, ctx=ast.Load()), slice=ast.Name(id=lane, ctx=ast.Load()),
                         ctx=ast.Load())


_AXIS = {"array": 0}


class _Renamer(ast.NodeTransformer):
    def __init__(self, state, fields, params, locals_, module_alias, prefix, where, lane=None, lane_fields=None):
        self.state, self.fields, self.params = state, fields, params
        self.locals, self.module, self.prefix, self.where = locals_, module_alias, prefix, where
        # lane mode: every field holds all lanes, lane first; s.f is lane `lane`'s value
        self.lane, self.lane_fields = lane, lane_fields or {}

    def _field(self, node):
        if not (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == self.state):
            return None
        if node.attr not in self.fields:
            raise BlockSourceError(self.where(node), f"the state has no field {node.attr!r} "
                                                     f"(has {', '.join(sorted(self.fields))})")
        if not isinstance(node.ctx, ast.Load):
            raise BlockSourceError(self.where(node), f"{self.state}.{node.attr} is read only: keep what a step "
                                                     "changes in the state's arrays")
        return node.attr

    def _lane_input(self, node):
        # an input that is a loop array of the lanes (the controller's d in an ensemble)
        if self.lane is None or not isinstance(node, ast.Name) or node.id not in self.params:
            return None
        target = self.params[node.id]
        return target[1] if isinstance(target, tuple) else None

    def visit_Subscript(self, node):
        arr = self._lane_input(node.value)
        name = None if arr is not None else self._field(node.value)
        axis = 0 if arr is not None else _AXIS.get(self.lane_fields.get(name)) if self.lane is not None else None
        if axis is None:
            return self.generic_visit(node)
        index = self.visit(node.slice)
        elts = index.elts if isinstance(index, ast.Tuple) else [index]
        out = _lane_at(arr if arr is not None else f"{self.prefix}{name}", self.lane, elts, axis)
        out.ctx = node.ctx
        return ast.copy_location(out, node)

    def visit_Attribute(self, node):
        name = self._field(node)
        if name is None:
            return self.generic_visit(node)
        if self.lane is None:
            return ast.copy_location(ast.Name(id=f"{self.prefix}{name}", ctx=ast.Load()), node)
        kind = self.lane_fields.get(name)
        if kind == "record":  # a NamedTuple of numbers, rebuilt per lane before the block's code
            return ast.copy_location(ast.Name(id=f"{self.prefix}{name}_lane", ctx=ast.Load()), node)
        if kind == "number":
            return ast.copy_location(ast.Subscript(value=ast.Name(id=f"{self.prefix}{name}", ctx=ast.Load()),
                                                   slice=ast.Name(id=self.lane, ctx=ast.Load()), ctx=ast.Load()), node)
        return ast.copy_location(_lane_whole(f"{self.prefix}{name}", self.lane, _AXIS[kind]), node)

    def visit_Name(self, node):
        name = node.id
        if name == self.state:
            raise BlockSourceError(self.where(node), f"use the state's fields ({self.state}.FIELD), not "
                                                     f"{self.state} itself")
        if name in self.params:
            if not isinstance(node.ctx, ast.Load):
                raise BlockSourceError(self.where(node), f"the input {name!r} is read only")
            target = self.params[name]
            if isinstance(target, tuple):  # ("lane", ARRAY): the lane's row of a loop array
                return ast.copy_location(_lane_whole(target[1], self.lane, 0), node)
            if not target.isidentifier():  # an expression: one channel of a vector signal (x_meas[0])
                return ast.copy_location(ast.parse(target, mode="eval").body, node)
            return ast.copy_location(ast.Name(id=target, ctx=node.ctx), node)
        if name in self.locals:
            return ast.copy_location(ast.Name(id=f"{self.prefix}_{name}", ctx=node.ctx), node)
        if name in BUILTIN_NAMES:
            return node
        return ast.copy_location(ast.Attribute(value=ast.Name(id=self.module, ctx=ast.Load()), attr=name,
                                               ctx=ast.Load()), node)


_FORBIDDEN = {
    ast.FunctionDef: "no nested functions", ast.AsyncFunctionDef: "no nested functions",
    ast.Lambda: "no lambdas", ast.ClassDef: "no classes", ast.Global: "no global statements",
    ast.Nonlocal: "no nonlocal statements", ast.Yield: "no yield", ast.YieldFrom: "no yield",
    ast.Await: "no await", ast.Try: "no try blocks (a step runs compiled, where exceptions end the run)",
    ast.With: "no with blocks", ast.Delete: "no del",
}


def _locals(func):
    names = set()
    for node in ast.walk(func):
        if isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            names.add(node.id)
    return names


def inline_function(fn, prefix: str, inputs: dict, outputs, module_alias: str, fields, lane=None, lane_fields=None,
                    origins: bool = False):
    """The statements of ``fn`` written for the composed loop.

    ``lane``: the name of the lane index in an ensemble loop, where every state field holds all
    lanes and ``lane_fields`` says what each field is: "number" (an (M,) array), "array" (the
    lane first) or "record" (a NamedTuple of numbers, rebuilt per lane as
    ``PREFIX + FIELD + "_lane"``). An input may be ``("lane", ARRAY)``: a loop array of the
    lanes, the lane first.

    Parameters
    ----------
    fn : the block function; its first parameter is the state, the others its inputs.
    prefix : the block's prefix for its state fields and locals (e.g. ``"c_"``).
    inputs : {parameter name: loop variable, or an expression of the loop's variables (one
        channel of a vector signal: ``"x_meas[0]"``)}, for every parameter but the state.
    outputs : the loop variable(s) the final ``return`` assigns (a name, a tuple of names, or
        None for a function that returns nothing).
    module_alias : the name of the block's module in the generated source.
    fields : the state's field names.
    origins : end each line with :func:`origin_comment`: the function and the file and line of
        the block's source it came from (what :mod:`rths.blocks.check` maps a compile error in the
        generated module back to).

    Returns
    -------
    list of source lines (no indentation).
    """
    func, path, first = _source(fn)

    def where(node):
        return f"{path}:{first + getattr(node, 'lineno', 1) - 1}"

    args = [a.arg for a in func.args.args]
    if func.args.vararg or func.args.kwarg or func.args.kwonlyargs or func.args.defaults or func.args.posonlyargs:
        raise BlockSourceError(where(func), f"{func.name}: expected plain positional parameters ({', '.join(args)})")
    expected = 1 + len(inputs)
    if len(args) != expected:
        raise BlockSourceError(where(func), f"{func.name}: expected {expected} parameters (the state, then "
                                            f"{', '.join(inputs)}), found {len(args)} ({', '.join(args)})")
    state, params = args[0], dict(zip(args[1:], inputs.values()))
    for node in ast.walk(func):
        for kind, why in _FORBIDDEN.items():
            if isinstance(node, kind) and node is not func:
                raise BlockSourceError(where(node), f"{func.name}: {why}")
    body = list(func.body)
    doc = body[0] if body else None
    if isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant) and isinstance(doc.value.value, str):
        body = body[1:]  # the docstring
    final = body[-1] if body else None
    returns = [n for n in ast.walk(func) if isinstance(n, ast.Return)]
    if any(r is not final for r in returns):
        raise BlockSourceError(where(returns[0]), f"{func.name}: only one return, as its last statement")
    if outputs is not None and not isinstance(final, ast.Return):
        raise BlockSourceError(where(func), f"{func.name}: expected a final `return` of its output")
    if outputs is None and isinstance(final, ast.Return) and final.value is not None:
        raise BlockSourceError(where(final), f"{func.name}: returns nothing (it writes its state's arrays)")
    local_names = _locals(func) - set(args)
    renamer = _Renamer(state, set(fields), params, local_names, module_alias, prefix, where, lane, lane_fields)
    stmts = []  # (statement, the line of the block's source all its lines come from, or None: its nodes')
    for stmt in body:
        if isinstance(stmt, ast.Return):
            if stmt.value is None or outputs is None:
                continue
            target = outputs if isinstance(outputs, str) else ", ".join(outputs)
            stmts.append((ast.parse(f"{target} = {ast.unparse(renamer.visit(stmt.value))}").body[0],
                          first + stmt.lineno - 1))
            continue
        stmts.append((renamer.visit(stmt), None))
    out = []
    label = getattr(fn, "__qualname__", func.name)
    for st, line in stmts:
        text = ast.unparse(st).split("\n")
        if not origins:
            out += text
            continue
        lines = [line] * len(text) if line is not None else _line_origins(st, text, first)
        out += [t + origin_comment(label, path, n) for t, n in zip(text, lines)]
    return out or ["pass"]


ORIGIN_MARK = "  #@ "
"""How a generated line names the block source it came from: ``CODE  #@ Class.function FILE:LINE``."""


def origin_comment(label: str, path: str, line: int) -> str:
    return f"{ORIGIN_MARK}{label} {path}:{line}"


def parse_origin(line: str):
    """(label, file, line) that :func:`origin_comment` wrote at the end of a generated line, or None."""
    at = line.rfind(ORIGIN_MARK)
    if at < 0:
        return None
    label, _, where = line[at + len(ORIGIN_MARK):].strip().partition(" ")
    path, _, n = where.rpartition(":")
    return (label, path, int(n)) if path and n.isdigit() else None


def _line_origins(stmt, text, first):
    """The block source's line of each line of ``ast.unparse(stmt)`` (``text``): each line is the
    innermost statement that covers it (an ``else:`` is its ``if``'s line)."""
    own = first + getattr(stmt, "lineno", 1) - 1
    try:
        again = ast.parse("\n".join(text)).body[0]
    except SyntaxError:  # pragma: no cover - unparse's output parses
        return [own] * len(text)
    written = [n for n in ast.walk(again) if isinstance(n, ast.stmt)]
    source = [n for n in ast.walk(stmt) if isinstance(n, ast.stmt)]
    lines = [own] * len(text)
    if len(written) != len(source):
        return lines
    for w, s in zip(written, source):  # breadth first: an inner statement after the one around it
        n = first + s.lineno - 1 if getattr(s, "lineno", None) is not None else own
        for i in range(w.lineno - 1, min(w.end_lineno or w.lineno, len(text))):
            lines[i] = n
    return lines
