"""The closed loop, written once as a template and specialised per composition of blocks.

Tick k (model-spec 0)::

    1. plant output      x, f  = the true piston position and force at t_k
    2. sensors           the measurements (what the lab records: d^m and the force histories), then
                         the processing: dm, fm = what the controller and the substructure see
    3. checks            non-finite values; |x| beyond the stroke limit; the actuator's capacity
                         (plant.capacity: |force|, |x|, |velocity| reaching a limit; the value
                         that crossed is written to the capacity array)
    4. substructure      d_k (vRTHS: from the numerical substructure; else the prescribed d_k),
                         then the sensors' ``desired`` (an A/D of d_k), written back into d
    5. check             |d_k - dm| beyond the error limit
    6. controller        d^c_k
    7. converters        the command the plant receives (sensor blocks' ``command``)
    8. plant step        over [t_k, t_k+1) with d^c_k held
    9. substructure step with the measured force f_k

For each composition, :func:`composed_loop` writes one Python module in the kernel cache
folder, with every block function inlined (:mod:`rths.blocks.inline`), and numba compiles it
with ``cache=True``: a second process loads the machine code instead of compiling. The
module's name is a hash of its source, which names each block's module and the digest of
its file, so a change to any block's source makes a new module rather than reusing a stale
compilation.
"""

import functools
import hashlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from ..status import LoopStatus
from .inline import inline_function
from .protocol import FUNCTIONS, state_fields
from .status import CAP_FORCE, CAP_STROKE, CAP_VALUE, CAP_VELOCITY

ROLES = ("plant", "controller", "substructure")
# the culprit codes the loop returns with a status: which block's output ended the run
CULPRIT_PLANT, CULPRIT_CONTROLLER, CULPRIT_SUBSTRUCTURE, CULPRIT_LOOP = 0, 1, 2, 3
CULPRIT_SENSOR0 = 10  # sensor i is 10 + i


def _code(code) -> str:
    """A status in the generated source: a :class:`LoopStatus` as its plain int (the source names
    no enum), a variable's name (``ns_status``) as it is."""
    return code if isinstance(code, str) else str(int(code))


_LOADED: dict[str, ModuleType] = {}  # source digest -> compiled loop
# (Composition.key(), variant) -> compiled loop (a block class's source is read once per process)
_BY_BLOCKS: dict[tuple[tuple[Any, ...], Any], ModuleType] = {}


def _module_ref(block):
    """(import line, alias) for the module that defines ``block``'s functions."""
    mod = sys.modules[block.__module__]
    path = getattr(mod, "__file__", None)
    if path is None:
        raise TypeError(f"block {block.__name__}: defined in {mod.__name__}, which has no file to compile from")
    return mod, Path(path).resolve()


def _file_digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


class Composition:
    """The blocks of one loop: a plant, a controller, sensors in order, an optional substructure."""

    def __init__(self, plant, controller, sensors=(), substructure=None):
        self.plant, self.controller = plant, controller
        self.sensors = tuple(sensors)
        self.substructure = substructure
        _check_wiring(self.key())

    def roles(self):
        out = [("p_", self.plant), ("c_", self.controller)]
        out += [(f"s{i}_", b) for i, b in enumerate(self.sensors)]
        if self.substructure is not None:
            out.append(("n_", self.substructure))
        return out

    def key(self):
        """The blocks, in their roles (a composition is compiled once per process and key)."""
        return (self.plant, self.controller, self.sensors, self.substructure)

    def describe(self):
        parts = [f"plant {self.plant.name}", f"controller {self.controller.name}"]
        parts += [f"sensor {b.name}" for b in self.sensors]
        if self.substructure is not None:
            parts.append(f"substructure {self.substructure.name}")
        return ", ".join(parts)


@functools.cache
def _check_wiring(key):
    """:func:`rths.blocks.wiring.check_wiring` of a one-channel loop, once per process and blocks."""
    from .wiring import check_wiring

    plant, controller, sensors, substructure = key
    roles = [("plant", (plant,)), ("controller", (controller,))]
    roles += [(f"sensor {i}", (b,)) for i, b in enumerate(sensors)]
    if substructure is not None:
        roles.append(("substructure", (substructure,)))
    check_wiring(roles, None)


def _body(prefix, block, fname, inputs, outputs, alias, lane=None):
    fn = block.functions().get(fname)
    if fn is None:
        return []
    names = FUNCTIONS[block.kind][fname][0]
    return inline_function(fn, prefix, dict(zip(names, inputs)), outputs, alias, state_fields(block), lane,
                           lane_kinds(block) if lane is not None else None, origins=True)


@functools.cache
def lane_kinds(block):
    """{field: "number" | "array" | "record"} from the State's annotations (lane mode stacks
    each field over the lanes, lane first); None when a field's kind cannot be told."""
    import typing

    import numpy as np

    try:
        hints = typing.get_type_hints(block.State)
    except Exception:  # noqa: BLE001 - a user's annotations that do not resolve: no lane mode
        return None
    kinds = {}
    for name in state_fields(block):
        t = hints.get(name)
        if t is np.ndarray:
            kinds[name] = "array"
        elif t in (float, int):
            kinds[name] = "number"
        elif isinstance(t, type) and issubclass(t, tuple) and hasattr(t, "_fields"):
            kinds[name] = "record"
        else:
            return None
    return kinds


def lanes_possible(comp) -> bool:
    """Whether every block's State can be stacked over lanes (see :func:`lane_kinds`); a vector loop's
    cannot (yet: its runs go one at a time)."""
    if getattr(comp, "vector_loop", None) is not None:
        return False
    return all(lane_kinds(b) is not None for _, b in comp.roles())


def _imports(comp):
    import typing

    imports, aliases, digests, records = [], {}, [], {}
    for _, block in comp.roles():
        mod, path = _module_ref(block)
        if mod.__name__ not in aliases:
            alias = f"_m{len(aliases)}"
            aliases[mod.__name__] = alias
            if mod.__name__.startswith("rths."):
                imports.append(f"import {mod.__name__} as {alias}")
            else:  # a user's file: imported by path, under the name rths gave it
                imports.append(f"{alias} = _load_block_module({str(path)!r}, {mod.__name__!r})")
            digests.append(f"# {mod.__name__}: {path.name} sha256 {_file_digest(path)}")
        kinds = lane_kinds(block) or {}
        hints = typing.get_type_hints(block.State) if kinds else {}
        for name, kind in kinds.items():
            if kind == "record":
                cls = hints[name]
                key = (cls.__module__, cls.__qualname__)
                if key not in records:
                    records[key] = f"_r{len(records)}"
                    imports.append(f"from {cls.__module__} import {cls.__qualname__} as {records[key]}")
    return imports, aliases, digests, records


def loop_source(comp: Composition, variant=None) -> str:
    """The Python source of the composed loops (a module defining ``loop`` and, where every
    block's state can be stacked, ``loop_lanes``); ``variant``: (module name, path) of the
    controller's step generated for a chunk's sizes (its ``lanes_variant``), which
    ``loop_lanes`` then calls instead of ``step_lanes``."""
    imports, aliases, digests, records = _imports(comp)
    if variant is not None:
        imports.append(f"_kc = _load_block_module({variant[1]!r}, {variant[0]!r})")
    lines = [
        '"""Generated by rths.blocks.compose for: ' + comp.describe() + '. Do not edit."""',
        *digests,
        "import numpy as np",
        "from rths.blocks.kernels import generated_njit as njit",
        "from rths.blocks.loader import load_block_module as _load_block_module",
        *imports,
        "",
        "",
    ]
    vector_loop = getattr(comp, "vector_loop", None)  # a rths.blocks.vector.VectorComposition: its own
    if vector_loop is not None:  # loop, run by run (no lane loop yet)
        return "\n".join([*lines, *vector_loop(aliases)]) + "\n"
    lines += _single_loop(comp, aliases)
    if lanes_possible(comp):
        lines += ["", "", *_lane_loop(comp, aliases, records, variant)]
    return "\n".join(lines) + "\n"


def _tick(comp, aliases, stop, lane=None, d_name="d"):
    """The tick's steps 1-7 (through the command): source lines, in three parts: up to the
    controller, the controller's step (its output in ``dc``), and from the command's check on."""
    tick = []

    def add(prefix, block, fname, inputs, outputs):
        tick.extend(_body(prefix, block, fname, inputs, outputs, aliases[block.__module__], lane))

    def at(a):  # the loop's arrays of an ensemble: (M, N), a lane's row each
        return f"{a}[{lane}, k]" if lane is not None else f"{a}[k]"

    def lim(a):  # the run's bound: one per lane in an ensemble
        return f"{a}[{lane}]" if lane is not None else a

    def cap(i):  # the run's capacity array (CAP_*): one row per lane in an ensemble
        return f"capacity[{lane}, {i}]" if lane is not None else f"capacity[{i}]"

    # 1-3: the plant's output as the sensors measure it; d^m and the force are recorded after the
    # measurement sensors (what the lab records: the criteria's input), before the processing ones
    add("p_", comp.plant, "output", [], ("x_true", "f_true"))
    tick += ["x_meas = x_true", "f_meas = f_true"]
    recorded, processing = measuring_sensors(comp)
    for i, b in recorded:
        add(f"s{i}_", b, "measure", ["k", "x_meas", "f_meas"], ("x_meas", "f_meas"))
    tick += [f"{at('dm')} = x_meas", f"{at('force')} = f_meas", "x_rec = x_meas"]
    if recorded or processing:  # the true piston position too (the true J1-J3 columns)
        tick += [f"{at('xt')} = x_true"]
    for i, b in processing:
        add(f"s{i}_", b, "measure", ["k", "x_meas", "f_meas"], ("x_meas", "f_meas"))
    tick += ["if not (np.isfinite(x_true) and np.isfinite(f_true)):", *stop(LoopStatus.NONFINITE, CULPRIT_PLANT)]
    if comp.sensors:
        tick += ["if not (np.isfinite(x_meas) and np.isfinite(f_meas)):", *stop(LoopStatus.NONFINITE, CULPRIT_SENSOR0)]
    tick += [f"if abs(x_true) > {lim('stroke_limit')}:", *stop(LoopStatus.STROKE_LIMIT, CULPRIT_PLANT)]
    # the actuator's capacity (limits that are off are inf; a limit reached is a result, not a divergence)
    if "actuator" in comp.plant.functions():
        add("p_", comp.plant, "actuator", [], ("act_force", "act_velocity"))
        tick += [f"if abs(act_force) >= {cap(CAP_FORCE)}:", f"    {cap(CAP_VALUE)} = act_force",
                 *stop(LoopStatus.FORCE_CAPACITY, CULPRIT_PLANT)]
    tick += [f"if abs(x_true) >= {cap(CAP_STROKE)}:", f"    {cap(CAP_VALUE)} = x_true",
             *stop(LoopStatus.STROKE_CAPACITY, CULPRIT_PLANT)]
    if "actuator" in comp.plant.functions():
        tick += [f"if abs(act_velocity) >= {cap(CAP_VELOCITY)}:", f"    {cap(CAP_VALUE)} = act_velocity",
                 *stop(LoopStatus.VELOCITY_CAPACITY, CULPRIT_PLANT)]
    # 4-5: the desired displacement (and the sensors' A/D of it, where a sensor has one)
    converters = [(i, b) for i, b in enumerate(comp.sensors) if "desired" in b.functions()]
    if comp.substructure is not None:
        add("n_", comp.substructure, "desired", ["k"], ("d_k", "ns_status"))
        tick += [f"if ns_status != {_code(LoopStatus.OK)}:", *stop("ns_status", CULPRIT_SUBSTRUCTURE)]
        if not converters:
            tick += [f"{at('d')} = d_k"]
    elif converters:
        tick += [f"d_k = {at('d')}"]
    for i, b in converters:
        add(f"s{i}_", b, "desired", ["k", "d_k"], "d_k")
        tick += ["if not np.isfinite(d_k):", *stop(LoopStatus.NONFINITE, CULPRIT_SENSOR0 + i)]
    if converters:
        tick += [f"{at('d')} = d_k"]
    tick += [f"if abs({at('d')} - x_rec) > {lim('error_limit')}:", *stop(LoopStatus.ERROR_LIMIT, CULPRIT_LOOP)]
    # 6-7: the command
    before, tick = tick, []
    add("c_", comp.controller, "step", ["k", d_name, "x_meas", "f_meas"], "dc")
    controller, tick = tick, []
    tick += ["if not np.isfinite(dc):", *stop(LoopStatus.NONFINITE, CULPRIT_CONTROLLER)]
    for i, b in enumerate(comp.sensors):
        if "command" in b.functions():
            add(f"s{i}_", b, "command", ["k", "dc"], "dc")
            tick += ["if not np.isfinite(dc):", *stop(LoopStatus.NONFINITE, CULPRIT_SENSOR0 + i)]
    tick += [f"{at('dc_out')} = dc"]
    return before, controller, tick


def measuring_sensors(comp):
    """([(i, sensor)] of the measurement sensors that define ``measure``, [(i, sensor)] of the
    processing ones), in the list's order; a measurement after a processing sensor is an error (the
    recorded reading would hold the processing). A sensor may be a tuple of one block per channel
    (rths.blocks.vector), whose blocks share one role."""
    from .protocol import sensor_role

    recorded, processing = [], []
    for i, b in enumerate(comp.sensors):
        members = b if isinstance(b, tuple) else (b,)
        roles = {sensor_role(m) for m in members} - {None}  # (None: a channel's block that does not measure)
        if len(roles) > 1:
            raise TypeError(f"sensors: sensor {i} mixes measurement and processing blocks across its channels; "
                            f"expected one role")
        role, name = (roles.pop() if roles else None), members[0].name
        if role == "measurement":
            if processing:
                j, first = processing[0]
                first_name = (first[0] if isinstance(first, tuple) else first).name
                raise TypeError(f"sensors: sensor {i} ({name!r}) is a measurement after sensor {j} ({first_name!r}), "
                                f"which is processing; expected the measurements first (what the lab records), then "
                                f"the processing that feeds the controller")
            recorded.append((i, b))
        elif role == "processing":
            processing.append((i, b))
    return recorded, processing


def measures(comp) -> bool:
    """Whether a sensor of ``comp`` changes the measured displacement (then the loop records the true
    piston position apart, in its ``xt`` history)."""
    return any("measure" in b.functions() for b in comp.sensors)


def _unpack(comp):
    return [f"{prefix}{f} = {prefix}state.{f}" for prefix, block in comp.roles() for f in state_fields(block)]


def _single_loop(comp, aliases):
    def stop(code, who):
        return [f"    status = {_code(code)}", f"    culprit = {who}", "    k_stop = k", "    break"]

    states = ", ".join(f"{prefix}state" for prefix, _ in comp.roles())
    tick = [line for part in _tick(comp, aliases, stop) for line in part]
    # 8-9: the plant and the substructure advance
    tick += _body("p_", comp.plant, "step", ["k", "dc"], None, aliases[comp.plant.__module__])
    if comp.substructure is not None:
        tick += _body("n_", comp.substructure, "step", ["k", "f_meas"], None, aliases[comp.substructure.__module__])
    body = [*_unpack(comp), f"status = {_code(LoopStatus.OK)}", "k_stop = N", "culprit = -1", "for k in range(N):"]
    body += ["    " + line for line in tick]
    body += ["return status, k_stop, culprit"]
    return ["@njit(cache=True)",
            f"def loop(N, d, dm, force, dc_out, xt, stroke_limit, error_limit, capacity, {states}):",
            *["    " + line for line in body]]


VARIANT_INPUTS = ("k", "d", "dm", "f", "alive", "dc")
"""The first parameters of a controller variant's ``step`` (its ``step_lanes``'s inputs)."""


def variant_arguments(variant, fields) -> dict:
    """{function: the loop's names for its arguments} for ``start``, ``step`` and ``finish`` of a
    controller's generated module (``lanes_variant``): each takes the state fields it names, and
    ``FIELD_flat`` for a 1-D view of an array field (made once, before the first tick: indexed
    with constant offsets, a flat array is what LLVM vectorises, and a reshape at every tick
    costs a call); ``step`` takes :data:`VARIANT_INPUTS` first (named as it likes: a field may
    be called ``dc`` too). Fewer arguments, a cheaper call:
    each array is several machine words (measured: 32 -> 13 arrays, 1.11 -> 1.00 ms a run)."""
    import ast

    name, path = variant
    tree = ast.parse(Path(path).read_text())
    defs = {node.name: [a.arg for a in node.args.args] for node in tree.body if isinstance(node, ast.FunctionDef)}
    out = {}
    for fname in ("start", "step", "finish"):
        if fname not in defs:
            raise TypeError(f"controller variant {name} ({path}): defines no {fname}()")
        params = defs[fname]
        lead = len(VARIANT_INPUTS) if fname == "step" else 0
        if len(params) < lead:
            raise TypeError(f"controller variant {name}: step() takes {', '.join(VARIANT_INPUTS)} first")
        names = []
        for param in params[lead:]:
            field = param[:-len("_flat")] if param.endswith("_flat") else param
            if field not in fields:
                raise TypeError(f"controller variant {name}: {fname}() parameter {param!r} names no state field "
                                f"(has {', '.join(fields)})")
            names.append(f"c_{param}")
        out[fname] = names
    return out


def writes_desired(comp) -> bool:
    """Whether the loop writes d: a substructure's d_k, or a sensor's A/D of d_k."""
    return comp.substructure is not None or any("desired" in b.functions() for b in comp.sensors)

def lanes_innermost(block) -> bool:
    """Whether an ensemble stacks ``block``'s state lane-innermost, :data:`LANE_BLOCK` lanes (a
    controller with ``step_lanes``, see :mod:`rths.blocks.protocol`); else lane first."""
    return block.kind == "controller" and getattr(block, "step_lanes", None) is not None


def _lane_loop(comp, aliases, records, variant=None):
    """Every lane (run) of a chunk advanced tick by tick, lane after lane: each lane's arithmetic
    is the single loop's, in the same order (results bit-identical); a lane that stops is
    masked out with its status, the others go on. A plant with ``step_lanes`` advances all
    lanes in one pass (the servo and benchmark plants: vectorised across lanes); so does a
    controller with ``step_lanes``, between the lanes' checks and their commands' (its inputs
    gathered lane-innermost: ``d_t`` (N, LANE_BLOCK) tick-major, ``dm_t`` and ``f_t``)."""
    import typing

    def stop(code, who):
        return [f"    status[m] = {_code(code)}", f"    culprit[m] = {who}", "    k_stop[m] = k",
                "    alive[m] = False", "    n_alive -= 1", "    continue"]

    def records_of(prefix, block):
        hints = typing.get_type_hints(block.State)
        out = []
        for name, kind in lane_kinds(block).items():
            if kind == "record":
                cls = hints[name]
                args = ", ".join(f"{prefix}{name}[m, {i}]" for i in range(len(cls._fields)))
                out.append(f"{prefix}{name}_lane = {records[(cls.__module__, cls.__qualname__)]}({args})")
        return out

    def per_lane(lines, every=()):  # ``every``: lines for the lanes not alive too, first
        return ["    for m in range(M):", *["        " + line for line in every], "        if not alive[m]:",
                "            continue", *["        " + line for line in lines]]

    states = ", ".join(f"{prefix}state" for prefix, _ in comp.roles())
    calls = variant_arguments(variant, state_fields(comp.controller)) if variant is not None else {}
    flat = sorted({a for names in calls.values() for a in names if a.endswith("_flat")})
    prologue = []
    for prefix, block in comp.roles():
        if not lanes_innermost(block):
            prologue += records_of(prefix, block)
    before, controller, after = _tick(comp, aliases, stop, lane="m", d_name=("lane", "d"))
    if lanes_innermost(comp.controller):
        sensors = [line for i, b in enumerate(comp.sensors) for line in records_of(f"s{i}_", b)]
        # d_t's row k for every lane (its memory is not zeroed: a lane that is not alive reads
        # its own d there), and again for the lanes alive where the sensors' A/D or the
        # substructure wrote d_k
        writes_d = writes_desired(comp)
        pass_a = per_lane(prologue + before + ["d_t[k, m] = d[m, k]"] * writes_d
                          + ["dm_t[m] = x_meas", "f_t[m] = f_meas", "f_lane[m] = f_meas"],
                          every=["d_t[k, m] = d[m, k]"])
        if variant is None:
            pass_a += ["    " + line for line in inline_function(
                comp.controller.step_lanes, "c_", {"k": "k", "d": "d_t", "dm": "dm_t", "f": "f_t", "alive": "alive",
                                                   "dc": "dc_lane"}, None, aliases[comp.controller.__module__],
                state_fields(comp.controller), origins=True)]
        else:
            pass_a += [f"    _kc.step(k, d_t, dm_t, f_t, alive, dc_lane, {', '.join(calls['step'])})"]
        pass_a += per_lane(sensors + ["dc = dc_lane[m]"] + after + ["dc_lane[m] = dc"])
    else:
        pass_a = per_lane(prologue + before + controller + after + ["dc_lane[m] = dc", "f_lane[m] = f_meas"])
    plant_lanes = getattr(comp.plant, "step_lanes", None)
    if plant_lanes is not None:
        pass_b = ["    " + line for line in inline_function(
            plant_lanes, "p_", {"k": "k", "dc": "dc_lane", "alive": "alive"}, None, aliases[comp.plant.__module__],
            state_fields(comp.plant), origins=True)]
    else:
        step = _body("p_", comp.plant, "step", ["k", "p_dc_m"], None, aliases[comp.plant.__module__], "m")
        pass_b = per_lane(records_of("p_", comp.plant) + ["p_dc_m = dc_lane[m]"] + step)
    pass_c = []
    if comp.substructure is not None:
        step = _body("n_", comp.substructure, "step", ["k", "n_f_m"], None, aliases[comp.substructure.__module__], "m")
        pass_c = per_lane(records_of("n_", comp.substructure) + ["n_f_m = f_lane[m]"] + step)
    body = [*_unpack(comp), *[f"{a} = {a[:-len('_flat')]}.reshape({a[:-len('_flat')]}.size)" for a in flat],
            "n_alive = 0", "for m in range(M):", f"    alive[m] = status[m] == {_code(LoopStatus.OK)}",
            "    if alive[m]:",
            "        n_alive += 1", *([f"_kc.start({', '.join(calls['start'])})"] if variant else []),
            "for k in range(N):", "    if n_alive == 0:", "        break", *pass_a, *pass_b, *pass_c,
            *([f"_kc.finish({', '.join(calls['finish'])})"] if variant else [])]
    # no reference counting in the ensemble loop (it allocates nothing): a lane's view of a
    # stacked array, or an array handed to a helper, costs nothing then
    return ["@njit(cache=True, _nrt=False)",
            ("def loop_lanes(N, M, d, dm, force, dc_out, xt, stroke_limit, error_limit, capacity, status, k_stop, "
             "culprit,"),
            "               alive,",
            "               dc_lane,",
            f"               f_lane, d_t, dm_t, f_t, {states}):",
            *["    " + line for line in body]]


def composed_loop(comp: Composition, lanes: bool = False, variant=None):
    """The compiled loop of ``comp``: ``loop(N, d, dm, force, dc_out, xt, stroke_limit, error_limit,
    capacity, *states) -> (status, k_stop, culprit)``; states in :meth:`Composition.roles` order;
    ``xt`` (N,): the true piston position, written only where a sensor measures (:func:`measures`;
    else any array of dm's type); ``capacity`` (4,): the force, stroke and velocity limits (inf: off)
    and a slot for the value that crossed one. With ``lanes``, the ensemble loop ``loop_lanes(N, M,
    d, dm, force, dc_out, xt, stroke_limit, error_limit, capacity, status, k_stop, culprit, *states)``
    (every array with the lane first; the
    status arrays written per lane; ``alive``, ``dc_lane``, ``f_lane``, ``dm_t``, ``f_t`` at least
    LANE_BLOCK long, ``d_t`` (N, LANE_BLOCK) where the controller has ``step_lanes``: its row k is
    written at tick k for the first M lanes, so only the columns after them must be zeros), or
    None when a block's state cannot be stacked; ``variant``: see :func:`loop_source`."""
    module = _composed_module(comp, variant)
    return getattr(module, "loop_lanes", None) if lanes else module.loop


def _composed_module(comp: Composition, variant=None):
    key = (comp.key(), variant)
    if key in _BY_BLOCKS:
        return _BY_BLOCKS[key]
    src = loop_source(comp, variant)
    digest = hashlib.sha256(src.encode()).hexdigest()[:20]
    if digest in _LOADED:
        _BY_BLOCKS[key] = _LOADED[digest]
        return _LOADED[digest]
    from .kernels import write_generated

    name = f"rths_loop_{digest}"
    path = write_generated(name, src)
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:  # (a .py file that write_generated wrote: never)
        raise ImportError(f"{path}: not an importable Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    _LOADED[digest] = _BY_BLOCKS[key] = module
    return module


def block_source_digest(block) -> str:
    """The digest of the file that defines ``block`` (part of a user block's run parameters)."""
    _, path = _module_ref(block)
    return _file_digest(path)


