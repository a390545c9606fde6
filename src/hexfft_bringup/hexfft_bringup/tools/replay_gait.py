"""``python -m hexfft_bringup.tools.replay_gait DIR``: a recording's gait decisions, replayed.

``DIR`` is a rosbag2 recording of ``python -m hexfft_bringup.run --record DIR``. The inputs the
gait manager node subscribes to (``gait_state``, ``step_count``, ``cpg/status``,
``hole_period``, ``hole_spacing``, ``hole_period/confidence``, ``holes``, ``joint_states``,
``joint_commands``, ``camera/camera_info``, ``robot/link_state``) are fed, in recorded order
and at their recorded receive times, to the pure :class:`~hexfft_bringup.gait.gait_manager.
GaitManager` with a planner built as ``gait_manager_node`` builds it, from the node's
parameters the recording keeps (``DIR/gait_manager_parameters.yaml``, or ``--params FILE``).
Its decisions (``gait_command``, the accepted period of each ``gait_manager/state`` line
``plan: period X m``, ``step_length``, ``step_turn``, ``stroke_offsets``) are printed beside
the recorded ones, in order; exit status 0 when the gait commands are the same and the
periods, step lengths and turns agree within the tolerances (the offsets too with
``--offset-tolerance-mm``), 1 otherwise, 2 for bad input. The replayed manager is told that the
CPG applied its own latest stroke whenever the recorded CPG reports the live one.

What the replay cannot reproduce, because it depends on timing in the live graph:

- the stroke offsets: the planner puts them on a 0.5 mm grid from the holes of the latest
  settled frame the node had when it accepted an estimate (its four perception callbacks run
  in the order DDS delivers them; the replay takes one frame's holes, spacing and confidence
  before its period) and, in a pause planned ahead, from the alternatives for shifted hole
  maps the planning process had made by then (the replay makes all of them). Printed and
  counted, not required by default;
- the update instants: the node updates at ``update_rate_hz`` and at once on ``gait_state``,
  ``cpg/status`` and ``hole_period``; the replay does the same on the recorded clock, whose
  receive times can be a clock tick later than the node's, so a decision may fall a tick
  from the recorded one (times are printed, not compared), and a frame stamped right at
  ``settle_time_s`` after the posture may count live but not here (the replay then waits for
  a later estimate, and reports what it missed);
- the wait for the planning process to start: the replay's planner is ready from the update
  before the recorded first photograph.

Everything else a decision depends on (the estimates, the holes, the feet from the recorded
joints and commands by the node's own rule, :mod:`hexfft_bringup.gait.pause_feet`, the
planner's carried map) is the recording's.
"""

import argparse
import dataclasses
import json
import math
import pathlib
import re
import sys

import numpy as np
import yaml

from hexfft_bringup.gait.gait_manager import STROKE_MATCH_M, STROKE_MATCH_RAD, GaitManager
from hexfft_bringup.gait.gait_manager_parameters import SCHEMA
from hexfft_bringup.gait.hole_map import HolesObservation
from hexfft_bringup.gait.manager_types import Estimate, Phase
from hexfft_bringup.gait.pause_feet import PauseFeet
from hexfft_bringup.gait.step_planning import build_planner, build_twin, manager_config
from hexfft_interfaces import topics
from hexfft_interfaces.holes import pose_array_to_holes
from hexfft_interfaces.joints import array_from_joint_state
from hexfft_interfaces.stamps import stamp_to_seconds

INPUTS = {
    topics.GAIT_STATE.name: 'gait_state', topics.STEP_COUNT.name: 'step_count',
    topics.CPG_STATUS.name: 'cpg_status', topics.HOLE_PERIOD.name: 'period',
    topics.HOLE_SPACING.name: 'spacing', topics.HOLE_CONFIDENCE.name: 'confidence',
    topics.HOLES.name: 'holes', topics.JOINT_STATES.name: 'joint_states',
    topics.JOINT_COMMANDS.name: 'joint_commands', topics.CAMERA_INFO.name: 'camera_info',
    topics.LINK_STATE.name: 'link_state',
}
"""Recorded topic -> the gait manager node's input it feeds."""
OUTPUTS = {
    topics.STEP_LENGTH.name: 'step_length', topics.STROKE_OFFSETS.name: 'stroke_offsets',
    topics.STEP_TURN.name: 'turn', topics.GAIT_COMMAND.name: 'gait_command',
    topics.GAIT_MANAGER_STATE.name: 'state',
}
"""Recorded topic -> the kind of :class:`~hexfft_bringup.gait.manager_types.Action` it is."""
KINDS = ('gait_command', 'accepted_period', 'step_length', 'turn', 'stroke_offsets')
"""The decisions compared, in the order printed (``accepted_period`` from the state line
``plan: period X m; ...``, to its 0.1 mm)."""
ACCEPTED = re.compile(r'^plan: period ([0-9.]+) m')
STROKE_PARTS = {'step_length': 0, 'stroke_offsets': 1, 'turn': 2}
RCLPY_PARAMETERS = {'use_sim_time', 'start_type_description_service'}
"""Parameters every rclpy node declares, not the gait manager's."""
PERCEPTION_ORDER = {'holes': 0, 'spacing': 1, 'confidence': 2, 'period': 3}
"""The order one frame's results are taken in when they share a recorded time: the node pairs
a period with the holes, spacing and confidence that came before it, and sees a frame's
spacing and confidence first unless its callbacks run late (perception publishes holes,
period, spacing, confidence, on four topics)."""
WAKES = {'gait_state', 'cpg_status', 'period'}
"""Inputs on which the node updates at once rather than at its next tick."""


@dataclasses.dataclass
class Decision:
    """One published decision.

    Attributes
    ----------
    kind : str
        ``step_length``, ``stroke_offsets``, ``turn`` or ``gait_command``.
    value : float or tuple of float or str
        m, m (6,), rad per cycle, or the command text.
    time_s : float
        Robot time (s) it was published (recorded: received by the recorder).
    """

    kind: str
    value: object
    time_s: float


REPLAY_STROKE_TIMEOUT_S = 3600.0
"""How long the replayed manager waits for the recorded CPG to report its stroke (s)."""


class GaitReplay:
    """The gait manager node's input handling, fed with recorded messages (no rclpy).

    Parameters
    ----------
    parameters : dict
        The gait manager's validated parameters (:data:`SCHEMA`).

    ready_at_s : float, optional
        Robot time (s) from which the planner counts as started (the node's planning process
        says when it is ready; the recorded first photograph shows when that was). None:
        ready at once.
    """

    def __init__(self, parameters, ready_at_s=None):
        p = parameters
        twin = build_twin(p)
        # The recorded CPG reports the strokes of the live manager, whose plans took as long as
        # its planning process took (seconds for a first plan on a loaded machine), while the
        # replay plans at once: the replayed wait for a report is not the live one, so it is
        # not timed out (a stroke the CPG never took shows as a decision that differs).
        self.config = dataclasses.replace(manager_config(p, twin),
                                          stroke_timeout_s=REPLAY_STROKE_TIMEOUT_S)
        self.planning = build_planner(p, twin)
        self.ready_at_s = ready_at_s
        # The feet of a pause as the node records them (pause_feet), from the recorded
        # commands and joint measurements.
        self.pause_feet = PauseFeet(self.config.posture_tolerance_rad, self.config.settle_time_s)
        self._joints = None
        self.manager = GaitManager(
            self.config, self._plan, on_standing=self._on_standing,
            plan_ahead=self._plan_ahead if p['plan_ahead'] else None,
            planner_ready=None if ready_at_s is None else self._planner_ready,
            check_reports=False)  # the recorded CPG answered the live manager's commands
        self.period_s = 1.0 / float(p['update_rate_hz'])
        self.decisions = []
        self._latest = {'spacing': None, 'confidence': 1.0, 'holes': None, 'command': None}
        self._next_tick = None
        self._now = None
        # The latest stroke (step m, offsets, turn rad) the live manager and the replay sent.
        self._live_sent = [None, None, None]
        self._replay_sent = [None, None, None]
        self.substituted_reports = 0

    def _planner_ready(self):
        # Ready from the update before the recorded photograph: the live manager decided at
        # that instant, and an input arriving then (the CPG leaving standing) must not come
        # first.
        return self._now is not None and self._now >= self.ready_at_s - self.period_s

    def _on_standing(self):
        self.pause_feet.on_standing(self._now)

    def _record_feet(self, q):
        self.planning.set_joints(q)
        self.planning.record_feet()
        if self._joints is not None:
            self.planning.set_joints(self._joints)

    def _plan(self, period, spacing, holes, blind=False, hint=None):
        q = self.pause_feet.for_plan()
        if q is not None:
            self._record_feet(q)
        return self.planning.plan(period, spacing, holes, blind=blind, hint=hint)

    def _plan_ahead(self, period, spacing):
        if self.pause_feet.pending:
            self._record_feet(self.pause_feet.commanded())  # as the node does
        plan = self.planning.plan_ahead(period, spacing)
        self.planning.plan_alternates()  # all of them, as the planning process when idle
        return plan

    def _update(self, now):
        self._now = now
        for action in self.manager.update(now):
            decision = _decision(action.kind, action.value, now)
            if decision is not None:
                self.decisions.append(decision)
                if decision.kind in STROKE_PARTS:
                    self._replay_sent[STROKE_PARTS[decision.kind]] = decision.value

    def recorded_decision(self, decision):
        """A decision the live manager published (in recorded order with the inputs)."""
        if decision.kind in STROKE_PARTS:
            self._live_sent[STROKE_PARTS[decision.kind]] = decision.value

    def _applied(self, reported):
        """The stroke to tell the replayed manager the CPG applied.

        The recorded CPG applied the live manager's strokes. A report of the stroke the live
        manager sent last is a report that the CPG took the latest stroke it was sent: the
        replayed manager hears its own latest instead, so a plan that differs from the live one
        by a fraction of a millimetre is not taken for a CPG that refuses it.
        """
        live, mine = self._live_sent, self._replay_sent
        if live[0] is None or mine[0] is None or not _same_stroke(reported, live):
            return reported
        self.substituted_reports += 1
        return (mine[0], mine[1] if mine[1] is not None else reported[1],
                mine[2] if mine[2] is not None else reported[2])

    def advance(self, now):
        """Run the periodic updates due up to robot time ``now`` (s)."""
        if self._next_tick is None:
            self._start, self._next_tick = now, 0
        # Tick k at start + k / rate (no sum of periods drifting past a recorded time).
        while self._start + self._next_tick * self.period_s <= now + 1e-9:
            self._update(self._start + self._next_tick * self.period_s)
            self._next_tick += 1

    def feed(self, kind, msg, now):
        """One recorded input message (``kind`` from :data:`INPUTS`) received at ``now`` (s)."""
        self.advance(now)
        manager, latest = self.manager, self._latest
        if kind == 'gait_state':
            manager.on_gait_state(msg.data, now)
        elif kind == 'step_count':
            manager.on_step_count(msg.data, now)
        elif kind == 'camera_info':
            manager.on_camera_frame(now)
        elif kind == 'joint_commands':
            latest['command'] = msg
            self.pause_feet.on_command(stamp_to_seconds(msg.header.stamp), msg.position,
                                       lambda: array_from_joint_state(msg))
        elif kind == 'joint_states':
            self._on_joint_states(msg, now)
        elif kind == 'holes':
            centres, yaw = pose_array_to_holes(msg)
            latest['holes'] = HolesObservation(
                centres_x=centres[:, 0].copy(), stamp_s=stamp_to_seconds(msg.header.stamp),
                centres_y=centres[:, 1].copy(),
                line_yaw_rad=float(np.median(yaw)) if len(yaw) else None)
            manager.on_holes(latest['holes'])
        elif kind == 'spacing':
            latest['spacing'] = msg.data
        elif kind == 'confidence':
            latest['confidence'] = msg.data
        elif kind == 'period':
            if latest['holes'] is None:
                return
            spacing = latest['spacing']
            manager.on_estimate(Estimate(
                period_m=float(msg.data),
                spacing_m=float(spacing) if spacing is not None else float('nan'),
                confidence=float(latest['confidence']), stamp_s=latest['holes'].stamp_s))
        elif kind == 'cpg_status':
            try:
                status = json.loads(msg.data)
                reported = (float(status['step_length_m']),
                            tuple(float(o) for o in status['stroke_offsets_m']),
                            float(status['turn_rad']))
            except (TypeError, ValueError, KeyError):
                return
            manager.on_stroke_applied(*self._applied(reported), now)
        elif kind == 'link_state':
            manager.on_link_state(msg.data == 'up', now)
        if kind in WAKES:
            self._update(now)

    def _on_joint_states(self, msg, now):
        try:
            q = array_from_joint_state(msg)
        except ValueError:
            return
        self.manager.on_robot_alive(now)
        self._joints = q
        self.planning.set_joints(q)
        measured = self.pause_feet.on_measurement(q, stamp_to_seconds(msg.header.stamp) or now)
        if measured is not None:
            self._record_feet(measured)
        command = self._latest['command']
        if command is not None and self.manager.phase in (Phase.PHOTOGRAPH, Phase.ESTIMATE):
            try:
                error = float(np.max(np.abs(q - array_from_joint_state(command))))
            except ValueError:
                return
            self.manager.on_posture_error(error, stamp_to_seconds(msg.header.stamp) or now)


def _decision(kind, value, now):
    """The :class:`Decision` of a published action or recorded message (None: not one)."""
    if kind == 'state':
        match = ACCEPTED.match(str(value))
        return None if match is None else Decision('accepted_period', float(match[1]), now)
    if kind == 'stroke_offsets':
        return Decision(kind, tuple(float(v) for v in value), now)
    if kind == 'gait_command':
        return Decision(kind, str(value), now)
    if kind in STROKE_PARTS:
        return Decision(kind, float(value), now)
    return None


def _same_stroke(a, b):
    """Whether two strokes (step, offsets or None, turn or None) agree to the CPG's report."""
    if abs(a[0] - b[0]) > STROKE_MATCH_M:
        return False
    if a[1] is not None and b[1] is not None and \
            max(abs(x - y) for x, y in zip(a[1], b[1], strict=True)) > STROKE_MATCH_M:
        return False
    return a[2] is None or b[2] is None or abs(a[2] - b[2]) <= STROKE_MATCH_RAD


def _kind_of(topic, table):
    """The table's entry for a recorded (fully qualified, maybe namespaced) topic name."""
    for name, kind in table.items():
        if topic == '/' + name or topic.endswith('/' + name):
            return kind
    return None


def load_parameters(path):
    """The gait manager's validated parameters from a ``ros__parameters`` YAML file."""
    loaded = yaml.safe_load(pathlib.Path(path).read_text()) or {}
    values = next(iter(loaded.values()), {}).get('ros__parameters', {}) if loaded else {}
    return SCHEMA.validate({name: value for name, value in values.items()
                            if name not in RCLPY_PARAMETERS})


def replay(path, parameters_file=None):
    """Replay a recording (see the module docstring).

    Returns
    -------
    replayed, recorded : list of Decision
        In publication order.
    manager : GaitManager
        The replayed manager, for its ``accepted_periods`` and ``phase``.

    Raises
    ------
    ValueError
        For a recording without the gait manager's parameters or with bad ones.
    """
    from rosbags.highlevel import AnyReader

    path = pathlib.Path(path)
    parameters_file = pathlib.Path(parameters_file or path / 'gait_manager_parameters.yaml')
    if not parameters_file.is_file():
        raise ValueError(f'{parameters_file} is missing (give --params FILE with the gait '
                         "manager's ros__parameters for a recording without it)")
    parameters = load_parameters(parameters_file)
    messages, recorded = [], []
    with AnyReader([path]) as reader:
        inputs = {c.id: _kind_of(c.topic, INPUTS) for c in reader.connections}
        outputs = {c.id: _kind_of(c.topic, OUTPUTS) for c in reader.connections}
        connections = [c for c in reader.connections if inputs[c.id] or outputs[c.id]]
        for conn, t_ns, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, conn.msgtype)
            now = t_ns * 1e-9
            if inputs[conn.id]:
                messages.append((inputs[conn.id], msg, now))
                continue
            decision = _decision(outputs[conn.id], msg.data, now)
            if decision is not None:
                recorded.append(decision)
                messages.append(('recorded', decision, now))
    # The recorder stamps on receipt with the graph clock's resolution, so one frame's
    # results often share a time: take them in PERCEPTION_ORDER (a stable sort keeps the
    # recorded order otherwise).
    messages.sort(key=lambda m: (m[2], PERCEPTION_ORDER.get(m[0], 0)))
    ready_at = None
    if parameters['planning_process']:
        # The live manager took its first photograph once the planning process was ready.
        ready_at = next((d.time_s for d in recorded if d.kind == 'gait_command'), None)
    parameters['planning_process'] = False  # the replay plans in this process
    replay_ = GaitReplay(parameters, ready_at_s=ready_at)
    for kind, msg, now in messages:
        if kind == 'recorded':
            replay_.recorded_decision(msg)
        else:
            replay_.feed(kind, msg, now)
    if messages:
        replay_.advance(messages[-1][2] + replay_.period_s)
    return replay_.decisions, recorded, replay_.manager


@dataclasses.dataclass(frozen=True)
class Tolerances:
    """How close a replayed decision must be to the recorded one.

    Attributes
    ----------
    step_m : float
        Step length (m).
    offset_m : float or None
        Each stroke offset (m); None: offsets are printed and counted but do not decide the
        exit status. The planner chooses offsets on a 0.5 mm grid from the holes of the
        latest settled frame and, in a pause planned ahead, from the alternatives the
        planning process had made: both depend on timing in the live graph.
    turn_rad : float
        Turn per cycle (rad). The heading the turn holds is read from the hole lines of the
        frames the manager has when it plans, which also depends on timing in the live graph:
        replays of the recorded run differed from it by 0.011 deg.
    """

    step_m: float = 1e-5
    offset_m: float = None
    turn_rad: float = math.radians(0.05)
    period_m: float = 5e-5


def _agrees(kind, a, b, tolerances):
    if kind == 'gait_command':
        return a == b
    if kind == 'turn':
        return abs(a - b) <= tolerances.turn_rad
    if kind == 'stroke_offsets':
        limit = 5e-4 if tolerances.offset_m is None else tolerances.offset_m
        return len(a) == len(b) and max(abs(x - y) for x, y in zip(a, b, strict=True)) \
            <= limit + 1e-12
    if kind == 'accepted_period':
        return abs(a - b) <= tolerances.period_m + 1e-12
    return abs(a - b) <= tolerances.step_m


def compare(replayed, recorded, tolerances=Tolerances()):
    """Pair the decisions of each kind in order.

    Returns
    -------
    list of (kind, recorded Decision or None, replayed Decision or None, bool)
        One row per pair; the bool says whether they agree (a missing one never does; offsets
        without ``tolerances.offset_m`` against one step of the 0.5 mm grid).
    """
    rows = []
    for kind in KINDS:
        mine = [d for d in replayed if d.kind == kind]
        theirs = [d for d in recorded if d.kind == kind]
        for i in range(max(len(mine), len(theirs))):
            a = theirs[i] if i < len(theirs) else None
            b = mine[i] if i < len(mine) else None
            ok = a is not None and b is not None and _agrees(kind, a.value, b.value,
                                                             tolerances)
            rows.append((kind, a, b, ok))
    return rows


def _text(decision):
    if decision is None:
        return '(none)'
    value = decision.value
    if decision.kind == 'stroke_offsets':
        value = '[' + ' '.join(f'{v * 1e3:+.2f}' for v in value) + '] mm'
    elif decision.kind in ('step_length', 'accepted_period'):
        value = f'{value * 1e3:.3f} mm'
    elif decision.kind == 'turn':
        value = f'{math.degrees(value):+.4f} deg'
    return f'{decision.time_s:8.3f} s  {value}'


def main(argv=None):
    parser = argparse.ArgumentParser(
        prog='python -m hexfft_bringup.tools.replay_gait',
        description="Feed a recording's inputs to the gait manager and print its decisions "
                    'beside the recorded ones.')
    parser.add_argument('recording', help='rosbag2 directory (python -m hexfft_bringup.run '
                                          '--record DIR)')
    parser.add_argument('--params', help="gait_manager's ros__parameters YAML (default: "
                                          'DIR/gait_manager_parameters.yaml)')
    parser.add_argument('--tolerance-mm', type=float, default=0.01,
                        help='largest accepted step length difference (mm, default 0.01)')
    parser.add_argument('--offset-tolerance-mm', type=float, default=None,
                        help='require the stroke offsets to agree within this (mm; default: '
                             'print and count them only, see the module docstring)')
    parser.add_argument('--tolerance-deg', type=float, default=0.01,
                        help='largest accepted turn difference (deg, default 0.01)')
    args = parser.parse_args(argv)
    try:
        replayed, recorded, manager = replay(args.recording, args.params)
    except (ValueError, OSError) as exc:
        print(f'replay_gait: {exc}', file=sys.stderr)
        return 2
    offset_m = None if args.offset_tolerance_mm is None else args.offset_tolerance_mm * 1e-3
    tolerances = Tolerances(args.tolerance_mm * 1e-3, offset_m, math.radians(args.tolerance_deg))
    rows = compare(replayed, recorded, tolerances)
    print(f'{"decision":<15} {"recorded":<52} {"replayed":<52} agrees')
    for kind, a, b, ok in rows:
        print(f'{kind:<15} {_text(a):<52} {_text(b):<52} {"yes" if ok else "NO"}')
    periods = ', '.join(f'{p * 1e3:.4f}' for p in manager.accepted_periods) or 'none'
    required = [row for row in rows if row[0] != 'stroke_offsets' or offset_m is not None]
    bad = sum(1 for row in required if not row[3])
    print(f'replay_gait: accepted periods {periods} mm; manager ends {manager.phase.value}: '
          f'{manager.reason}')
    offsets = [row for row in rows if row[0] == 'stroke_offsets']
    print(f'replay_gait: {len(required) - bad} of {len(required)} decisions agree (step '
          f'{args.tolerance_mm:g} mm, turn {args.tolerance_deg:g} deg, period 0.05 mm); '
          f'stroke offsets {sum(row[3] for row in offsets)} of {len(offsets)} within '
          f'{0.5 if offset_m is None else args.offset_tolerance_mm:g} mm'
          f'{"" if offset_m is not None else " (not required)"}')
    return 0 if required and bad == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
