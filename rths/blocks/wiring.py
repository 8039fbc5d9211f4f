"""The loop's wiring: which block's output port feeds which block's input port, and the check that
every wire joins ports of one unit and one shape (at set-up, before anything compiles).

The loop (:mod:`rths.blocks.compose`) carries four signals, each along a chain of ports::

    x   plant.output.x -> sensor.measure.x ... -> controller.step.dm
    f   plant.output.f -> sensor.measure.f ... -> controller.step.f, substructure.step.f
    d   substructure.desired.d -> sensor.desired.d ... -> controller.step.d (its history)
    dc  controller.step.dc -> sensor.command.dc ... -> plant.step.dc

A signal's unit is its first port's; every later port must have that unit. Its shape is the
loop's: a number in a loop of one channel (:class:`rths.blocks.compose.Composition`), a vector of
the loop's channels in a vector loop (:class:`rths.blocks.vector.VectorComposition`), where each
role is a vector block (ports of the channels' length) or one scalar block per channel.
"""

from collections.abc import Sequence

from ..errors import ConfigError
from .protocol import CHANNELS, Block, Port, block_location


class WiringError(ConfigError):
    """Blocks whose ports do not fit: names the block, its file and line, and the port."""

    def __init__(self, block: type[Block], role: str, message: str) -> None:
        self.block = block
        super().__init__([(block_location(block), f"{role} block {block.name or block.__name__!r}: {message}")])


# signal -> the (kind, function, input or output, port) it passes through, in the loop's order
# ("sensor" entries repeat for every sensor that defines the function)
CHAINS: dict[str, tuple[tuple[str, str, str, str], ...]] = {
    "x": (("plant", "output", "out", "x"), ("sensor", "measure", "in", "x"), ("sensor", "measure", "out", "x"),
          ("controller", "step", "in", "dm")),
    "f": (("plant", "output", "out", "f"), ("sensor", "measure", "in", "f"), ("sensor", "measure", "out", "f"),
          ("controller", "step", "in", "f"), ("substructure", "step", "in", "f")),
    "d": (("substructure", "desired", "out", "d"), ("sensor", "desired", "in", "d"), ("sensor", "desired", "out", "d"),
          ("controller", "step", "in", "d")),
    "dc": (("controller", "step", "out", "dc"), ("sensor", "command", "in", "dc"), ("sensor", "command", "out", "dc"),
           ("plant", "step", "in", "dc")),
}


def _port(block: type[Block], fname: str, side: str, name: str) -> Port | None:
    ports = block.ports().get(fname)
    if ports is None:
        return None
    return next((p for p in ports[0 if side == "in" else 1] if p.name == name), None)


def check_wiring(roles: Sequence[tuple[str, Sequence[type[Block]]]], channels: int | None) -> None:
    """Check every wire of a loop. ``roles``: (role label, its blocks) in the loop's order (plant,
    controller, sensors, substructure), each role one block or, in a vector loop, one scalar block
    per channel; ``channels``: the vector loop's channel count, None for a loop of numbers.
    Raises :class:`WiringError` naming the first block and port that do not fit.

    A port's shape follows from its kind's table and the block's :attr:`Block.vector`, so the
    shapes fit once each role is a vector block or one scalar block per channel (checked first);
    the channel count a vector block's parameters fix is checked at its set-up
    (:func:`check_channels`)."""
    n = 1 if channels is None else channels
    for role, blocks in roles:
        members = list(blocks)
        if channels is None and any(b.vector for b in members):
            b = next(b for b in members if b.vector)
            raise WiringError(b, role, f"a vector block (its ports have the size {CHANNELS!r}) in a loop of one "
                                       f"channel, whose signals are numbers; compose it in a vector loop "
                                       f"(rths.blocks.vector.VectorComposition)")
        if len(members) > 1 or (channels is not None and not members[0].vector):
            if len(members) != n:
                raise WiringError(members[0], role, f"{len(members)} scalar blocks for a loop of {n} channels; "
                                                    f"expected one block per channel, or one vector block")
            vector = [b for b in members if b.vector]
            if vector:
                raise WiringError(vector[0], role, "a vector block in a per-channel slot, whose ports are one "
                                                   "channel each (numbers); give it the slot alone")
    for signal, chain in CHAINS.items():
        first: tuple[str, type[Block], Port] | None = None
        for kind, fname, side, name in chain:
            for role, blocks in roles:
                for block in blocks:
                    if block.kind != kind:
                        continue
                    port = _port(block, fname, side, name)
                    if port is None:
                        continue
                    if first is None:
                        first = (role, block, port)
                        continue
                    role0, block0, port0 = first
                    if port.unit != port0.unit:
                        raise WiringError(block, role, f"port {fname}.{name}: unit {port.unit!r}, but the signal "
                                                       f"{signal!r} comes from {role0} block {block0.name!r} "
                                                       f"(port {port0.name}) in {port0.unit!r}")


def check_channels(role: str, block: type[Block], params: object, channels: int) -> None:
    """A vector block whose parameters fix its channel count (:meth:`Block.channels`) in a loop of
    another count: a :class:`WiringError` naming its ports."""
    own = block.channels(params) if block.vector else None
    if own is not None and own != channels:
        ports = sorted({p.name for ins, outs in block.ports().values() for p in (*ins, *outs) if CHANNELS in p.shape})
        raise WiringError(block, role, f"ports {', '.join(ports)}: {own} channels by its parameters, the loop has "
                                       f"{channels}")
