"""Status codes that every kernel returns (one list, so that the Python side maps one set)."""

STATUS_OK = 0
STATUS_NONFINITE = 1  # a command, plant or structure state became NaN/inf
STATUS_STROKE = 2  # the piston left the stroke limit
STATUS_BOUND = 3  # a floor displacement beyond the structure's bound
STATUS_ERROR = 4  # the tracking error |d - d^m| beyond its bound
STATUS_FORCE_CAPACITY = 5  # the actuator's force reached plant.capacity.force_n
STATUS_STROKE_CAPACITY = 6  # the piston reached plant.capacity.stroke_m
STATUS_VELOCITY_CAPACITY = 7  # the piston's velocity reached plant.capacity.velocity_m_s
CAPACITY_STATUSES = (STATUS_FORCE_CAPACITY, STATUS_STROKE_CAPACITY, STATUS_VELOCITY_CAPACITY)

# the loop's capacity array: the three limits (inf: off), then the value that crossed one
CAP_FORCE, CAP_STROKE, CAP_VELOCITY, CAP_VALUE = 0, 1, 2, 3
