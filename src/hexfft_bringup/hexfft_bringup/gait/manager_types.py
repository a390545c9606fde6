"""The gait manager's vocabulary: its configuration (:class:`ManagerConfig`), its phases
(:class:`Phase`), what it is fed (:class:`Estimate`) and what it asks the node to publish
(:class:`Action`). The state machine itself is :mod:`.gait_manager` (pure, no rclpy).
"""

import dataclasses
import enum
import math


def state_line_phase(line):
    """The :class:`Phase` a ``gait_state`` line (``'<phase>: <reason>'``) reports.

    Raises
    ------
    ValueError
        For a line that does not start with a phase.
    """
    return Phase(str(line).split(':', 1)[0])


class Phase(enum.StrEnum):
    """States of the gait manager."""

    WAIT_READY = 'wait_ready'
    PHOTOGRAPH = 'photograph'
    ESTIMATE = 'estimate'
    RETURN = 'return'
    PLAN = 'plan'
    COMMIT = 'commit'
    WALK = 'walk'
    DONE = 'done'
    STOPPED = 'stopped'



@dataclasses.dataclass(frozen=True)
class Action:
    """Something the node must publish.

    Attributes
    ----------
    kind : str
        ``'gait_command'`` (value: str), ``'step_length'`` (value: float, m),
        ``'stroke_offsets'`` (value: list of 6 float, m), ``'turn'`` (value: float, rad of
        yaw per step) or ``'state'`` (value: str, the manager's state line).
    value : object
    """

    kind: str
    value: object



@dataclasses.dataclass(frozen=True)
class Estimate:
    """One perception estimate, from the frame stamped ``stamp_s`` (robot time, s)."""

    period_m: float
    spacing_m: float
    confidence: float
    stamp_s: float



@dataclasses.dataclass(frozen=True)
class ManagerConfig:
    """Parameters of :class:`GaitManager` (robot-time seconds, metres).

    Attributes
    ----------
    steps_per_photograph : int
        Gait cycles walked between photographs (the paper: 1).
    total_steps : int
        Steps to walk before DONE; 0 walks until stopped.
    settle_time_s : float
        Frames stamped less than this after the posture was reached are ignored.
    posture_tolerance_rad : float
        Frames count only from the first joint measurement, after the CPG reports the posture
        reached, in which every measured joint is within this of its command
        (:meth:`GaitManager.on_posture_error`): the CPG reports its commanded posture, and a
        lagging robot or link can still be on its way. 0: the settle time alone (a robot
        without joint feedback).
    estimate_timeout_s : float
        Longest wait for enough good estimates.
    min_estimates : int
        Estimates whose median is taken.
    known_period_estimates : int
        Estimates enough once a period is accepted, when every one of them lies within
        ``known_period_tolerance_m`` of it (the field has not changed: the accepted period,
        itself a median, is the other vote); otherwise ``min_estimates`` are collected as on a
        new field. Equal to ``min_estimates``: always as many.
    known_period_tolerance_m : float
    min_confidence : float
        Estimates below this confidence are ignored (and counted).
    max_estimate_spread_m : float
        The collected estimates must agree within this range (max - min).
    change_threshold_m : float
        A period further than this from the last accepted one is a sudden change and is
        confirmed by a second batch.
    feasible_period_m : tuple of float
        (min, max) periods the robot can walk; outside, it stops before the holes.
    camera_timeout_s, robot_timeout_s : float
        Silence after which the camera or the robot is considered lost.
    transition_timeout_s : float
        Longest wait for the CPG to reach a commanded posture or finish a walk, per step.
    open_loop_step_m : float or None
        When set, the paper's open-loop baseline: this fixed step, no photographs, no estimates.
    command_settle_s : float
        Delay between sending the step length and offsets and sending ``walk`` when
        ``confirm_stroke`` is False.
    confirm_stroke : bool
        Send ``walk`` only once the CPG reports (:meth:`GaitManager.on_stroke_applied`) the
        planned step length, offsets and turn in effect: topics are not ordered against each
        other, and the first tripod takes its stroke as it lifts, at once. A delay is no
        guarantee: robot time can jump while a busy process catches up.
    stroke_timeout_s : float
        Longest wait for that report; then the robot stops.
    return_while_planning : bool
        Send ``hold`` as soon as the estimate is accepted, so the body returns to the pause
        while the planner works; for a CPG that does not walk straight out of the photograph
        posture (``walk_from_photograph`` false). False: the robot keeps the posture until
        ``walk``, and the CPG levels the body during the step.
    """

    steps_per_photograph: int = 1
    total_steps: int = 0
    settle_time_s: float = 0.07
    posture_tolerance_rad: float = 0.01
    estimate_timeout_s: float = 1.5
    min_estimates: int = 2
    known_period_estimates: int = 1
    known_period_tolerance_m: float = 0.001
    min_confidence: float = 0.5
    max_estimate_spread_m: float = 0.003
    change_threshold_m: float = 0.004
    feasible_period_m: tuple = (0.09, 0.13)
    camera_timeout_s: float = 0.5
    robot_timeout_s: float = 0.5
    transition_timeout_s: float = 5.0
    open_loop_step_m: float | None = None
    command_settle_s: float = 0.05
    return_while_planning: bool = False
    confirm_stroke: bool = True
    stroke_timeout_s: float = 1.0

    def __post_init__(self):
        positive = ('settle_time_s', 'estimate_timeout_s', 'max_estimate_spread_m',
                    'change_threshold_m', 'camera_timeout_s', 'robot_timeout_s',
                    'transition_timeout_s', 'command_settle_s', 'stroke_timeout_s',
                    'known_period_tolerance_m')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        if int(self.steps_per_photograph) != self.steps_per_photograph or \
                self.steps_per_photograph < 1:
            raise ValueError('steps_per_photograph must be a positive integer, got '
                             f'{self.steps_per_photograph!r}')
        if int(self.total_steps) != self.total_steps or self.total_steps < 0:
            raise ValueError(f'total_steps must be an integer >= 0, got {self.total_steps!r}')
        if int(self.min_estimates) != self.min_estimates or self.min_estimates < 1:
            raise ValueError(f'min_estimates must be an integer >= 1, got {self.min_estimates!r}')
        if int(self.known_period_estimates) != self.known_period_estimates or \
                not 1 <= self.known_period_estimates <= self.min_estimates:
            raise ValueError('known_period_estimates must be an integer in [1, min_estimates], '
                             f'got {self.known_period_estimates!r}')
        if not (isinstance(self.posture_tolerance_rad, (int, float)) and
                math.isfinite(self.posture_tolerance_rad) and self.posture_tolerance_rad >= 0):
            raise ValueError('posture_tolerance_rad must be a number >= 0 (0: no joint check), '
                             f'got {self.posture_tolerance_rad!r}')
        if not (0.0 <= self.min_confidence <= 1.0):
            raise ValueError(f'min_confidence must be in [0, 1], got {self.min_confidence!r}')
        if self.open_loop_step_m is not None and not (
                math.isfinite(self.open_loop_step_m) and self.open_loop_step_m > 0):
            raise ValueError(f'open_loop_step_m must be positive, got {self.open_loop_step_m!r}')
        low, high = self.feasible_period_m
        if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
            raise ValueError(f'feasible_period_m must be (min, max) with 0 < min < max, got '
                             f'{self.feasible_period_m!r}')

