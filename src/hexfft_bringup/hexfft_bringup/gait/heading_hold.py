"""The footfall planner's heading hold: a PI controller on the robot's yaw against the hole
rows, whose output is the CPG's turn per step (pure, no rclpy).

:class:`HeadingHold` is that part of :class:`~.footfall_planner.FootfallPlanner`; the plan
carries the heading forward between photographs (the turns walked, ``turn_carry``).
"""

import numpy as np


class HeadingHold:
    """The heading hold of :class:`~.footfall_planner.FootfallPlanner` (a part of it: it works
    on the planner's own state)."""

    @property
    def turn(self):
        """float: the turn per step of the last plan (rad)."""
        return self._turn

    def _hold_heading(self, heading, integrate=True):
        """PI heading hold: the turn per step for a heading error (rad); ``integrate`` adds
        it to the sum (once per photograph)."""
        cfg = self.config
        if cfg.max_turn_rad <= 0 or heading is None:
            return self._turn
        limit = cfg.max_turn_rad
        if cfg.heading_integral_gain > 0 and integrate:
            # Anti-windup: the sum alone never asks for more than the largest turn.
            bound = limit / cfg.heading_integral_gain
            self._heading_sum = float(np.clip(self._heading_sum + heading, -bound, bound))
        turn = -(cfg.heading_gain * heading + cfg.heading_integral_gain * self._heading_sum)
        return float(np.clip(turn, -limit, limit))
