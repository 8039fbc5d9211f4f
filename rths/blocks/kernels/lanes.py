"""Blocks of lanes for the ensembles' vectorised plant kernels.

A plant's ``step_lanes`` keeps its lanes, :data:`LANE_BLOCK` at a time, in one flat work row
as a structure of arrays (row r of lane j at ``W[r * LANE_BLOCK + j]``): the state's rows, then
the constants', then the held command. A loop over the block's lanes with constant row offsets
and a branch-free body is one LLVM vectorises; rows in separate arrays, or a stride known only
at run time, need more run-time alias checks than LLVM makes. The state and the constants are
copied in on a run's first tick only, the command at every tick, and the new state out (the
benchmark plant's kernel: 24.6 -> 17 ns a lane and tick when the state stopped being copied in
at every tick and the RK4 block was inlined).
"""

from . import LANE_BLOCK, njit


def lane_work(n_state: int, n_consts: int) -> int:
    """Values of a block's work row: the state, the constants and the command of each lane."""
    return (n_state + n_consts + 1) * LANE_BLOCK


@njit(cache=True, inline="always")
def block_in(Wb, X, P, dc, base, n, first):
    """Lanes base .. base+n-1 of the commands dc (M,) into the work row Wb, and on the run's
    ``first`` tick their states X (M, n_state) and constants P (M, n_consts) too; the block's
    other lanes repeat lane ``base``. The states stay in Wb from tick to tick (:func:`block_out`
    writes them out and puts a stopped lane's back), the constants do not change during a run."""
    n_state, n_consts = X.shape[1], P.shape[1]
    for j in range(LANE_BLOCK):
        m = base + j if j < n else base
        if first:
            for i in range(n_state):
                Wb[i * LANE_BLOCK + j] = X[m, i]
            for i in range(n_consts):
                Wb[(n_state + i) * LANE_BLOCK + j] = P[m, i]
        Wb[(n_state + n_consts) * LANE_BLOCK + j] = dc[m]


@njit(cache=True, inline="always")
def block_out(Wb, X, alive, base, n):
    """The block's new states into X for the lanes still alive; a lane that has stopped, and a
    pad lane, get their state from X back into Wb, so that each tick computes from the state the
    lane holds (as when every tick copied it in: the same numbers, and a stopped lane's values
    never drift into the slow arithmetic of denormals)."""
    for j in range(LANE_BLOCK):
        m = base + j if j < n else base
        if j < n and alive[m]:
            for i in range(X.shape[1]):
                X[m, i] = Wb[i * LANE_BLOCK + j]
        else:
            for i in range(X.shape[1]):
                Wb[i * LANE_BLOCK + j] = X[m, i]
