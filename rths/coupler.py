"""Coupler kinematics of a two-actuator test: the strokes of two actuators joined by a rigid
coupler from the frame's translation x and rotation theta, and the frame's motion back from the
measured strokes (the multi-actuator benchmark's, maRTHS: two horizontal actuators attached to
the coupler at (x_v, y_v) = (0.2667, -/+0.127) m from the joint).

Actuator i is attached at the lever arm d = sqrt(x_v^2 + y_v^2) and the angle alpha_i =
atan2(y_v,i, x_v,i); with the frame at (x, theta)::

    xa_i = x + d (cos(theta + alpha_i) - cos(alpha_i))                    (exact)
    xa_i = x - d sin(alpha_i) theta                                       (linearised at 0)

and, for a symmetric coupler (alpha_1 = -alpha_2 = -alpha), back from the strokes::

    theta = asin((xa_1 - xa_2) / (2 d sin(alpha)))
    x     = xa_1 - d (cos(theta + alpha_1) - cos(alpha_1))

(cos(theta - alpha) - cos(theta + alpha) = 2 sin(theta) sin(alpha): the inverse is exact). Every
length in metres, angles in radians; the benchmark's code works in mm, theta = -U21.
"""

import math
from dataclasses import dataclass

MARTHS_ATTACHMENTS = ((0.2667, -0.127), (0.2667, 0.127))
"""(x_v, y_v) [m] of the maRTHS benchmark's actuators 1 and 2 on the coupler."""


@dataclass(frozen=True)
class Coupler:
    """Two actuators on a rigid coupler: the lever arm ``d`` [m] and the angles ``alpha`` [rad]."""

    d: float
    alpha1: float
    alpha2: float

    @classmethod
    def from_attachments(cls, first: tuple[float, float], second: tuple[float, float]) -> "Coupler":
        """From the two attachment points (x_v, y_v) [m]; they must be at the same lever arm."""
        d1, d2 = math.hypot(*first), math.hypot(*second)
        if not math.isclose(d1, d2, rel_tol=1e-12):
            raise ValueError(f"attachments: expected the same lever arm, found {d1:g} and {d2:g} m")
        return cls(d1, math.atan2(first[1], first[0]), math.atan2(second[1], second[0]))

    def strokes(self, x: float, theta: float) -> tuple[float, float]:
        """(xa_1, xa_2) [m] of the frame at translation ``x`` [m] and rotation ``theta`` [rad]."""
        d = self.d
        return (x + d * (math.cos(theta + self.alpha1) - math.cos(self.alpha1)),
                x + d * (math.cos(theta + self.alpha2) - math.cos(self.alpha2)))

    def strokes_linear(self, x: float, theta: float) -> tuple[float, float]:
        """The strokes linearised at the rest position."""
        return x - self.d * math.sin(self.alpha1) * theta, x - self.d * math.sin(self.alpha2) * theta

    def frame_motion(self, xa1: float, xa2: float) -> tuple[float, float]:
        """(x, theta) back from the strokes (exact; a symmetric coupler)."""
        self._symmetric()
        s = (xa1 - xa2) / (2.0 * self.d * math.sin(self.alpha2))
        if not -1.0 <= s <= 1.0:
            raise ValueError(f"strokes {xa1:g}, {xa2:g} m: no rotation gives them (|sin theta| = {abs(s):g} > 1)")
        theta = math.asin(s)
        return xa1 - self.d * (math.cos(theta + self.alpha1) - math.cos(self.alpha1)), theta

    def frame_motion_linear(self, xa1: float, xa2: float) -> tuple[float, float]:
        """(x, theta) back from the strokes by the linearised map."""
        self._symmetric()
        theta = (xa1 - xa2) / (2.0 * self.d * math.sin(self.alpha2))
        return xa1 + self.d * math.sin(self.alpha1) * theta, theta

    def _symmetric(self) -> None:
        if not math.isclose(self.alpha1, -self.alpha2, rel_tol=1e-12) or self.alpha2 == 0.0:
            raise ValueError(f"expected a symmetric coupler (alpha_1 = -alpha_2 != 0), found {self.alpha1:g}, "
                             f"{self.alpha2:g} rad")


def marths_coupler() -> Coupler:
    """The maRTHS benchmark's coupler: d = 0.295394 m, alpha = -/+25.4633 degrees."""
    return Coupler.from_attachments(*MARTHS_ATTACHMENTS)
