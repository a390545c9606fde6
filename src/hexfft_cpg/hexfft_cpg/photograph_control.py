"""The photograph posture in the gait controller: entering, holding and leaving it, and
walking out of it (pure, no rclpy).

The posture itself (the body pitched with every foot fixed, full 3-joint IK) is
:class:`hexfft_cpg.posture.PhotographPosture`; :class:`PhotographControl` is the part of
:class:`~hexfft_cpg.controller.GaitController` that takes it from the ready posture or a pause,
checks ahead whether a walk can start from it (``walk_from_photograph``), and blends the body
back to level during that walk's first ``photograph_time``.
"""

import math

import numpy as np

from .gait_states import (
    FROM_PHOTOGRAPH,
    PAUSED,
    PHOTOGRAPH,
    READY,
    STANDING,
    TO_PHOTOGRAPH,
    WALKING,
)
from .posture import min_jerk


class PhotographControl:
    """The photograph posture of :class:`~hexfft_cpg.controller.GaitController` (a part of it:
    it works on the controller's own state)."""

    def check_photograph_from_pause(self, step_length, offsets, explain=True):
        """Raise ValueError unless the photograph posture can be taken from the pause that
        ``walk`` with this step length and these offsets ends in (feet at the ends of their
        strokes reach less far than at mid-stroke; an infeasible pause makes the controller
        step to the ready posture first, with touchdowns nobody planned).

        Parameters
        ----------
        step_length : float
        offsets : array_like, shape (6,)
        explain : bool
            Give the largest feasible pitch in the message (costs about 20 more checks).
        """
        twin = self._clone()
        twin._reset_to_pause(float(step_length), tuple(np.asarray(offsets, dtype=float)))
        self._photograph_posture(twin.q, explain=explain)

    def _enter_photograph(self):
        if self.pose == READY:
            posture = self.ready_photograph
        else:
            try:
                posture = self._photograph_posture(self.q)
            except ValueError as exc:
                # Feet at the ends of their strokes reach less far than mid-stroke feet: step
                # to the ready posture (body still, no foot slides) and photograph from there.
                self.photograph_fallbacks += 1
                self.last_error = (f'photograph from the paused pose infeasible, stepped to the '
                                   f'ready posture first: {exc}')
                self._start_exit()
                self._script['then'] = TO_PHOTOGRAPH
                return
        self.photograph = posture
        self.state_name = TO_PHOTOGRAPH
        self._photo_elapsed = 0.0
        self._photo_direction = 1.0
        self._photo_via_approach = False
        self._leave_when_reached = None
        self._after_photograph = None

    def _can_walk_from_photograph(self):
        """Whether the step can start from the photograph posture (see ``walk_from_photograph``):
        the blend is ticked once on a copy, and every tick must keep the joints within their
        limits. The answer of :meth:`walk_from_photograph_check`, when it was made for this
        posture and stroke, is used instead of ticking again."""
        key = self._photograph_walk_key()
        if key is None:
            return False
        if self._blend_answer is not None and self._blend_answer[0] == key:
            feasible = self._blend_answer[1]
        else:
            feasible = self.blend_feasible(self._clone())
        if feasible:
            return True
        self.blend_fallbacks += 1
        self.last_error = ('walk from the photograph posture infeasible (joint limits), '
                           'returned to the pause first')
        return False

    def walk_from_photograph_check(self):
        """What :meth:`blend_feasible` needs to say, ahead of ``walk``, whether the step can
        start from this photograph posture with the stroke requested now: the ticks of the
        blend (about 12 ms) then need not run inside the command, which holds up the tick
        that follows it.

        Returns
        -------
        (key, GaitController) or None
            A key for :meth:`record_walk_from_photograph` and a copy of this controller to
            pass to :meth:`blend_feasible` (it may run in another thread); None when the
            controller is not in a photograph posture taken from a pause, or
            ``walk_from_photograph`` is off.
        """
        key = self._photograph_walk_key()
        return None if key is None else (key, self._clone())

    def _photograph_walk_key(self):
        """The posture and stroke a blend check answers for (None: no blend from here)."""
        if not self.config.walk_from_photograph or self.pose != PAUSED or \
                self._cpg_state is None or self.state_name != PHOTOGRAPH:
            return None
        return (self._photograph_serial, id(self.config), self.step_length, self.turn_per_step,
                self.a.tobytes(), self.stroke_offsets.tobytes())

    @staticmethod
    def blend_feasible(twin):
        """Tick the blend out of the photograph posture on ``twin`` (a copy from
        :meth:`walk_from_photograph_check`, which this changes): True when every tick keeps
        the joints within their limits."""
        twin._steps_left = None  # the blend ends long before the first pause (a step is a cycle)
        twin._blend_elapsed = 0.0
        twin._resume_cpg()
        before = twin.blend_fallbacks  # the copy carries this controller's count
        for _ in range(math.ceil(twin.config.photograph_time / twin.dt) + 2):
            twin.tick()
            if twin.blend_fallbacks > before:
                return False
            if twin._blend_elapsed is None or twin.state_name != WALKING:
                return True
        return False

    @property
    def walk_from_photograph_known(self):
        """bool: the answer of a check made ahead is held for this posture and stroke."""
        key = self._photograph_walk_key()
        return key is not None and self._blend_answer is not None and \
            self._blend_answer[0] == key

    def record_walk_from_photograph(self, key, feasible):
        """Keep the answer of :meth:`blend_feasible` for the next ``walk``, if the posture and
        the stroke are still those of ``key``."""
        if key is not None and key == self._photograph_walk_key():
            self._blend_answer = (key, bool(feasible))

    def _blend_from_photograph(self, q):
        """Joints ``q`` of the level walk, with the body still a fraction of the way to the
        photograph posture: the same feet in the world, the body pitched by a min-jerk blend
        from the posture to level over ``photograph_time``."""
        duration = self.config.photograph_time
        self._blend_elapsed = min(self._blend_elapsed + self.dt, duration)
        if self._blend_elapsed >= duration - 1e-12:
            self._blend_elapsed = None
            return q
        fraction = 1.0 - float(min_jerk(self._blend_elapsed / duration))
        posture = self.photograph
        feet = posture.ready_pose.to_footprint(self.model.forward_kinematics(q))
        solution = self.model.inverse_kinematics(posture.pose_at(fraction).to_body(feet))
        if not solution.ok:  # only on a copy: _can_walk_from_photograph checks it first
            self.blend_fallbacks += 1
            self._blend_elapsed = None
            return q
        return solution.q

    def _entry_time(self):
        """Duration (s) of the transition into the posture: ``photograph_time``, plus the
        approach's last move when the posture has one."""
        extra = self.config.photograph_approach_time if self.photograph.has_approach else 0.0
        return self.config.photograph_time + extra

    def _leave_photograph(self, then):
        duration = self.config.photograph_time
        if self.state_name == PHOTOGRAPH:
            self._photo_elapsed = 0.0
            self._photo_via_approach = False
        elif self._photo_elapsed > duration:
            # In the approach's last move: finish it (a fraction of a second), then leave, so
            # the return starts from the posture itself.
            self._leave_when_reached = (then,)
            return
        else:  # reverse mid-way: continue from the same fraction, on the path it came
            self._photo_elapsed = duration - self._photo_elapsed
            self._photo_via_approach = self.photograph.has_approach
        self.state_name = FROM_PHOTOGRAPH
        self._photo_direction = -1.0
        self._after_photograph = then

    def _tick_photograph(self):
        duration = self.config.photograph_time
        total = self._entry_time() if self._photo_direction > 0 else duration
        self._photo_elapsed = min(self._photo_elapsed + self.dt, total)
        if self._photo_direction > 0:
            if self._photo_elapsed <= duration:
                s = float(min_jerk(self._photo_elapsed / duration))
                q = self.photograph.entry_joints_at(s)
            else:  # the approach's last move: every joint to its target from one side
                a = float(min_jerk((self._photo_elapsed - duration) /
                                   self.config.photograph_approach_time))
                q = self.photograph.approach_joints_at(a)
        else:
            s = 1.0 - float(min_jerk(self._photo_elapsed / duration))
            q = (self.photograph.entry_joints_at(s) if self._photo_via_approach
                 else self.photograph.joints_at(s))
        if self._photo_elapsed >= total:
            if self._photo_direction > 0:
                self.state_name = PHOTOGRAPH
                self._photograph_serial += 1
                leave, self._leave_when_reached = self._leave_when_reached, None
                if leave is not None:
                    self._leave_photograph(leave[0])
            else:
                then, self._after_photograph = self._after_photograph, None
                self.state_name = STANDING
                self._photo_via_approach = False
                q = self.photograph.ready_q
                out = self._finish(q)
                if then == WALKING:
                    self._walk(self._steps_left)
                elif then == STANDING:
                    self._stand()
                elif then == TO_PHOTOGRAPH:
                    self._enter_photograph()
                return out
        return self._finish(q)

