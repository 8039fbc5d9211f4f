"""Ensembles: runs that share a composition, a length, a rate and state shapes advance in
lock-step in one call of their lane loop (:func:`run_lanes`), bit-identical to each run's single
loop (:mod:`rths.blocks.run`); the chunks' memory, the stacking of the runs' states over the
lanes, and the set-ups they share."""

import functools
import math
import sys
import threading
from dataclasses import dataclass, fields, replace
from time import perf_counter
from typing import Any

import numpy as np

from ..status import LoopStatus
from .compose import Composition, composed_loop, measures
from .kernels import LANE_BLOCK
from .protocol import Context, is_placeholder, needs_zeros
from .run import BlockRunError, LoopResult, _roles, _run_loaded, _setup, capacity_array


def lane_key(comp: Composition, signatures, N: int):
    """Runs can share a lane call when they share the composition, the length and every state
    field's type and shape (e.g. the same q: each block's :func:`state_signature`); the key of that."""
    return (comp.key(), N, tuple(signatures))


ARENA_POOL_BYTES = 256 * 2**20
"""The ensembles' memory kept for reuse in a process (a chunk of 64 runs of 20 s at 1024 Hz
holds 128 MB of histories)."""

_POOL: list[np.ndarray] = []  # arenas (1-D float64): reused once nothing refers to them any more
_POOL_LOCK = threading.Lock()
_FREE_REFS = 3  # in _free_arena: the pool's list, the loop variable and getrefcount's argument
_fresh_memory = np.empty  # the tests give NaN here: a block that reads a Context.history before writing it shows


def _arena(shapes, zeroed):
    """Float64 arrays of these shapes, carved from one allocation rather than one each (a
    chunk's fresh histories; measured 2.99 -> 2.87 ms per run of an ensemble), zeros where
    ``zeroed`` says, else whatever the memory held (Context.history).

    The memory is an earlier call's when every array carved from it has gone (each view holds
    a reference to it: none is handed out twice): fresh memory costs its page faults again,
    and zeroing it again a memset; together about a tenth of an ensemble (3.11 -> 2.77 ms per
    run of ``proposed``, 256 runs of 20 s)."""
    sizes = [math.prod(shape) for shape in shapes]
    total = sum(sizes)
    with _POOL_LOCK:  # threads of one process (a Dask worker's) never share an arena
        memory = _free_arena(total)
        if memory is None:
            memory = _fresh_memory(total)
            _POOL.append(memory)
            _trim_pool(memory)
        out, at = [], 0
        for shape, n, zero in zip(shapes, sizes, zeroed):
            part = memory[at:at + n]
            if zero:
                part.fill(0.0)
            out.append(part.reshape(shape))
            at += n
    return out


def _free_arena(size=None, exclude=None):
    """The oldest arena of the pool that nothing outside it refers to (of ``size`` elements,
    when given), or None."""
    for candidate in _POOL:
        if (size is None or candidate.size == size) and candidate is not exclude \
                and sys.getrefcount(candidate) == _FREE_REFS:
            return candidate
    return None


def _trim_pool(keep):
    """At most ARENA_POOL_BYTES in the pool: the oldest free arenas go first; an arena still in
    use leaves the pool (its memory goes with its last view)."""
    while sum(a.nbytes for a in _POOL) > ARENA_POOL_BYTES and len(_POOL) > 1:
        victim = _free_arena(exclude=keep)
        if victim is None:
            victim = next(a for a in _POOL if a is not keep)
        del _POOL[[a is victim for a in _POOL].index(True)]


def _stack(block, states, ready=None):
    """One State whose fields hold every lane: lane first, or lane-innermost over LANE_BLOCK
    lanes for a block that :func:`rths.blocks.compose.lanes_innermost` says (the lanes after the
    runs' repeat lane 0, and are never alive); ``ready``: {field: the array to use} for fields
    whose every lane is a placeholder."""
    from .compose import lane_kinds, lanes_innermost

    kinds = lane_kinds(block)
    innermost = lanes_innermost(block)
    if innermost:
        states = list(states) + [states[0]] * (LANE_BLOCK - len(states))
    ready = ready or {}
    fields = []
    for name in block.State._fields:
        values = [getattr(s, name) for s in states]
        kind = kinds[name]
        if name in ready:
            fields.append(ready[name])
        elif kind == "array":
            fields.append(_stack_arrays(values, innermost))
        elif kind == "record":
            rows = np.array([tuple(v) for v in values], dtype=np.float64)
            fields.append(np.ascontiguousarray(rows.T if innermost else rows))
        else:
            is_int = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in values)
            fields.append(np.array(values, dtype=np.int64 if is_int else np.float64))
    return block.State(*fields)


def _materialized(state):
    """The state with its placeholders (Context.zeros in an ensemble's set-up) made arrays."""
    if not any(is_placeholder(v) for v in state):
        return state
    return type(state)(*[np.zeros(v.shape) if is_placeholder(v) else v for v in state])


_ROW_PAD = 8
"""Values after each lane's row of the chunk's (M, N) arrays: rows 64 bytes apart rather than a
multiple of 4096, which put every lane's value of tick k in one set of the L1 cache (8 ways, 32
rows: d, d^m, the force and the command; measured 1.16 -> 1.09 ms a run of the benchmark plant)."""

_SMALL = 4096  # elements: an array this small is stacked without looking at its values first


def _stack_arrays(values, innermost=False):
    """(M, ...) from M equal-shaped arrays, or (..., M) ``innermost``; the histories the loop will
    fill, set up as zeros or NaN, are made rather than copied. (A field whose every lane is a
    placeholder comes from run_lanes's allocation; one where only some are, from a set-up that
    was redone, is made here.)"""
    first = values[0]
    if first.size <= _SMALL:  # constants and state: stacked as they are (a placeholder gives its zeros)
        return _lanes_last(np.array(values)) if innermost else np.array(values)
    shape = (*first.shape, len(values)) if innermost else (len(values), *first.shape)
    values = [np.zeros(v.shape) if is_placeholder(v) else v for v in values]
    if all(not v.any() for v in values):
        return np.zeros(shape, dtype=first.dtype)
    if first.dtype.kind == "f" and all(np.isnan(v).all() for v in values):
        return np.full(shape, np.nan)
    return _lanes_last(np.array(values)) if innermost else np.ascontiguousarray(np.stack(values))


def _lanes_last(lanes_first):
    # (M, ...) -> (..., M), C-contiguous (np.array of the lanes, then one transposed copy: 2.5x
    # faster than np.stack on an axis of its own for the small fields a chunk stacks by the dozen)
    return np.ascontiguousarray(lanes_first.transpose(*range(1, lanes_first.ndim), 0))


def _unstack(block, stacked, m, original):
    """Lane m's State: views of the stacked arrays (histories included; strided where the lanes
    are innermost), numbers as set up."""
    arrays, innermost = _unstack_plan(block)
    return block.State(*[(v[..., m] if innermost else v[m]) if is_array else o
                         for v, o, is_array in zip(stacked, original, arrays)])


@functools.cache
def _unstack_plan(block):
    # which fields are arrays, and where the lane is: asked for every run of every chunk
    from .compose import lane_kinds, lanes_innermost

    kinds = lane_kinds(block)
    return tuple(kinds[n] == "array" for n in block.State._fields), lanes_innermost(block)


LANES = LANE_BLOCK
"""Lanes per ensemble call: enough independent runs to fill the pipeline; more made every lane's
histories separate memory streams, and the loop slower (measured: 8 lanes 1.4x one run's speed,
64 lanes 0.5x). A controller with ``step_lanes`` takes at most LANE_BLOCK."""


NO_LANES: dict[tuple[Any, ...], str] = {}
"""Composition key -> why its ensemble loop does not compile (this process): its runs go one at
a time, and the compilation is not tried again for every chunk (it takes seconds)."""


class _LanesOff(Exception):
    pass


def _lanes_failed(comp, exc, building=False):
    """Remember a lane loop that does not compile, or whose source could not be written
    (``building``: any error there), and say so once; a block that raised at run time leaves
    the ensemble on for the next chunk."""
    if not building:
        if "numba" not in sys.modules:  # an interpreted process (rths.blocks.kernels.interpreted)
            return
        from numba.core.errors import NumbaError

        if not isinstance(exc, NumbaError):
            return
    if comp.key() not in NO_LANES:
        import re
        import warnings

        text = re.sub(r"\x1b\[[0-9;]*m", "", str(exc))  # numba colours its messages
        first = next((line.strip() for line in text.splitlines() if line.strip()), type(exc).__name__)
        NO_LANES[comp.key()] = first
        warnings.warn(f"ensemble mode off for {comp.describe()}: its lane loop does not compile ({first}); "
                      "its runs go one at a time (the same numbers)", RuntimeWarning, stacklevel=3)


def run_lanes(prepared):
    """Run :class:`rths.simulate.PreparedRun` s together: those that share a composition, a length,
    a rate, sub-steps and state shapes advance in lock-step in one call of their ensemble loop
    (results bit-identical to :func:`run_composition` of each); any other runs alone.

    Returns one :class:`LoopResult` per run, in order, or the exception its set-up raised
    (:class:`BlockRunError`), so that one bad run does not stop the others. A built-in block is
    set up once for consecutive runs with equal parameters and context (:func:`_lane_setups`);
    a user's block, whose set-up may do anything, once per run.
    """
    from .compose import lanes_innermost, lanes_possible

    out = [None] * len(prepared)
    setups, last, reused = {}, {}, set()
    for i, pr in enumerate(prepared):
        roles = _roles(pr.comp, pr.params)
        ctx = replace(pr.ctx, lanes=True)  # Context.zeros: placeholders, allocated once per chunk
        try:
            signed = _lane_setups(roles, ctx, last, reused)
        except BlockRunError:
            try:  # a set-up that writes what Context.zeros gave it: as for a single run
                signed = [_setup(role, block, p, pr.ctx, signed=True) for role, block, p in roles]
            except BlockRunError as exc:
                out[i] = exc
                continue
        states = [state for state, _ in signed]
        key = (lane_key(pr.comp, [sig for _, sig in signed], len(pr.d)), pr.ctx.fs, pr.ctx.substeps) \
            if lanes_possible(pr.comp) else i
        setups.setdefault(key, []).append((i, roles, states))
    def width(group):
        return min(LANES, LANE_BLOCK) if lanes_innermost(prepared[group[0][0]].comp.controller) else LANES

    chunks = [g[j:j + width(g)] for g in setups.values() for j in range(0, len(g), width(g))]
    # every chunk made ready first, then every loop: a loop streams its histories through the
    # caches, so the set-ups' Python objects and small arrays are touched while they are still
    # there rather than after each loop (the benchmark plant's set-up outside the loops: 0.12-0.14
    # -> 0.10 ms a run)
    ready = []
    for group in chunks:
        if len(group) == 1:
            i, roles, states = group[0]
            # a state that other runs share (a reused set-up) is made again: this loop writes it
            out[i] = _run_loaded(prepared[i], roles, [_setup(r, b, p, prepared[i].ctx) if id(st) in reused else
                                                      _materialized(st) for (r, b, p), st in zip(roles, states)])
        else:
            chunk = _ready_chunk(prepared, group, out)
            if chunk is not None:
                ready.append(chunk)
    for chunk in ready:
        _run_chunk(prepared, chunk, out)
    return out


# what a built-in block's set-up reads of its context (none reads seed: their seeds are parameters,
# so runs of one perturbation's samples share the built-ins' set-ups)
_CONTEXT_FIELDS = tuple(f.name for f in fields(Context) if f.name not in ("extra", "seed"))


def _lane_setups(roles, ctx, last, reused):
    """[(state, signature)] of a run's blocks for an ensemble. A built-in block's set-up is a
    function of its parameters and the context alone, so a run whose parameters and context
    equal the previous run's in that role takes the same state (the chunk stacks copies of it;
    ``reused`` collects the ids of such shared states): a sweep over plants sets its controller
    up once, not once per run (about 20 of 100 us a run of the benchmark plant's set-up)."""
    signed = []
    for j, (role, block, params) in enumerate(roles):
        before = last.get(j)
        if before is not None and _same_setup(before, block, params, ctx):
            reused.add(id(before[3][0]))
            signed.append(before[3])
            continue
        done = _setup(role, block, params, ctx, signed=True)
        if block.__module__.startswith("rths.blocks.builtin."):
            last[j] = (block, params, ctx, done)
        signed.append(done)
    return signed


def _same_setup(before, block, params, ctx):
    block0, params0, ctx0, _ = before
    if block0 is not block or not all(getattr(ctx0, f) == getattr(ctx, f) for f in _CONTEXT_FIELDS):
        return False
    if not (ctx0.extra is ctx.extra or (not ctx0.extra and not ctx.extra)):
        return False
    try:
        return bool(params0 is params or params0 == params)
    except Exception:  # noqa: BLE001 - parameters that do not compare (arrays inside): set up again
        return False


@dataclass
class _Chunk:
    """A chunk of runs ready for its lane loop: the loop and its arguments, and the runs' results,
    whose histories are views of those arguments (the status fields are filled after the loop)."""

    group: list  # [(index in prepared, roles, states)]
    comp: Composition
    loop: object
    args: tuple
    status: np.ndarray
    k_stop: np.ndarray
    culprit: np.ndarray


def _run_alone(prepared, group, out):
    for i, roles, _ in group:
        out[i] = _run_loaded(prepared[i], roles, [_setup(r, b, p, prepared[i].ctx) for r, b, p in roles])


def _ready_chunk(prepared, group, out):
    """The :class:`_Chunk` of a group of runs; or None when its composition runs no lane loop
    (its runs are then run alone, into ``out``)."""
    from .compose import lanes_innermost

    comp = prepared[group[0][0]].comp
    if comp.key() in NO_LANES:
        _run_alone(prepared, group, out)
        return None
    blocks = [block for _, block, _ in group[0][1]]
    M, N = len(group), len(prepared[group[0][0]].d)
    lane_states = [[states[j] for _, _, states in group] for j in range(len(blocks))]
    innermost = lanes_innermost(comp.controller)

    def lanes_of(block, shape):
        return (*shape, LANE_BLOCK) if lanes_innermost(block) else (M, *shape)

    fresh = _fresh_fields(blocks, lane_states, lanes_of)
    # d^m, the force and the command: written at every tick a lane runs, read up to k_stop
    # only; the controller's d, tick-major, when it steps its lanes at once (the loop writes
    # row k of the chunk's lanes at tick k; the pad lanes after them read zeros)
    d_shape = (N if innermost else 1, LANE_BLOCK)
    shared = _shared_desired(comp, [prepared[i].d for i, _, _ in group])
    measuring = measures(comp)  # then the true piston position is a history of its own (xt)
    rows = (3 if shared is not None else 4) + measuring
    dm, force, dc, *rest = _arena([(M, N + _ROW_PAD)] * rows + [d_shape] + [shape for _, _, shape, _ in fresh],
                                  [False] * rows + [M < LANE_BLOCK] + [zero for _, _, _, zero in fresh])
    if shared is not None:
        d = shared
    else:
        d, *rest = rest
        d = d[:, :N]
        for m, (i, _, _) in enumerate(group):
            d[m] = prepared[i].d
    if measuring:
        xt, *rest = rest
        xt = xt[:, :N]
    d_t, *zeros = rest
    dm, force, dc = dm[:, :N], force[:, :N], dc[:, :N]
    if not measuring:
        xt = dm  # never written: the loop takes an array of dm's type there
    ready = {}
    for (j, name, _, _), z in zip(fresh, zeros):
        ready.setdefault(j, {})[name] = z
    stacked = [_stack(block, lane_states[j], ready.get(j, {})) for j, block in enumerate(blocks)]
    try:
        variant = getattr(comp.controller, "lanes_variant", None)
        variant = variant(stacked[1]) if variant is not None else None  # stacked: in Composition.roles order
        loop = composed_loop(comp, lanes=True, variant=variant)
    except Exception as exc:  # noqa: BLE001 - the loop's source: remembered and said, as a compile error
        _lanes_failed(comp, exc, building=True)
        _run_alone(prepared, group, out)
        return None
    status = np.full(M, int(LoopStatus.OK), np.int64)
    k_stop, culprit = np.full(M, N, np.int64), np.full(M, -1, np.int64)
    strokes = np.array([prepared[i].stroke_limit for i, _, _ in group], dtype=np.float64)
    errors = np.array([prepared[i].error_limit for i, _, _ in group], dtype=np.float64)
    capacity = np.stack([capacity_array(getattr(prepared[i], "capacity", None)) for i, _, _ in group])
    seen = max(M, LANE_BLOCK)  # the lanes a controller's step_lanes sees
    args = (N, M, d, dm, force, dc, xt, strokes, errors, capacity, status, k_stop, culprit, np.zeros(seen, np.bool_),
            np.zeros(seen), np.zeros(seen), d_t, np.zeros(LANE_BLOCK), np.zeros(LANE_BLOCK), *stacked)
    for m, (i, roles, states) in enumerate(group):
        views = [_unstack(block, st, m, orig) for block, st, orig in zip(blocks, stacked, states)]
        out[i] = LoopResult(prepared[i].d if shared is not None else d[m], dc[m], dm[m], force[m], views,
                            LoopStatus.OK, N, -1, 0.0, [(role, block) for role, block, _ in roles], M, capacity[m],
                            xt[m] if measuring else None)
    return _Chunk(group, comp, loop, args, status, k_stop, culprit)


def _run_chunk(prepared, chunk, out):
    """A ready chunk's lane loop, its runs' status into their results; if a block raised (or
    an earlier chunk found that the loop does not compile), each run alone instead."""
    t0 = perf_counter()
    try:
        if chunk.comp.key() in NO_LANES:
            raise _LanesOff
        chunk.loop(*chunk.args)
    except Exception as exc:  # noqa: BLE001 - a block raised: run each alone, so that the row names the run
        if not isinstance(exc, _LanesOff):
            _lanes_failed(chunk.comp, exc)
        _run_alone(prepared, chunk.group, out)
        return
    kernel_s = (perf_counter() - t0) / len(chunk.group)
    for m, (i, _, _) in enumerate(chunk.group):
        res = out[i]
        res.status, res.k_stop, res.culprit = int(chunk.status[m]), int(chunk.k_stop[m]), int(chunk.culprit[m])
        res.kernel_s = kernel_s


def _fresh_fields(blocks, lane_states, lanes_of):
    """[(block index, field, stacked shape, zeroed)] of the fields whose every lane is a
    placeholder: the chunk allocates them once. Placeholders are shared per shape, so the usual
    case is one object in every lane (an identity test, not a placeholder test, per lane)."""
    fresh = []
    for j, sts in enumerate(lane_states):
        for name in blocks[j].State._fields:
            first = getattr(sts[0], name)
            if not is_placeholder(first):
                continue
            values = [getattr(st, name) for st in sts]
            if all(v is first for v in values):
                zero = needs_zeros(first)
            elif all(is_placeholder(v) for v in values):
                zero = any(needs_zeros(v) for v in values)
            else:
                continue
            fresh.append((j, name, lanes_of(blocks[j], first.shape), zero))
    return fresh


def _shared_desired(comp, ds):
    """The chunk's (M, N) desired displacements as a view of a single array, every row the same
    memory (stride 0), when every lane tracks that same array and nothing in the loop writes d
    (no substructure, no sensor's A/D of d, and a controller that reads the loop's tick-major
    copy d_t): no copy of d per lane (about 2% of a run); else None. The view is writeable only
    because numba compiles the loop for writeable arrays; the loop never writes it."""
    from .compose import lanes_innermost, writes_desired

    first = ds[0]
    if not all(v is first for v in ds) or not lanes_innermost(comp.controller) or writes_desired(comp) \
            or first.dtype != np.float64 or first.ndim != 1 or first.strides != (8,) or not first.flags.writeable:
        return None
    return np.lib.stride_tricks.as_strided(first, (len(ds), len(first)), (0, 8))
