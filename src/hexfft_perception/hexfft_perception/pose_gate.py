"""Which camera frames were taken in the pose the bird's-eye calibration was made in.

Pure (no rclpy). The calibration holds for the photograph posture only: a frame taken while
the robot walks, or before its joints have settled in the posture, is seen from another camera
pose, and its bird's-eye view (so its period) is wrong. :class:`PoseGate` learns the posture's
intervals from the CPG's ``gait_state`` (the time each state arrived) and, optionally, when the
measured joints reached the commanded posture (``joint_states`` against ``joint_commands``),
and answers for a frame stamp whether its pose is known. Times are robot time in seconds (the
node's clock, simulated under ``use_sim_time``), the same clock as the frame stamps.
"""

from __future__ import annotations

import collections
import dataclasses
import math

__all__ = ['PHOTOGRAPH_STATE', 'GateConfig', 'PoseGate', 'REASONS']

PHOTOGRAPH_STATE = 'photograph'
"""The ``gait_state`` of the CPG node while it holds the photograph posture."""

REASONS = ('no_gait_state', 'not_in_posture', 'settling', 'joints_not_settled',
           'gait_state_refused')
"""Why :meth:`PoseGate.check` refuses a frame (``''`` when it accepts it)."""


@dataclasses.dataclass(frozen=True)
class GateConfig:
    """Settings of :class:`PoseGate`.

    Attributes
    ----------
    settle_time_s : float
        Frames stamped less than this after the posture was reported are refused (s).
    posture_tolerance_rad : float
        With joint feedback, frames count only from the first joint measurement (in the posture)
        in which every joint is within this of its command; 0 ignores the joints.
    history : int
        Posture intervals remembered (a frame may be processed after the robot moved on).
    """

    settle_time_s: float = 0.19
    posture_tolerance_rad: float = 0.01
    history: int = 8

    def __post_init__(self):
        for name in ('settle_time_s', 'posture_tolerance_rad'):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value < 0:
                raise ValueError(f'{name} must be a finite number >= 0, got {value!r}')
            object.__setattr__(self, name, value)
        if int(self.history) != self.history or self.history < 1:
            raise ValueError(f'history must be a positive integer, got {self.history!r}')


class PoseGate:
    """Photograph-posture intervals, and whether a frame stamp lies in a settled one.

    Parameters
    ----------
    config : GateConfig, optional
    """

    def __init__(self, config=None):
        self.config = GateConfig() if config is None else config
        if not isinstance(self.config, GateConfig):
            raise ValueError('config must be a GateConfig')
        # Each interval: [start_s, end_s or None, joints settled at (s) or None].
        self._intervals = collections.deque(maxlen=self.config.history)
        self._state = None
        self._refused_since = None

    @property
    def state(self):
        """The last ``gait_state`` seen (None before the first)."""
        return self._state

    def on_gait_state(self, state, now_s):
        """The CPG's ``gait_state`` arrived at ``now_s`` (s)."""
        state = str(state)
        in_posture = bool(self._intervals) and self._intervals[-1][1] is None
        if state == PHOTOGRAPH_STATE and not in_posture:
            self._intervals.append([float(now_s), None, None])
        elif state != PHOTOGRAPH_STATE and in_posture:
            self._intervals[-1][1] = float(now_s)
        self._state = state
        self._refused_since = None

    def on_gait_state_refused(self, now_s):
        """A ``gait_state`` was refused at ``now_s`` (s): it came while another publisher
        shared the topic (:mod:`hexfft_interfaces.command_sources`), so from then on the
        posture is not known. An open posture interval ends there; frames stamped later are
        refused (``gait_state_refused``) until the owner's next accepted ``gait_state``."""
        if self._intervals and self._intervals[-1][1] is None:
            self._intervals[-1][1] = float(now_s)
        if self._refused_since is None:
            self._refused_since = float(now_s)

    def on_posture_error(self, error_rad, stamp_s):
        """Largest |measured - commanded| joint angle (rad) of a measurement stamped
        ``stamp_s``; the first one within tolerance in the current posture settles it."""
        if not self._intervals or self.config.posture_tolerance_rad <= 0:
            return
        current = self._intervals[-1]
        if current[2] is None and stamp_s >= current[0] and (
                current[1] is None or stamp_s < current[1]) and math.isfinite(error_rad) and \
                error_rad <= self.config.posture_tolerance_rad:
            current[2] = float(stamp_s)

    def posture_of(self, stamp_s):
        """Start (s) of the photograph posture the stamp lies in (None: in none known): a
        key for the camera pose a frame was taken from."""
        for start, end, _ in reversed(self._intervals):
            if start <= stamp_s and (end is None or stamp_s < end):
                return start
        return None

    def check(self, stamp_s, joints_expected=False):
        """Whether a frame stamped ``stamp_s`` shows the calibrated pose.

        Parameters
        ----------
        stamp_s : float
            The frame's stamp (s).
        joints_expected : bool
            Whether joint feedback is available (then the joints must have settled too, when
            ``posture_tolerance_rad`` > 0).

        Returns
        -------
        str
            ``''`` when the pose is known, else one of :data:`REASONS`.
        """
        if self._refused_since is not None and stamp_s >= self._refused_since:
            return 'gait_state_refused'
        if self._state is None:
            return 'no_gait_state'
        need_joints = joints_expected and self.config.posture_tolerance_rad > 0
        for start, end, settled in reversed(self._intervals):
            if stamp_s < start:
                continue
            if end is not None and stamp_s >= end:
                return 'not_in_posture'
            if stamp_s < start + self.config.settle_time_s:
                return 'settling'
            if need_joints and (settled is None or stamp_s < settled):
                return 'joints_not_settled'
            return ''
        return 'not_in_posture'
