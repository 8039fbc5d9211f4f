"""How a run ended, in one place: the codes the compiled loops and kernels return
(:class:`LoopStatus`), the status a run has in the results tables and run files
(:class:`RunStatus`), the mapping from one to the other with the reason a run stopped, and
the groups the closing line, the exit code and ``rths check`` count.

A leaf module (it imports nothing of rths): the loops, the tables and the command line all
read it. Numba reads a :class:`LoopStatus` member in nopython code as a constant; the
generated loop's source writes ``int(member)`` (:mod:`rths.blocks.compose`). A table, a run
file and a printed line hold the plain string (``RunStatus.OK.value``, ``"ok"``); a member
compares equal to it (``row["status"] == RunStatus.OK``).
"""

import enum


class LoopStatus(enum.IntEnum):
    """What ended a loop (every loop and kernel returns one; a substructure's ``desired`` too)."""

    OK = 0  # the loop ran every tick
    NONFINITE = 1  # a command, plant or structure state became NaN/inf
    STROKE_LIMIT = 2  # the piston left the stroke limit (plant.stroke_limit)
    BOUND = 3  # a floor displacement beyond the structure's bound (vrths.bound_m)
    ERROR_LIMIT = 4  # the tracking error |d - d^m| beyond its bound (plant.error_limit)
    FORCE_CAPACITY = 5  # the actuator's force reached plant.capacity.force_n
    STROKE_CAPACITY = 6  # the piston reached plant.capacity.stroke_m
    VELOCITY_CAPACITY = 7  # the piston's velocity reached plant.capacity.velocity_m_s


class RunStatus(enum.StrEnum):
    """A run's ``status`` in the results tables (its value is what they hold)."""

    OK = "ok"
    DIVERGED = "diverged"  # non-finite, beyond the stroke, error or structure bound
    FORCE_CAPACITY = "force_capacity"  # the actuator reached a limit of plant.capacity: a result, not a divergence
    STROKE_CAPACITY = "stroke_capacity"
    VELOCITY_CAPACITY = "velocity_capacity"
    ERROR = "error"  # the run raised (its message in the table)


RUN_STATUS = {
    LoopStatus.OK: RunStatus.OK,
    LoopStatus.NONFINITE: RunStatus.DIVERGED,
    LoopStatus.STROKE_LIMIT: RunStatus.DIVERGED,
    LoopStatus.BOUND: RunStatus.DIVERGED,
    LoopStatus.ERROR_LIMIT: RunStatus.DIVERGED,
    LoopStatus.FORCE_CAPACITY: RunStatus.FORCE_CAPACITY,
    LoopStatus.STROKE_CAPACITY: RunStatus.STROKE_CAPACITY,
    LoopStatus.VELOCITY_CAPACITY: RunStatus.VELOCITY_CAPACITY,
}
"""A loop's code -> the run's status (an int code looks its member up)."""

REASONS = {
    LoopStatus.OK: "",
    LoopStatus.NONFINITE: "non-finite command, plant or structure state",
    LoopStatus.STROKE_LIMIT: "piston beyond the stroke limit",
    LoopStatus.BOUND: "a floor displacement beyond the structure's bound",
    LoopStatus.ERROR_LIMIT: "tracking error beyond plant.error_limit",
    LoopStatus.FORCE_CAPACITY: "the actuator's force reached plant.capacity.force_n",
    LoopStatus.STROKE_CAPACITY: "the piston reached plant.capacity.stroke_m",
    LoopStatus.VELOCITY_CAPACITY: "the piston's velocity reached plant.capacity.velocity_m_s",
}
"""A loop's code -> why the run stopped (the table's ``message``)."""

CAPACITY_CODES = frozenset({LoopStatus.FORCE_CAPACITY, LoopStatus.STROKE_CAPACITY, LoopStatus.VELOCITY_CAPACITY})
"""The loop's codes of a run that reached the actuator's capacity."""

CAPACITY_STATUSES = frozenset(RUN_STATUS[code] for code in CAPACITY_CODES)
"""A run at the actuator's capacity: a result, not a divergence (``--capacity-ok``: not exit code 1);
the closing line's "at the actuator's capacity"."""

FAILED_STATUSES = frozenset({RunStatus.ERROR})
"""A run that raised: the closing line's "failed" (a stored one is recomputed)."""

DIVERGED_STATUSES = frozenset({RunStatus.DIVERGED})
"""A run that diverged: the closing line's "diverged"."""
