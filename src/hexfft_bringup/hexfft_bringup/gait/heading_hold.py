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

    def _walked_turn(self, turn):
        """Carry the heading to this pause after a step that turned by ``turn`` (rad)."""
        cfg = self.config
        # The heading at this pause as the turns walked leave it (the CPG walks 97-98 % of
        # a turn, but a step walks only part of its own and the rest of the last one: the
        # tripod standing at the pause strides its old stroke first). A plan made ahead or
        # blind then turns for what is left, not again for what the last photograph saw;
        # a photograph measures the heading anew.
        if self._heading is not None:
            self._heading += self._turn_pending + (1.0 - cfg.turn_carry) * turn
        self._turn_pending = cfg.turn_carry * turn

    def _step_turn(self, fresh, hints):
        """The turn per step (rad) the next step asks for: the heading hold's, from a fresh
        photograph (``fresh``) or carried on blind; with ``hints`` (plans made ahead) and a
        photograph, the first hint's turn (the stroke the CPG may already have)."""
        cfg = self.config
        # The heading once the turn still pending is walked: what this step's turn corrects.
        ahead = None if self._heading is None else self._heading + self._turn_pending
        if fresh:
            turn = self._hold_heading(ahead)
            if hints:
                turn = float(hints[0].turn_rad)  # the stroke made ahead, which the CPG may have
        else:
            # No photograph: the heading carried on from the last one, or straight.
            turn = self._hold_heading(ahead, integrate=False) if cfg.turn_when_blind else 0.0
        return turn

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
