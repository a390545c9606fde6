"""Which joint angles the feet of a pause are recorded from (pure, no rclpy).

The CPG reports ``standing`` as it commands a pause; the robot's joint feedback lags that by
its servos and, through the HEXA bridge, by the link both ways (and the gait manager may read
its inputs late). The latest measurement at the report can show the step's last leg still in
its swing: through the bridge on a loaded machine it was up to 40 mm behind its touchdown, the
planner took that for where the foot stood and the next step put it in a hole (issue 25).

:class:`PauseFeet` finds the pause among the CPG's commands by their stamps (the first run of
still commands at or after the step's last move) and gives the first joint measurement stamped
after it that lies on it (within ``posture_tolerance_rad``). When no such measurement came
before the plan, the commanded pause stands in for it; when no pause is found at all, the plan
must not be made (:meth:`PauseFeet.for_plan` raises). A plan made ahead, right after the
report, is made from the commanded pause (:meth:`PauseFeet.commanded`); the measurement then
records the feet the plan itself is checked against. The gait manager node and the replay
(:mod:`hexfft_bringup.tools.replay_gait`) both use it, so a replay records the same feet.
"""

import collections
import math

import numpy as np

__all__ = ['PAUSE_SEARCH_AFTER_S', 'PAUSE_STILL_RAD', 'PauseFeet']

PAUSE_STILL_RAD = 1e-3
"""Largest joint change (rad) between two of the CPG's commands in a pause: walking, some joint
moves more than this in every tick (10 ms)."""

PAUSE_SEARCH_AFTER_S = 0.1
"""How long after the standing report (s) the pause is looked for among the commands: the
photograph posture starts only on the command sent at the report, and moves on within a few
ticks."""


class PauseFeet:
    """Finds the joint angles to record the feet of the latest pause from.

    Parameters
    ----------
    posture_tolerance_rad : float
        Largest |measured - commanded| joint angle (rad) of a measurement on the pause; 0: any
        measurement stamped ``settle_time_s`` after the pause counts.
    settle_time_s : float
        Used only with ``posture_tolerance_rad`` 0 (s).

    Attributes
    ----------
    records : collections.Counter
        How the feet of each pause were recorded: ``measured`` (a joint measurement on the
        pause), ``command`` (none came before the plan: the pause the CPG commanded); ``none``
        counts plans refused because neither was found.
    """

    def __init__(self, posture_tolerance_rad, settle_time_s):
        self.tolerance = float(posture_tolerance_rad)
        self.settle_time_s = float(settle_time_s)
        self.records = collections.Counter()
        self.pending = False           # the feet of the last standing report are not recorded
        self._standing_s = None        # robot time of the standing report (s)
        self._pause = None             # (stamp_s, q (6, 3) rad) of the pause, once found
        self._previous = None          # (stamp_s, positions, q_of) of the CPG's last command
        self._moves = collections.deque(maxlen=256)      # stamps of commands that moved
        self._still_runs = collections.deque(maxlen=16)  # (last move, start stamp, q_of)
        self._still_run_open = False

    def on_standing(self, now_s):
        """The CPG reported the robot standing at robot time ``now_s`` (s)."""
        self._standing_s = float(now_s)
        self.pending = True
        self._pause = None

    def on_command(self, stamp_s, positions, q_of):
        """One of the CPG's joint commands.

        Parameters
        ----------
        stamp_s : float
            Its stamp (s).
        positions : sequence of float
            Its joint angles in the message's own order (rad), compared with the previous
            command's.
        q_of : callable
            ``q_of() -> numpy.ndarray`` (6, 3) rad in canonical order; called only for the
            command that begins the pause (it may raise ValueError for a bad message).
        """
        position = tuple(positions)
        previous = self._previous
        self._previous = (float(stamp_s), position, q_of)
        if previous is None or len(position) != len(previous[1]):
            return
        if max(abs(a - b) for a, b in zip(position, previous[1], strict=True)) > \
                PAUSE_STILL_RAD:
            self._moves.append(float(stamp_s))
            self._still_run_open = False
        elif not self._still_run_open:
            last_move = self._moves[-1] if self._moves else -math.inf
            self._still_runs.append((last_move, previous[0], previous[2]))
            self._still_run_open = True

    def pause(self):
        """``(stamp_s, q)`` of the pause the CPG commanded at the last standing report, or
        None while it is not among the commands seen yet.

        The pause is the first command of the first run of still commands (the next command
        repeats it to within :data:`PAUSE_STILL_RAD`) that begins at or after the step's last
        move stamped up to the report and at most :data:`PAUSE_SEARCH_AFTER_S` after the report
        (the CPG reports the tick it computes and publishes it with the next). Stamps, not the
        order of reading: the commands may be read late.
        """
        if self._pause is not None or self._standing_s is None:
            return self._pause
        last_move = max((t for t in self._moves if t <= self._standing_s), default=-math.inf)
        for _move_s, start_s, q_of in self._still_runs:
            if last_move <= start_s <= self._standing_s + PAUSE_SEARCH_AFTER_S:
                try:
                    self._pause = (start_s, np.asarray(q_of(), dtype=float))
                except ValueError:
                    return None
                return self._pause
        return None

    def on_measurement(self, q, stamp_s):
        """Measured joints ``q`` (6, 3) rad stamped ``stamp_s`` (s): returns ``q`` when the
        feet are to be recorded from it (it lies on the pending pause), else None."""
        if not self.pending:
            return None
        pause = self.pause()
        if pause is None or stamp_s < pause[0]:
            return None
        if self.tolerance > 0:
            ok = float(np.max(np.abs(np.asarray(q) - pause[1]))) <= self.tolerance
        else:
            ok = stamp_s >= pause[0] + self.settle_time_s
        if not ok:
            return None
        self.pending = False
        self.records['measured'] += 1
        return q

    def for_plan(self):
        """Before a plan: the joints to record the feet from when they are still pending (the
        pause the CPG commanded; the robot then stands on it or on the photograph posture the
        CPG commands from it), else None.

        Raises
        ------
        ValueError
            When no pause is found among the CPG's commands: the latest measurement may show
            the photograph posture or the step, not the feet of the pause, so no plan is made
            from it (the message says what the search saw).
        """
        if not self.pending:
            return None
        pause = self.pause()
        if pause is None:
            self.records['none'] += 1
            raise ValueError('the feet of the pause are not known: no joint measurement on it '
                             "and no pause among the CPG's joint commands ("
                             + self.describe() + ')')
        self.pending = False
        self.records['command'] += 1
        return pause[1]

    def commanded(self):
        """The pause the CPG commanded (6, 3) rad, for a plan made ahead while the feet still
        wait for a measurement on it (they stay pending: the measurement, or :meth:`for_plan`,
        records them later).

        Raises
        ------
        ValueError
            When no pause is found among the CPG's commands yet.
        """
        pause = self.pause()
        if pause is None:
            raise ValueError('no pause among the CPG\'s joint commands yet ('
                             + self.describe() + ')')
        return pause[1]

    def describe(self):
        """What the pause search saw, relative to the standing report."""
        t0 = self._standing_s if self._standing_s is not None else math.nan
        moves = [t for t in self._moves if t <= t0]
        last = f'{(moves[-1] - t0) * 1e3:+.0f} ms' if moves else 'none'
        runs = ', '.join(f'{(start - t0) * 1e3:+.0f}' for _, start, _ in self._still_runs)
        latest = f'{(self._previous[0] - t0) * 1e3:+.0f} ms' if self._previous else 'none'
        return (f'last move {last}, still runs from [{runs}] ms, latest command {latest} '
                f'from the report')
