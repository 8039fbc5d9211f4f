"""Running a composition: set every block up, call its compiled loop, name what ended it
(many runs in one call: :mod:`rths.blocks.ensemble`)."""

from dataclasses import dataclass, field
from time import perf_counter

import numpy as np

from ..status import REASONS, LoopStatus
from .compose import (
    CULPRIT_CONTROLLER,
    CULPRIT_PLANT,
    CULPRIT_SENSOR0,
    CULPRIT_SUBSTRUCTURE,
    Composition,
    composed_loop,
    measures,
)
from .protocol import state_signature
from .status import CAP_VALUE, CAPACITY_SLOTS

NO_CAPACITY = (np.inf, np.inf, np.inf)


def capacity_array(limits=None) -> np.ndarray:
    """The loop's capacity argument (4,): the force, stroke and velocity limits (``None`` or inf:
    off), then the slot the loop writes the value that reached one into (NaN until then)."""
    limits = NO_CAPACITY if limits is None else limits
    return np.array([np.inf if v is None else float(v) for v in limits] + [np.nan], dtype=np.float64)


class BlockRunError(RuntimeError):
    """A block's set-up failed: names the block."""


@dataclass
class LoopResult:
    """The loop's histories (truncated at a divergence) and how it ended."""

    d: np.ndarray
    dc: np.ndarray
    dm: np.ndarray
    force: np.ndarray
    states: list  # every block's state after the run (its histories hold N rows)
    status: int  # a LoopStatus code
    k_stop: int
    culprit: int
    kernel_s: float
    blocks: list = field(default_factory=list)  # [(role label, block)] in state order
    lanes: int = 1  # the runs of the loop call that gave it (an ensemble's: more than one)
    capacity: np.ndarray = field(default_factory=capacity_array)  # the limits and the value that reached one
    x_true: np.ndarray | None = None  # the true piston position, where a sensor measures (else dm is it)

    @property
    def x(self) -> np.ndarray:
        """The true piston position: ``x_true``, or d^m where no sensor changes it."""
        return self.dm if self.x_true is None else self.x_true

    @property
    def capacity_limit(self) -> float:
        """The capacity limit the run reached (NaN unless its status is a capacity status)."""
        slot = CAPACITY_SLOTS.get(self.status)  # type: ignore[call-overload]  # an int finds its IntEnum key
        return float("nan") if slot is None else float(self.capacity[slot])

    @property
    def capacity_value(self) -> float:
        """The actuator's force, the piston's position or velocity that reached the limit."""
        return float("nan") if self.status not in CAPACITY_SLOTS else float(self.capacity[CAP_VALUE])

    @property
    def ok(self):
        return self.status == LoopStatus.OK

    def reason(self):
        """What ended the run, naming the block whose output did."""
        if self.status == LoopStatus.OK:
            return ""
        base = REASONS.get(self.status, f"status {self.status}")
        who = self.culprit_label()
        return base if who is None else f"{base} ({who})"

    def user_culprit(self):
        """The culprit's label when it is a user's block (built-ins keep their plain messages)."""
        block = self.culprit_block()
        return None if block is None or block.__module__.startswith("rths.") else self.culprit_label()

    def culprit_role(self):
        """The role ("plant", "controller", "substructure", "sensor i") whose output ended the run."""
        if self.culprit == CULPRIT_PLANT:
            return "plant"
        if self.culprit == CULPRIT_CONTROLLER:
            return "controller"
        if self.culprit == CULPRIT_SUBSTRUCTURE:
            return "substructure"
        if self.culprit >= CULPRIT_SENSOR0:
            return f"sensor {self.culprit - CULPRIT_SENSOR0}"
        return None

    def culprit_block(self):
        return dict(self.blocks).get(self.culprit_role())

    def culprit_label(self):
        block = self.culprit_block()
        return None if block is None else f"{self.culprit_role()} block {block.name!r}"


def _setup(role, block, params, ctx, signed=False):
    # signed: (state, its state_signature) rather than the state
    try:
        state = block.setup(params, ctx)
        sig = state_signature(block, state)
        return (state, sig) if signed else state
    except Exception as exc:  # named and re-raised: the run becomes an error row
        raise BlockRunError(f"{role} block {block.name!r}: set-up failed: {type(exc).__name__}: {exc}") from exc


def run_composition(comp: Composition, params: dict, ctx, d, stroke_limit: float, error_limit: float,
                    capacity=None) -> LoopResult:
    """Run the loop of ``comp`` over ``len(d)`` ticks.

    Parameters
    ----------
    comp : the blocks.
    params : {"plant": ..., "controller": ..., "sensors": [...], "substructure": ...}, each block's
        validated parameters.
    ctx : :class:`rths.blocks.protocol.Context` of the run.
    d : (N,) desired displacement [m] (written by a substructure).
    stroke_limit, error_limit : |x| and |d - d^m| bounds [m] (inf: none).
    capacity : (force [N], stroke [m], velocity [m/s]) limits of the actuator (None or inf: off); a
        run that reaches one ends with its capacity status.
    """
    from types import SimpleNamespace

    roles = _roles(comp, params)
    states = [_setup(role, block, p, ctx) for role, block, p in roles]
    res = _run_loaded(SimpleNamespace(comp=comp, d=d, stroke_limit=float(stroke_limit),
                                      error_limit=float(error_limit), capacity=capacity), roles, states)
    if isinstance(res, Exception):
        raise res
    return res


def _roles(comp, params):
    roles = [("plant", comp.plant, params["plant"]), ("controller", comp.controller, params["controller"])]
    roles += [(f"sensor {i}", b, p) for i, (b, p) in enumerate(zip(comp.sensors, params.get("sensors", ())))]
    if comp.substructure is not None:
        roles.append(("substructure", comp.substructure, params.get("substructure")))
    return roles


def _run_loaded(pr, roles, states):
    """The single loop of a run whose blocks are set up."""

    N = len(pr.d)
    d = pr.d
    if any("desired" in b.functions() for b in pr.comp.sensors):
        d = d.copy()  # the loop writes the converted d_k into d: never into the caller's array
    dm, force, dc = np.full(N, np.nan), np.full(N, np.nan), np.zeros(N)
    xt = np.full(N, np.nan) if measures(pr.comp) else None  # the loop writes it only where a sensor measures
    capacity = capacity_array(getattr(pr, "capacity", None))
    loop = composed_loop(pr.comp)
    args = (N, d, dm, force, dc, dm if xt is None else xt, pr.stroke_limit, pr.error_limit, capacity, *states)
    from .check import explain_loop_error, known_failure

    known = known_failure(pr.comp, args)  # a loop that numba could not compile for these types: not again
    if known is not None:
        return BlockRunError(f"in the loop of {pr.comp.describe()}: {known}")
    t0 = perf_counter()
    try:
        status, k, culprit = loop(*args)
    except Exception as exc:  # noqa: BLE001 - an exception raised inside a block: an error row
        # named at the block's file and line (rths.blocks.check), not the generated module's
        err = BlockRunError(f"in the loop of {pr.comp.describe()}: {explain_loop_error(pr.comp, exc, args, states, d)}")
        err.__cause__ = exc
        return err
    return LoopResult(d, dc, dm, force, states, int(status), int(k), int(culprit), perf_counter() - t0,
                      [(role, block) for role, block, _ in roles], capacity=capacity, x_true=xt)
