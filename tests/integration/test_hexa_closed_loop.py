"""The closed loop through the HEXA bridge: ``run --robot hexa`` against the fake HEXA peer.

The whole graph (bridge, CPG, perception, gait manager) runs in this process on wall time, as
``python -m hexfft_bringup.run --robot hexa --hexa-url ... --calibration ...`` runs it; the
robot is the fake HEXA peer on 127.0.0.1 in a child process (as on a robot, its physics and
renderer do not share this interpreter), the fake robot's simulation and renderer behind the
WebSocket protocol. The calibration is the fake robot's own
(:func:`calibrate_fake_robot_camera`): the peer's camera is the fake robot's camera, started in
the same posture with the same noise. Footfalls are judged by the peer's simulation. The peer
and the graph run the ideal profile (``--plant ideal``): this is a test of the link; the
realistic plant's walk is tested in ``test_closed_loop_crossing``.
"""

import json
import math
import os
import time

import pytest
from rclpy.node import Node
from ros_helpers import wait_until

from hexfft_bringup.gait.manager_types import Phase
from hexfft_bringup.hexa.bridge import TOKEN_ENV, Secret
from hexfft_bringup.hexa.fake_peer import PeerConfig
from hexfft_bringup.run import Graph, parse_args
from hexfft_bringup.sim.calibration_loop import calibrate_fake_robot_camera
from hexfft_bringup.sim.fake_robot import FakeRobotConfig
from hexfft_bringup.sim.world import load_world_config
from hexfft_bringup.tools.fake_hexa_peer import FakeHexaPeerProcess
from hexfft_interfaces import GaitCommand, topics
from hexfft_interfaces.config import config_path
from hexfft_interfaces.footfalls import FOOTFALL_COLUMNS
from hexfft_interfaces.ros import create_publisher

pytestmark = pytest.mark.ros

STEPS = 8
"""About 0.77 m: eight holes of the paper's 9.5 cm field, a photograph before each step (the
README's 30-step command walks the whole field; the suite's time goes to the ROS-time runs)."""
TRUE_PERIOD_M = 0.095
IDEAL_WORLD = 'world_ideal.yaml'  # with config/plant_ideal.yaml's 20 ms servo


ROBOT_CLOCK_OFFSET_S = -3600.5
"""The fake robot's clock, an hour behind this machine's: the bridge must measure it (time_sync)
to stamp camera frames with their capture time, so the default settle time holds."""


PEER_ROBOT = FakeRobotConfig(servo_time_constant_s=0.02)
"""The peer's servos (the ideal plant's), which the calibration is also taken with."""


def _peer(token):
    """The fake HEXA on a free loopback port, standing in the model's standing posture (its
    default), away from the CPG's ready posture: the bridge's start-up move takes it there."""
    return FakeHexaPeerProcess(Secret(token), PeerConfig(clock_offset_s=ROBOT_CLOCK_OFFSET_S),
                               world_file=str(config_path(IDEAL_WORLD)),
                               robot_config=PEER_ROBOT).start()


@pytest.fixture(scope='module')
def closed_loop_run():
    """One closed-loop run of STEPS steps through the bridge (token from the environment)."""
    token = os.urandom(16).hex()
    saved = os.environ.get(TOKEN_ENV)
    os.environ[TOKEN_ENV] = token
    peer = _peer(token)
    try:
        calibration = calibrate_fake_robot_camera(world_file=config_path(IDEAL_WORLD),
                                                  robot_config=PEER_ROBOT)
        start = peer.snapshot()['summary']
        graph = Graph(parse_args(['--quiet', '--robot', 'hexa', '--plant', 'ideal',
                                  '--hexa-url', peer.url,
                                  '--calibration', str(calibration),
                                  '--steps', str(STEPS)])).start()
        try:
            finished = graph.wait(wall_timeout_s=240)
            manager = graph.manager
            result = {'finished': finished, 'phase': manager.phase, 'reason': manager.reason,
                      'steps_done': manager.steps_done,
                      'periods': list(manager.accepted_periods),
                      'steps': list(manager.step_lengths),
                      'bridge': graph.nodes['hexa_bridge'].status()}
        finally:
            result['summary'] = graph.finish()
        snapshot = peer.snapshot()
        result.update(peer=snapshot, start=start, violations=peer.violations,
                      footfalls=peer.footfalls())
    finally:
        peer.stop()
        if saved is None:
            os.environ.pop(TOKEN_ENV, None)
        else:
            os.environ[TOKEN_ENV] = saved
    feet = result['peer']['summary']
    print(f'\nclosed loop through the bridge: {result["steps_done"]} steps, periods '
          f'{[round(p, 5) for p in result["periods"]]}, steps '
          f'{[round(s, 4) for s in result["steps"]]}; peer: {feet["footfalls"]} footfalls, '
          f'{feet["footfalls_in_holes"]} in holes, body x {start["body_x_m"]:.3f} -> '
          f'{feet["body_x_m"]:.3f} m, {result["peer"]["counters"].get("joint_frames", 0)} '
          f'joint frames, {result["peer"]["counters"].get("camera_frames", 0)} camera frames, '
          f'least margin {min((r[6] for r in result["footfalls"]), default=math.nan) * 1e3:.1f}'
          f' mm; bridge: '
          f'{result["bridge"].get("camera_stamped_capture", 0)} frames stamped at capture, '
          f'clock offset {result["bridge"]["clock_offset_s"]} s; longest silence towards the '
          f'robot {result["peer"]["counters"].get("bridge_max_silence_ms")} ms '
          f'({result["peer"]["counters"].get("bridge_silences_over_100ms", 0)} over 100 ms); '
          f'joint frames at the robot {result["peer"]["joint_frame_timing"]}, the bridge got '
          f'{result["bridge"]["commands_received"]} commands and sent '
          f'{result["bridge"]["frames_sent"]} frames; feet recorded '
          f'{result["summary"].get("feet_records")}')
    return result


def test_the_closed_loop_runs_through_the_bridge(closed_loop_run):
    run = closed_loop_run
    world = load_world_config(config_path(IDEAL_WORLD)).world  # what the peer walks on
    assert world.segments[0].period_m == pytest.approx(TRUE_PERIOD_M)
    assert run['finished'], 'the gait manager did not finish within 240 s'
    assert run['phase'] is Phase.DONE, run['reason']
    assert run['steps_done'] == STEPS
    assert run['summary']['robot'] == 'hexa'
    assert len(run['periods']) == STEPS
    # Every photograph within 1 mm (measured: within 0.6 mm over 12 steps, 2 loaded cores).
    assert all(abs(period - TRUE_PERIOD_M) <= 1e-3 for period in run['periods']), run['periods']
    # The robot really walked: the peer's body moved about as far as the steps asked.
    walked = run['peer']['summary']['body_x_m'] - run['start']['body_x_m']
    assert walked == pytest.approx(sum(run['steps']), rel=0.3), (walked, run['steps'])
    assert run['peer']['summary']['footfalls'] >= 6 * STEPS
    # Every frame the bridge sent was valid for the skill (schema, sequence, ranges, rate).
    assert run['violations'] == 0, run['peer']['counters']
    assert run['peer']['counters']['sessions'] == 1
    # The bridge kept the robot's watchdog fed from the handshake on (its ticks run on the
    # link's own loop, not on an executor that spins only later), and the start-up move ran.
    assert run['peer']['counters'].get('held_watchdog', 0) == 0, run['peer']['counters']
    assert run['bridge']['robot_holds'] - run['bridge']['robot_holds_superseded'] <= \
        run['bridge']['holds_sent'], run['bridge']
    assert run['bridge']['resume_required'] is False
    # Frames were stamped with their capture time: the robot's clock offset was measured.
    bridge = run['bridge']
    assert bridge['time_sync'] and bridge['camera_stamped_capture'] > 0, bridge
    assert bridge.get('camera_stamp_implausible', 0) == 0, bridge
    assert abs(bridge['clock_offset_s'] - ROBOT_CLOCK_OFFSET_S) <= bridge['clock_error_bound_s']


def test_no_footfall_in_a_hole_through_the_bridge(closed_loop_run):
    run = closed_loop_run
    summary = run['peer']['summary']
    assert summary['footfalls'] > 0
    # On a failure, say which foot, where and when, beside what the gait manager did, so a
    # one-off in CI can be diagnosed from its log alone.
    in_holes = [dict(zip(FOOTFALL_COLUMNS, row, strict=True))
                for row in run['footfalls'] if row[5]]
    # A string: pytest shortens the repr of a dict message.
    assert summary['footfalls_in_holes'] == 0, json.dumps({
        'summary': summary, 'in_holes': in_holes, 'periods': run['periods'],
        'steps': run['steps'], 'phase': run['phase'].value, 'reason': run['reason'],
        'bridge': run['bridge'], 'peer_counters': run['peer']['counters'],
        'pauses': run['summary'].get('photograph_pauses_s'),
        'posture_settled_after': run['summary'].get('posture_settled_after_s'),
        'feet_records': run['summary'].get('feet_records')}, default=str)


def test_link_dropped_mid_walk_stops_and_resumes_only_on_command(tmp_path):
    token = os.urandom(16).hex()
    token_file = tmp_path / 'hexa-token'
    token_file.write_text(token + '\n')
    token_file.chmod(0o600)
    peer = _peer(token)
    try:
        graph = Graph(parse_args([
            '--quiet', '--robot', 'hexa', '--hexa-url', peer.url, '--hexa-token-file',
            str(token_file), '--calibration', str(calibrate_fake_robot_camera()),
            '--steps', '20'])).start()
        commander = None
        try:
            bridge = graph.nodes['hexa_bridge']
            manager = graph.manager
            assert wait_until(lambda: manager.phase is Phase.WALK and
                         manager.gait_state == 'walking', 60), manager.reason
            time.sleep(0.3)  # mid-stride
            frames_before = peer.snapshot()['counters']['joint_frames']
            peer.drop_link()
            # The link goes down, the gait manager stops, naming the link.
            assert graph.wait(wall_timeout_s=10), 'the gait manager did not stop'
            assert manager.phase is Phase.STOPPED
            assert 'link' in manager.reason, manager.reason
            # The bridge reconnects by itself, and holds the robot there: the link is up but
            # link_state says 'held' until a person's command.
            assert wait_until(lambda: bridge.link_state == 'held' and
                         bridge.status()['sessions'] == 2, 10), bridge.status()
            assert wait_until(lambda: peer.snapshot()['held'], 2)
            status = bridge.status()
            assert status['resume_required'] and status['mode'] == 'held', status
            # Nothing walks again by itself: commands keep coming from the CPG and are ignored,
            # no joint frame reaches the robot, the body stays put, the manager stays stopped.
            held = peer.snapshot()
            ignored = status['commands_ignored']
            time.sleep(2.0)
            later = peer.snapshot()
            assert later['held'], later['hold_reason']
            assert later['counters']['joint_frames'] == held['counters']['joint_frames']
            assert abs(later['summary']['body_x_m'] - held['summary']['body_x_m']) < 1e-3
            assert bridge.status()['commands_ignored'] > ignored
            assert manager.phase is Phase.STOPPED
            assert held['counters']['joint_frames'] >= frames_before
            # A command resumes: the next joint commands reach the robot again.
            commander = Node('hexa_test_commander', context=graph.context)
            publisher = create_publisher(commander, topics.GAIT_COMMAND)
            assert wait_until(lambda: publisher.get_subscription_count() >= 2, 10)
            publisher.publish(topics.GAIT_COMMAND.msg_type(data=GaitCommand.STAND.value))
            assert wait_until(lambda: peer.snapshot()['counters']['joint_frames'] >
                         later['counters']['joint_frames'], 5), bridge.status()
            assert not bridge.status()['resume_required']
            assert wait_until(lambda: bridge.link_state == 'up', 2)
            assert peer.violations == 0, peer.snapshot()['counters']
        finally:
            if commander is not None:
                commander.destroy_node()
            graph.finish()
    finally:
        peer.stop()
