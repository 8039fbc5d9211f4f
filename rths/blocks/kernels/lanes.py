"""Blocks of lanes for the ensembles' vectorised plant kernels.

A plant's ``step_lanes`` copies its lanes, :data:`LANE_BLOCK` at a time, into one flat work row
as a structure of arrays (row r of lane j at ``W[r * LANE_BLOCK + j]``): the state's rows, then
the constants', then the held command. A loop over the block's lanes with constant row offsets
and a branch-free body is one LLVM vectorises; rows in separate arrays, or a stride known only
at run time, need more run-time alias checks than LLVM makes.
"""

from . import LANE_BLOCK, njit


def lane_work(n_state: int, n_consts: int) -> int:
    """Values of a block's work row: the state, the constants and the command of each lane."""
    return (n_state + n_consts + 1) * LANE_BLOCK


@njit(cache=True, inline="always")
def block_in(Wb, X, P, dc, base, n, first):
    """Lanes base .. base+n-1 of the states X (M, n_state), constants P (M, n_consts) and commands
    dc (M,) into the work row Wb; the block's other lanes repeat lane ``base``. The constants,
    which do not change during a run, are copied on the ``first`` tick only."""
    n_state, n_consts = X.shape[1], P.shape[1]
    for j in range(LANE_BLOCK):
        m = base + j if j < n else base
        for i in range(n_state):
            Wb[i * LANE_BLOCK + j] = X[m, i]
        if first:
            for i in range(n_consts):
                Wb[(n_state + i) * LANE_BLOCK + j] = P[m, i]
        Wb[(n_state + n_consts) * LANE_BLOCK + j] = dc[m]


@njit(cache=True, inline="always")
def block_out(Wb, X, alive, base, n):
    """The block's new states back into X, for the lanes still alive (the others keep theirs)."""
    for j in range(n):
        if alive[base + j]:
            for i in range(X.shape[1]):
                X[base + j, i] = Wb[i * LANE_BLOCK + j]
