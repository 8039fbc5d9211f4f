"""Loops of several channels: the closed loop of :mod:`rths.blocks.compose` with a vector on every
wire (several actuators, several desired displacements), written from the same blocks.

Each role (plant, controller, every sensor, the substructure) is either

* one *vector block* (``vector = True``): its ports are arrays of the loop's channels (a MIMO
  plant, a coupled controller, a multi-DOF substructure); or
* one *scalar block per channel*: the blocks rths runs in one-channel loops, unchanged, each
  with its own parameters and state, fed channel i of every signal (a decentralised controller,
  independent actuators).

The tick is the one-channel loop's, step for step (:mod:`rths.blocks.compose`), on arrays of the
channels; a check stops the run when any channel trips it. A scalar block's arithmetic in
channel i is the arithmetic it does in a one-channel loop on the same inputs, so a loop of
independent channels gives, per channel, the numbers of the one-channel runs (tests/test_vector.py).

Runs of vector loops go one at a time (an ensemble runs them alone: the same numbers).
"""

from collections.abc import Sequence
from dataclasses import replace
from time import perf_counter
from typing import Any

import numpy as np

from ..status import LoopStatus
from .compose import (
    CULPRIT_CONTROLLER,
    CULPRIT_LOOP,
    CULPRIT_PLANT,
    CULPRIT_SENSOR0,
    CULPRIT_SUBSTRUCTURE,
    _code,
    measuring_sensors,
)
from .inline import inline_function
from .protocol import CHANNELS, FUNCTIONS, Block, Context, state_fields
from .run import BlockRunError, LoopResult, _setup, capacity_array
from .status import CAP_FORCE, CAP_STROKE, CAP_VALUE, CAP_VELOCITY
from .wiring import check_channels, check_wiring

Slot = type[Block] | tuple[type[Block], ...]


def _members(slot: Slot) -> tuple[type[Block], ...]:
    return slot if isinstance(slot, tuple) else (slot,)


class VectorComposition:
    """The blocks of a loop of ``channels`` channels: each role a vector block or a tuple of one
    scalar block per channel (see the module docstring); checked at construction
    (:func:`rths.blocks.wiring.check_wiring`)."""

    def __init__(self, channels: int, plant: Slot, controller: Slot, sensors: Sequence[Slot] = (),
                 substructure: Slot | None = None) -> None:
        if not isinstance(channels, int) or channels < 1:
            raise ValueError(f"channels: expected a whole number >= 1, found {channels!r}")
        self.channels = channels
        self.plant, self.controller = plant, controller
        self.sensors = tuple(sensors)
        self.substructure = substructure
        check_wiring([(label, _members(slot)) for label, _, slot in self.slots()], channels)

    def slots(self) -> list[tuple[str, str, Slot]]:
        """(role label, state prefix, slot) in the loop's order."""
        out: list[tuple[str, str, Slot]] = [("plant", "p", self.plant), ("controller", "c", self.controller)]
        out += [(f"sensor {i}", f"s{i}", s) for i, s in enumerate(self.sensors)]
        if self.substructure is not None:
            out.append(("substructure", "n", self.substructure))
        return out

    def members(self) -> list[tuple[str, str, type[Block], int | None]]:
        """(role label, prefix, block, channel or None for a vector block), every block of the loop
        in state order."""
        out: list[tuple[str, str, type[Block], int | None]] = []
        for label, prefix, slot in self.slots():
            if isinstance(slot, tuple):
                out += [(label, f"{prefix}{i}_", b, i) for i, b in enumerate(slot)]
            else:
                out.append((label, f"{prefix}_", slot, None))
        return out

    def roles(self) -> list[tuple[str, type[Block]]]:
        """(prefix, block) of every block in state order (as :meth:`Composition.roles`)."""
        return [(prefix, block) for _, prefix, block, _ in self.members()]

    def key(self) -> tuple[Any, ...]:
        return ("vector", self.channels, self.plant, self.controller, self.sensors, self.substructure)

    def vector_loop(self, aliases: dict[str, str]) -> list[str]:
        """The loop's source lines (what :func:`rths.blocks.compose.loop_source` writes for it)."""
        return vector_loop_source(self, aliases)

    def describe(self) -> str:
        def one(label: str, slot: Slot) -> str:
            if isinstance(slot, tuple):
                return f"{label} " + "/".join(b.name for b in slot) + " (one per channel)"
            return f"{label} {slot.name} (vector)"

        return f"{self.channels} channels: " + ", ".join(one(label, slot) for label, _, slot in self.slots())


SIGNALS = ("x_true", "f_true", "x_meas", "f_meas", "x_rec", "d_k", "dc", "act_force", "act_velocity")
"""The loop's signals: (channels,) arrays, allocated once before the first tick."""


def _defines(slot: Slot, fname: str) -> bool:
    return any(fname in b.functions() for b in _members(slot))


def vector_loop_source(comp: VectorComposition, aliases: dict[str, str]) -> list[str]:
    """The source lines of ``loop(N, d, dm, force, dc_out, xt, stroke_limit, error_limit, capacity,
    *states)`` for ``comp``: d, dm, force, dc_out and xt (N, channels)."""
    C = comp.channels
    members = comp.members()
    by_slot: dict[str, list[tuple[str, type[Block], int | None]]] = {}
    for label, prefix, block, ch in members:
        by_slot.setdefault(label, []).append((prefix, block, ch))

    def stop(code: Any, who: Any) -> list[str]:
        return [f"    status = {_code(code)}", f"    culprit = {who}", "    k_stop = k", "    break"]

    def call(label: str, fname: str, inputs: dict[str, str], outputs: tuple[str, ...] | None,
             after: list[str] | None = None) -> list[str]:
        """The function ``fname`` of the role ``label``: a vector block on the whole signals, or
        each channel's block on its channel (``sig[i]``); ``after``: lines run after each
        channel's call (a status check)."""
        lines: list[str] = []
        for prefix, block, ch in by_slot[label]:
            fn = block.functions().get(fname)
            if fn is None:
                continue
            names = FUNCTIONS[block.kind][fname][0]
            if ch is None:  # vector: the whole arrays in, outputs copied into the loop's arrays
                ins = {n: inputs[n] for n in names}
                ports = block.ports()[fname][1]
                outs = None if outputs is None else tuple(f"{prefix}o{j}" for j in range(len(outputs)))
                lines += inline_function(fn, prefix, ins, outs if outs is None or len(outs) > 1 else outs[0],
                                         aliases[block.__module__], state_fields(block), origins=True)
                for j, (sig, port) in enumerate(zip(outputs or (), ports)):
                    lines.append(f"{sig}[:] = {prefix}o{j}" if CHANNELS in port.shape else f"{sig} = {prefix}o{j}")
            else:
                ins = {n: (f"d_c{ch}" if n == "d" and inputs[n] == "d" else
                           inputs[n] if inputs[n] in ("k",) else f"{inputs[n]}[{ch}]") for n in names}
                outs_ch = None if outputs is None else tuple(o if o == "ns_status" else f"{o}[{ch}]"
                                                               for o in outputs)
                lines += inline_function(fn, prefix, ins, outs_ch if outs_ch is None or len(outs_ch) > 1
                                         else outs_ch[0], aliases[block.__module__], state_fields(block),
                                         origins=True)
            lines += after or []
        return lines

    def any_channel(cond: str, code: Any, who: Any, value: str | None = None) -> list[str]:
        """Stop when ``cond`` (of channel ``ch``) holds for a channel; ``value``: what the capacity
        slot records (of the first channel that crossed)."""
        lines = ["hit = -1", f"for ch in range({C}):", f"    if hit < 0 and {cond}:", "        hit = ch",
                 "if hit >= 0:"]
        if value is not None:
            lines.append(f"    capacity[{CAP_VALUE}] = {value.replace('[ch]', '[hit]')}")
        return lines + stop(code, who)

    sensors = [(i, slot) for i, slot in enumerate(comp.sensors)]
    tick: list[str] = []
    # 1-3: the plant's output, the measurement sensors, what is recorded, the processing sensors
    tick += call("plant", "output", {}, ("x_true", "f_true"))
    tick += ["x_meas[:] = x_true", "f_meas[:] = f_true"]
    recorded, processing = ([i for i, _ in group] for group in measuring_sensors(comp))  # the one-channel rule
    for i in recorded:
        tick += call(f"sensor {i}", "measure", {"k": "k", "x": "x_meas", "f": "f_meas"}, ("x_meas", "f_meas"))
    tick += ["dm[k, :] = x_meas", "force[k, :] = f_meas", "x_rec[:] = x_meas"]
    if recorded or processing:
        tick += ["xt[k, :] = x_true"]
    for i in processing:
        tick += call(f"sensor {i}", "measure", {"k": "k", "x": "x_meas", "f": "f_meas"}, ("x_meas", "f_meas"))
    tick += any_channel("not (np.isfinite(x_true[ch]) and np.isfinite(f_true[ch]))", LoopStatus.NONFINITE,
                        CULPRIT_PLANT)
    if comp.sensors:
        tick += any_channel("not (np.isfinite(x_meas[ch]) and np.isfinite(f_meas[ch]))", LoopStatus.NONFINITE,
                            CULPRIT_SENSOR0)
    tick += any_channel("abs(x_true[ch]) > stroke_limit", LoopStatus.STROKE_LIMIT, CULPRIT_PLANT)
    actuator = _defines(comp.plant, "actuator")
    if actuator:
        tick += call("plant", "actuator", {}, ("act_force", "act_velocity"))
        tick += any_channel(f"abs(act_force[ch]) >= capacity[{CAP_FORCE}]", LoopStatus.FORCE_CAPACITY,
                            CULPRIT_PLANT, "act_force[ch]")
    tick += any_channel(f"abs(x_true[ch]) >= capacity[{CAP_STROKE}]", LoopStatus.STROKE_CAPACITY, CULPRIT_PLANT,
                        "x_true[ch]")
    if actuator:
        tick += any_channel(f"abs(act_velocity[ch]) >= capacity[{CAP_VELOCITY}]", LoopStatus.VELOCITY_CAPACITY,
                            CULPRIT_PLANT, "act_velocity[ch]")
    # 4-5: the desired displacement, the sensors' A/D of it, the error limit
    converters = [i for i, slot in sensors if _defines(slot, "desired")]
    if comp.substructure is not None:
        check = [f"if ns_status != {_code(LoopStatus.OK)}:", *stop("ns_status", CULPRIT_SUBSTRUCTURE)]
        tick += call("substructure", "desired", {"k": "k"}, ("d_k", "ns_status"), after=check)
        if not converters:
            tick += ["d[k, :] = d_k"]
    elif converters:
        tick += ["d_k[:] = d[k, :]"]
    for i in converters:
        tick += call(f"sensor {i}", "desired", {"k": "k", "d": "d_k"}, ("d_k",))
        tick += any_channel("not np.isfinite(d_k[ch])", LoopStatus.NONFINITE, CULPRIT_SENSOR0 + i)
    if converters:
        tick += ["d[k, :] = d_k"]
    tick += any_channel("abs(d[k, ch] - x_rec[ch]) > error_limit", LoopStatus.ERROR_LIMIT, CULPRIT_LOOP)
    # 6-7: the command, the sensors' converters of it
    tick += call("controller", "step", {"k": "k", "d": "d", "dm": "x_meas", "f": "f_meas"}, ("dc",))
    tick += any_channel("not np.isfinite(dc[ch])", LoopStatus.NONFINITE, CULPRIT_CONTROLLER)
    for i, slot in sensors:
        if _defines(slot, "command"):
            tick += call(f"sensor {i}", "command", {"k": "k", "dc": "dc"}, ("dc",))
            tick += any_channel("not np.isfinite(dc[ch])", LoopStatus.NONFINITE, CULPRIT_SENSOR0 + i)
    tick += ["dc_out[k, :] = dc"]
    # 8-9: the plant and the substructure advance
    tick += call("plant", "step", {"k": "k", "dc": "dc"}, None)
    if comp.substructure is not None:
        tick += call("substructure", "step", {"k": "k", "f": "f_meas"}, None)
    states = ", ".join(f"{prefix}state" for prefix, _ in comp.roles())
    unpack = [f"{prefix}{f} = {prefix}state.{f}" for prefix, block in comp.roles() for f in state_fields(block)]
    views = [f"d_c{ch} = d[:, {ch}]" for ch in range(C)]  # a scalar block's history: its channel's column
    body = [*unpack, *views, *[f"{s} = np.zeros({C})" for s in SIGNALS], "ns_status = 0",
            f"status = {_code(LoopStatus.OK)}", "k_stop = N", "culprit = -1", "for k in range(N):",
            *["    " + line for line in tick], "return status, k_stop, culprit"]
    return ["@njit(cache=True)",
            f"def loop(N, d, dm, force, dc_out, xt, stroke_limit, error_limit, capacity, {states}):",
            *["    " + line for line in body]]


def _params_of(comp: VectorComposition, params: dict[str, Any]) -> list[tuple[str, type[Block], Any, int | None]]:
    """(role label, block, its parameters, channel) of every block in state order: a per-channel
    slot takes a list of one parameters per channel, or one for every channel."""
    given = {"plant": params["plant"], "controller": params["controller"]}
    for i, p in enumerate(params.get("sensors", ())):
        given[f"sensor {i}"] = p
    if comp.substructure is not None:
        given["substructure"] = params.get("substructure")
    out = []
    for label, _, block, ch in comp.members():
        p = given[label]
        if ch is not None and isinstance(p, (list, tuple)):
            if len(p) != comp.channels:
                raise BlockRunError(f"{label}: {len(p)} parameter sets for {comp.channels} channels; expected one "
                                    f"per channel, or one for all")
            p = p[ch]
        out.append((label if ch is None else f"{label} channel {ch}", block, p, ch))
    return out


def run_vector(comp: VectorComposition, params: dict[str, Any], ctx: Context, d: np.ndarray, stroke_limit: float,
               error_limit: float, capacity: Sequence[float | None] | None = None) -> LoopResult:
    """Run the loop of ``comp`` over ``len(d)`` ticks, as :func:`rths.blocks.run.run_composition`
    does a one-channel loop; ``d`` (N, channels), and every history of the result (N, channels).
    ``params``: as run_composition's, where a per-channel slot takes one parameters for all
    channels or a list of one per channel."""
    from .compose import composed_loop

    d = np.array(d, dtype=np.float64, order="C")  # the loop writes d_k into d where a block makes it
    C = comp.channels
    if d.ndim != 2 or d.shape[1] != C:
        raise ValueError(f"d: expected (N, {C}) desired displacements, one column per channel, found {d.shape}")
    ctx = replace(ctx, channels=C, n_ticks=d.shape[0])
    roles = _params_of(comp, params)
    for label, block, p, _ in roles:
        check_channels(label, block, p, C)
    states = [_setup(label, block, p, ctx) for label, block, p, _ in roles]
    N = d.shape[0]
    dm, force, dc, xt = (np.full((N, C), np.nan), np.full((N, C), np.nan), np.zeros((N, C)), np.full((N, C), np.nan))
    cap = capacity_array(capacity)
    loop = composed_loop(comp)  # type: ignore[arg-type]  # compiled as a Composition is (its vector_loop)
    t0 = perf_counter()
    try:
        status, k, culprit = loop(N, d, dm, force, dc, xt, float(stroke_limit), float(error_limit), cap, *states)
    except Exception as exc:
        raise BlockRunError(f"in the loop of {comp.describe()}: {type(exc).__name__}: {exc}") from exc
    measured = any(_defines(slot, "measure") for slot in comp.sensors)
    blocks = [(label.split(" channel ")[0], block) for label, block, _, _ in roles]
    return LoopResult(d, dc, dm, force, states, int(status), int(k), int(culprit), perf_counter() - t0, blocks,
                      capacity=cap, x_true=xt if measured else None)
