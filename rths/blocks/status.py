"""The loop's capacity array; the status codes every loop and kernel returns are
:class:`rths.status.LoopStatus` (one list, with the run statuses it maps to)."""

from ..status import LoopStatus

# the loop's capacity array: the three limits (inf: off), then the value that crossed one
CAP_FORCE, CAP_STROKE, CAP_VELOCITY, CAP_VALUE = 0, 1, 2, 3
CAPACITY_SLOTS = {LoopStatus.FORCE_CAPACITY: CAP_FORCE, LoopStatus.STROKE_CAPACITY: CAP_STROKE,
                  LoopStatus.VELOCITY_CAPACITY: CAP_VELOCITY}
"""The capacity array's slot (CAP_FORCE ...) of the limit a capacity code reached."""
