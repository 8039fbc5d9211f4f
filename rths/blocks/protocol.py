"""The block protocol: what a controller, plant, substructure or sensor gives the closed loop.

A block is a class with

* ``name``: how a config names it (``type: NAME`` for registered blocks);
* ``Params``: a pydantic model of its parameters (:class:`BlockParams`: unknown keys
  rejected, no NaN or inf), validated with the config's ``file:line: field: message`` errors;
* ``State``: a ``typing.NamedTuple`` of float64 arrays and numbers: everything its per-tick
  functions read or write (constants, state, work arrays and the histories it keeps);
* ``setup(params, ctx) -> State``: Python, run once per run (allocates, draws random
  numbers, discretises); ``ctx`` is a :class:`Context`;
* its per-tick functions (plain Python, written as numba nopython code), by kind:

  ========================  ====================================  =========================
  kind                      function(state, inputs...)            returns
  ========================  ====================================  =========================
  ``controller``            ``step(s, k, d, dm, f)``              the command d^c_k [m]
  ``plant``                 ``output(s)``                         (x, f): the true piston
                                                                  position [m] and force [N]
                                                                  at t_k
                            ``step(s, k, dc)``                    nothing: advances its
                                                                  state over [t_k, t_k+1)
                                                                  with d^c_k held
                            ``actuator(s)``                       (force, velocity): the
                                                                  actuator's force [N] and
                                                                  the piston's velocity
                                                                  [m/s] at t_k (optional:
                                                                  what plant.capacity checks)
  ``substructure``          ``desired(s, k)``                     (d_k, status): the desired
                                                                  displacement, 0 or a
                                                                  rths.status.LoopStatus
                            ``step(s, k, f)``                     nothing: advances with the
                                                                  measured force f_k
  ``sensor``                ``measure(s, k, x, f)``               (x, f) as the controller
                                                                  sees them (optional)
                            ``desired(s, k, d)``                  d_k as the controller sees
                                                                  it (optional: an A/D)
                            ``command(s, k, dc)``                 the command the plant gets
                                                                  (optional)
  ========================  ====================================  =========================

  ``k`` is the tick, ``d`` the desired displacement history (N,) (read up to ``d[k]``), ``dm``
  and ``f`` the measured displacement [m] and force [N] at t_k.

  Each input and output is a :class:`Port` (name, unit, shape) of the kind's table
  :data:`PORTS`, the one place the loop's signals are declared; :data:`FUNCTIONS` is the same
  table by name. The composer wires the ports by signal (:mod:`rths.blocks.wiring`) and checks
  units and shapes before anything compiles.
* ``vector``: False (the default) for a block of one channel, whose ports are numbers; True for
  a block whose ports are arrays over a vector loop's channels (``ctx.channels`` of them: a MIMO
  plant, a coupled controller), ``d`` then (N, channels); see :mod:`rths.blocks.vector`. In a
  vector loop a scalar block runs once per channel, unchanged. ``channels(params)``: the count a
  vector block's parameters fix (checked against the loop's). ``port_units``: a port whose unit
  is not the kind's (the wiring refuses a signal whose units differ along its wire).
* ``histories``: ``{column: field}``, state arrays of N rows saved as time histories.
* optional, for ensembles: a plant's ``step_lanes(s, k, dc, alive)`` advances every lane of a
  chunk at once, its state stacked lane first (field value ``v`` of lane m at ``v[m]``). A
  controller's ``step_lanes(s, k, d, dm, f, alive, dc)`` steps a block of
  :data:`rths.blocks.kernels.LANE_BLOCK` lanes at once, its state stacked lane-innermost
  (``v[..., m]``: numbers (B,), arrays (*shape, B); lanes past the chunk's runs repeat lane 0 and
  are never alive); ``d`` is (N, B) tick-major, ``dm`` and ``f`` (B,), ``alive`` (B,) bool; it
  writes each lane's command into ``dc`` (B,), and stores nothing for a lane that is not alive
  (work arrays aside). Either must give each lane the bits of its ``step``. Such a controller
  may also define ``lanes_variant(s) -> (module name, path) | None``: a module generated for
  the sizes of the stacked state ``s``, with ``start``, ``step`` and ``finish``, which the lane
  loop calls before its first tick, at each tick instead of ``step_lanes``, and after its last.
  ``step`` takes the six inputs of ``step_lanes`` first (named as it likes); then each function
  takes the state fields it names, and ``FIELD_flat`` for a 1-D view of an array field
  (:func:`rths.blocks.compose.variant_arguments`; ``aem_ac`` and ``proposed``:
  :func:`rths.blocks.kernels.aem_lanes.step_source`).

The per-tick functions are not called: :mod:`rths.blocks.compose` writes their bodies into
one loop per composition of blocks (see :mod:`rths.blocks.inline` for why and for the rules a
function must follow), which numba compiles once and caches.
"""

import functools
import inspect
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar, cast

import numpy as np
from pydantic import BaseModel

from ..model_base import DEFAULT_SUBSTEPS, STRICT_MODEL

KINDS = ("controller", "plant", "substructure", "sensor")

CHANNELS = "channels"
"""The size name of a vector port: the loop's channels (its actuators), from the configuration."""
TICKS = "ticks"
"""The size name of a history's rows: the run's N."""


@dataclass(frozen=True)
class Port:
    """A signal a per-tick function takes or gives: its name, its unit and its shape. A shape is a
    tuple of sizes, each a number or a size name (:data:`CHANNELS`, :data:`TICKS`); ``()`` is a
    number. A kind's table (:data:`PORTS`) writes every signal that the loop's channels can make a
    vector with :data:`CHANNELS`: a block that is not :attr:`Block.vector` takes and gives one
    channel (the size dropped), a vector block all of them."""

    name: str
    unit: str
    shape: tuple[str | int, ...] = ()

    def for_block(self, vector: bool) -> "Port":
        """The port as a block sees it: a scalar block's drops the :data:`CHANNELS` size."""
        if vector:
            return self
        return Port(self.name, self.unit, tuple(n for n in self.shape if n != CHANNELS))

    def resolved(self, sizes: dict[str, int]) -> tuple[int, ...]:
        """The shape with its size names replaced by ``sizes`` (e.g. {"channels": 2, "ticks": N})."""
        return tuple(n if isinstance(n, int) else sizes[n] for n in self.shape)


_TICK = Port("k", "tick")
_HISTORY = Port("d", "m", (TICKS, CHANNELS))  # the desired displacement, read up to d[k]
_X, _F = Port("x", "m", (CHANNELS,)), Port("f", "N", (CHANNELS,))
_DC = Port("dc", "m", (CHANNELS,))

# per kind: function name -> (its input ports after the state, its output ports; None: nothing,
# a tuple: several), and whether a block of the kind must define it. Port names are the signals'
# names in the loop's wiring (rths.blocks.wiring).
PortSpec = tuple[tuple[Port, ...], Port | tuple[Port, ...] | None, bool]
PORTS: dict[str, dict[str, PortSpec]] = {
    "controller": {"step": ((_TICK, _HISTORY, Port("dm", "m", (CHANNELS,)), _F), _DC, True)},
    "plant": {"output": ((), (_X, _F), True), "step": ((_TICK, _DC), None, True),
              "actuator": ((), (Port("force", "N", (CHANNELS,)), Port("velocity", "m/s", (CHANNELS,))), False)},
    "substructure": {"desired": ((_TICK,), (Port("d", "m", (CHANNELS,)), Port("status", "code")), True),
                     "step": ((_TICK, _F), None, True)},
    "sensor": {"measure": ((_TICK, _X, _F), (_X, _F), False),
               "desired": ((_TICK, Port("d", "m", (CHANNELS,))), Port("d", "m", (CHANNELS,)), False),
               "command": ((_TICK, _DC), _DC, False)},
}


def _names(ports: Port | tuple[Port, ...] | None) -> str | tuple[str, ...] | None:
    if ports is None or isinstance(ports, Port):
        return None if ports is None else ports.name
    return tuple(p.name for p in ports)


# the same table by name: function name -> (input names, output name(s), required)
FunctionSpec = tuple[tuple[str, ...], str | tuple[str, ...] | None, bool]
FUNCTIONS: dict[str, dict[str, FunctionSpec]] = {
    kind: {fname: (tuple(p.name for p in ins), _names(outs), required)
           for fname, (ins, outs, required) in table.items()}
    for kind, table in PORTS.items()
}


class BlockParams(BaseModel):
    """Base of a block's parameters: unknown keys rejected, no NaN or inf, immutable."""

    model_config = STRICT_MODEL


@dataclass
class Context:
    """What a block's set-up knows of its run."""

    fs: float  # controller rate [Hz]
    n_ticks: int  # N
    substeps: int = DEFAULT_SUBSTEPS  # the study's plant sub-steps per tick
    seed: int | None = None  # the run's random seed (sensor noise), when it has one
    extra: dict[str, Any] = field(default_factory=dict)  # kind-specific inputs (a substructure's ground motion ...)
    channels: int = 1  # the loop's channels (actuators): a vector block's port length
    lanes: bool = False  # set up for an ensemble: zeros() may return placeholders (below)

    def zeros(self, shape: int | tuple[int, ...]) -> np.ndarray:
        """A float64 array of zeros for a history the step fills, which the set-up itself does not
        write: ``np.zeros(shape)``, or, when the run is set up for an ensemble, a read-only
        placeholder of that shape that the ensemble allocates once for all its lanes (an
        allocation per run and history cost about a tenth of an ensemble's time)."""
        if self.lanes:
            return zeros_placeholder(shape)
        return np.zeros(shape)

    def history(self, shape: int | tuple[int, ...]) -> np.ndarray:
        """A float64 array for a history that the step writes at index k on tick k before it
        reads index k, and of which it never reads an index it has not written (the commands,
        the feedforward, an estimate's history): ``np.zeros(shape)`` for one run; in an
        ensemble, a placeholder for memory that the ensemble does not zero again (it reuses its
        chunks' memory: zeroing 2 MB a run again cost a tenth of an ensemble's time). What a
        step reads before writing, or reads as zeros it never wrote, takes :meth:`zeros`: the
        ensemble tests give these placeholders memory full of NaN, and any such read shows."""
        if self.lanes:
            return _placeholder(False, shape if isinstance(shape, tuple) else (shape,))
        return np.zeros(shape)


_ZERO = np.zeros((), dtype=np.float64)
_ZERO.flags.writeable = False
_UNSET = np.zeros((), dtype=np.float64)  # Context.history's placeholders: views of this one
_UNSET.flags.writeable = False


@functools.lru_cache(maxsize=256)
def _placeholder(zeros: bool, shape: tuple[int, ...]) -> np.ndarray:
    # one per shape: read-only, so the runs of an ensemble can share it (np.broadcast_to
    # costs microseconds, and a chunk's set-ups ask for thousands)
    return np.broadcast_to(_ZERO if zeros else _UNSET, shape)


def zeros_placeholder(shape: int | tuple[int, ...]) -> np.ndarray:
    """A read-only array of zeros of ``shape`` that takes no memory (every stride 0), a view of
    one private zero: :func:`is_placeholder` tells it from any array a block makes itself."""
    return _placeholder(True, shape if isinstance(shape, tuple) else (shape,))


def _placeholder_base(value: object) -> np.ndarray | None:
    if not isinstance(value, np.ndarray) or value.flags.writeable:
        return None
    base = value
    while base.base is not None and isinstance(base.base, np.ndarray):
        base = base.base
    return base if base is _ZERO or base is _UNSET else None


def is_placeholder(value: object) -> bool:
    """Whether ``value`` is a placeholder of :meth:`Context.zeros` or :meth:`Context.history`."""
    return _placeholder_base(value) is not None


def needs_zeros(value: object) -> bool:
    """Whether the memory for a placeholder must be zeros (:meth:`Context.zeros`) rather than
    anything (:meth:`Context.history`)."""
    return _placeholder_base(value) is _ZERO


class Block:
    """Base class of every block; see the module docstring."""

    kind: ClassVar[str] = ""
    name: ClassVar[str] = ""
    Params: ClassVar[type[BaseModel]] = BlockParams
    State: ClassVar[type[tuple[Any, ...]] | None] = None  # a typing.NamedTuple; every block defines it
    histories: ClassVar[dict[str, str]] = {}
    # a vector block takes and gives every channel of a loop at once (its ports have the
    # CHANNELS size: arrays); otherwise one channel (numbers), one copy per channel in a vector loop
    vector: ClassVar[bool] = False
    # {port name: unit} where the block's signal is not in the kind's unit (checked at wiring)
    port_units: ClassVar[dict[str, str]] = {}

    @staticmethod
    def setup(params: Any, ctx: Context, /) -> Any:  # pragma: no cover - every block defines it
        raise NotImplementedError

    @staticmethod
    def channels(params: Any, /) -> int | None:
        """A vector block's channel count as its parameters fix it (a 2x2 plant: 2), or None when
        it takes the loop's (``Context.channels``); the composer checks it against the loop's."""
        return None

    @classmethod
    def ports(cls) -> dict[str, tuple[tuple[Port, ...], tuple[Port, ...]]]:
        """{function: (input ports, output ports)} of the functions this block defines, in the
        shapes and units it takes them (:meth:`Port.for_block`, :attr:`port_units`)."""
        def own(p: Port) -> Port:
            p = p.for_block(cls.vector)
            unit = cls.port_units.get(p.name)
            return p if unit is None else Port(p.name, unit, p.shape)

        out = {}
        for fname in cls.functions():
            ins, outs, _ = PORTS[cls.kind][fname]
            outs_t = () if outs is None else (outs,) if isinstance(outs, Port) else outs
            out[fname] = (tuple(own(p) for p in ins), tuple(own(p) for p in outs_t))
        return out

    @classmethod
    def functions(cls) -> dict[str, Callable[..., Any]]:
        """{function name: the Python function} of this block's kind that it defines."""
        out = {}
        for fname, (_, _, required) in FUNCTIONS[cls.kind].items():
            fn = getattr(cls, fname, None)  # a staticmethod, read from the class: the function
            if fn is None:
                if required:
                    raise TypeError(f"block {cls.__name__}: a {cls.kind} defines {fname}()")
                continue
            out[fname] = fn
        return out


class ControllerBlock(Block):
    kind = "controller"


class PlantBlock(Block):
    kind = "plant"


class SubstructureBlock(Block):
    kind = "substructure"


SENSOR_ROLES = ("measurement", "processing")


class SensorBlock(Block):
    """A sensor's ``measure`` is either part of what the lab records (``role = "measurement"``:
    noise, an A/D: the reading the criteria are computed on, the ``dm_m`` history) or signal
    processing that feeds the controller and the substructure only (``role = "processing"``: a
    filter, an observer). A sensor that defines ``measure`` says which; the measurements come first
    in ``sensors:``, then the processing (rths.blocks.compose checks both)."""

    kind = "sensor"
    role: ClassVar[str | None] = None


def block_location(block: type[Block]) -> str:
    """``file:line`` of a block's class (its name where the source cannot be found)."""
    try:
        return f"{inspect.getsourcefile(block)}:{inspect.getsourcelines(block)[1]}"
    except (OSError, TypeError):
        return block.__qualname__


def sensor_role(block: type[Block]) -> str | None:
    """``block``'s role (:data:`SENSOR_ROLES`) if it defines ``measure``, else None; a sensor that
    measures and declares no role is an error that says what to add."""
    if "measure" not in block.functions():
        return None
    role: str | None = getattr(block, "role", None)
    if role not in SENSOR_ROLES:
        raise TypeError(f"sensor block {block.name or block.__name__!r} ({block_location(block)}): its measure() "
                        f"changes the measured displacement or force; declare what it is with the class attribute "
                        f"role = \"measurement\" (what the lab records: noise, an A/D; the criteria are computed "
                        f"on it) or role = \"processing\" (a filter or an observer that feeds the controller and the "
                        f"substructure only), found {role!r}")
    return role


def state_fields(block: type[Block]) -> tuple[str, ...]:
    fields = getattr(block.State, "_fields", None)
    if fields is None:
        raise TypeError(f"block {block.__name__}: State must be a typing.NamedTuple")
    return tuple(fields)


_F64, _I64 = np.dtype(np.float64), np.dtype(np.int64)  # check_state's fast test: numpy's own instances


_State = TypeVar("_State")


def check_state(block: type[Block], state: _State) -> _State:
    """The state a set-up returned: the block's NamedTuple of float64/int64 arrays, numbers and
    NamedTuples of numbers."""
    state_signature(block, state)
    return state


_INT_SIG, _FLOAT_SIG = ("n", "i"), ("n", "f")


def state_signature(block: type[Block], state: Any) -> tuple[tuple[Any, ...], ...]:
    """:func:`check_state`'s test, and what runs must share for an ensemble to stack their states
    into one lane call: each field's dtype and shape, record type and length, or number kind (one
    pass: an ensemble asks for every run of every chunk)."""
    if not isinstance(state, cast("type[Any]", block.State)):  # a block that runs has its State
        raise TypeError(f"block {block.name or block.__name__}: setup returned {type(state).__name__}, "
                        f"expected its State")
    sig: list[tuple[Any, ...]] = []
    for name, value in zip(state._fields, state):
        kind = type(value)
        if kind is float:
            sig.append(_FLOAT_SIG)
        elif kind is int:
            sig.append(_INT_SIG)
        elif isinstance(value, np.ndarray):
            dtype, flags = value.dtype, value.flags
            # a placeholder (read-only: Context.zeros in an ensemble's set-up) is not tested
            if flags.writeable or not is_placeholder(value):
                if (dtype is not _F64 and dtype is not _I64 and dtype not in (np.float64, np.int64)) \
                        or not flags.c_contiguous:
                    raise TypeError(f"block {block.name}: state field {name!r}: expected a C-contiguous float64 or "
                                    f"int64 array, found {value.dtype}")
            sig.append(("a", dtype, value.shape))
        elif isinstance(value, tuple) and hasattr(value, "_fields"):
            if not all(type(v) is float for v in value) and not all(  # floats: the usual record, told fast
                    isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) for v in value):
                raise TypeError(f"block {block.name}: state field {name!r}: a NamedTuple of numbers only")
            sig.append(("r", kind.__qualname__, len(value)))
        elif not isinstance(value, (int, float, np.integer, np.floating)) or isinstance(value, bool):
            raise TypeError(f"block {block.name}: state field {name!r}: expected an array, a number or a "
                            f"NamedTuple of numbers, found {type(value).__name__}")
        else:
            sig.append(_INT_SIG if isinstance(value, (int, np.integer)) else _FLOAT_SIG)
    return tuple(sig)
