"""Plausibility of a state estimate before it is published: a last line behind the filter.

The innovation gate of :class:`usv_control.estimation.EkfObserver` keeps outliers out of the
filter; this check keeps whatever still goes wrong inside it (a diverging prediction, a model
far off the vessel) from reaching a controller. An output is implausible when it is not finite,
when the vessel would move faster than ``max_speed_m_s`` or turn faster than
``max_yaw_rate_rad_s``, or when its position is further from the previous published one than
that speed allows over the time between them plus ``max_position_jump_m``. The jump is judged
against the previous plausible output, also across restarts of the filter (a restart may start
from a bad measurement; after a real outage the allowed reach has grown with the time since, so
a vessel that moved meanwhile is accepted). Units SI; pose world NED, velocity body FRD.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["PLAUSIBILITY_REASONS", "PlausibilityCheck"]

#: Why an output is implausible.
PLAUSIBILITY_REASONS = ("non_finite", "speed", "yaw_rate", "position_jump")


class PlausibilityCheck:
    """Judges successive outputs of one filter run (see the module text).

    Args:
        max_speed_m_s: Largest plausible speed over ground, ``hypot(u, v)`` [m/s].
        max_yaw_rate_rad_s: Largest plausible ``|r|`` [rad/s].
        max_position_jump_m: Allowed change of position between two outputs beyond
            ``max_speed_m_s`` times the time between them [m].

    Raises:
        ValueError: A limit that is not positive.
    """

    def __init__(self, max_speed_m_s: float, max_yaw_rate_rad_s: float,
                 max_position_jump_m: float) -> None:
        if not (max_speed_m_s > 0.0 and max_yaw_rate_rad_s > 0.0 and max_position_jump_m > 0.0):
            raise ValueError("plausibility limits must be positive")
        self.max_speed_m_s = float(max_speed_m_s)
        self.max_yaw_rate_rad_s = float(max_yaw_rate_rad_s)
        self.max_position_jump_m = float(max_position_jump_m)
        self._previous: tuple[float, float, float] | None = None

    def reset(self) -> None:
        """Forget the previous output (the filter restarted)."""
        self._previous = None

    def check(self, t: float, eta: Any, nu: Any) -> str | None:
        """Judge the output at ``t`` [s]; remember it if plausible.

        Args:
            t: Time of the output [s].
            eta: Pose ``[x m, y m, psi rad]`` (NED).
            nu: Body velocity ``[u m/s, v m/s, r rad/s]`` (FRD).

        Returns:
            ``None`` if plausible, else the reason (:data:`PLAUSIBILITY_REASONS`).
        """
        x, y, psi = (float(a) for a in eta)
        u, v, r = (float(a) for a in nu)
        if not math.isfinite(t + x + y + psi + u + v + r):
            return "non_finite"
        if math.hypot(u, v) > self.max_speed_m_s:
            return "speed"
        if abs(r) > self.max_yaw_rate_rad_s:
            return "yaw_rate"
        if self._previous is not None:
            t0, x0, y0 = self._previous
            reach = self.max_speed_m_s * max(t - t0, 0.0) + self.max_position_jump_m
            if math.hypot(x - x0, y - y0) > reach:
                return "position_jump"
        self._previous = (float(t), x, y)
        return None
