"""Only frames taken in the settled photograph posture are measured and published."""

import json
import time

import numpy as np
import pytest

from hexfft_interfaces import topics
from hexfft_interfaces.image import numpy_to_image
from hexfft_interfaces.joints import joint_state_from_array
from hexfft_interfaces.ros import create_publisher, create_subscription
from hexfft_interfaces.stamps import seconds_to_stamp
from hexfft_perception import camera, render, scenes
from hexfft_perception.pose_gate import GateConfig, PoseGate


def test_gate_accepts_only_the_settled_posture_and_remembers_past_ones():
    gate = PoseGate(GateConfig(settle_time_s=0.1, posture_tolerance_rad=0.01))
    assert gate.check(5.0) == 'no_gait_state'
    gate.on_gait_state('walking', 1.0)
    assert gate.check(1.5) == 'not_in_posture'
    gate.on_gait_state('photograph', 2.0)
    assert gate.check(1.9) == 'not_in_posture'
    assert gate.check(2.05) == 'settling'
    assert gate.check(2.2) == ''
    # With joint feedback, the joints must reach the command first.
    gate.on_posture_error(0.05, 2.15)
    assert gate.check(2.2, joints_expected=True) == 'joints_not_settled'
    gate.on_posture_error(0.004, 2.3)
    assert gate.check(2.25, joints_expected=True) == 'joints_not_settled'
    assert gate.check(2.35, joints_expected=True) == ''
    gate.on_gait_state('photograph', 2.5)  # repeated: the same interval
    gate.on_gait_state('from_photograph', 3.0)
    # A frame processed late keeps the pose it was taken in.
    assert gate.check(2.9, joints_expected=True) == ''
    assert gate.check(3.0) == 'not_in_posture'
    gate.on_gait_state('walking', 3.2)
    gate.on_gait_state('photograph', 5.0)
    assert gate.check(5.2, joints_expected=True) == 'joints_not_settled'  # not this posture's
    assert gate.check(4.0) == 'not_in_posture'
    assert gate.check(2.9) == ''


def test_each_photograph_posture_is_its_own_camera_pose():
    gate = PoseGate(GateConfig(settle_time_s=0.1))
    gate.on_gait_state('photograph', 2.0)
    gate.on_gait_state('walking', 3.0)
    gate.on_gait_state('photograph', 4.0)
    assert gate.posture_of(2.5) == 2.0
    assert gate.posture_of(4.5) == 4.0
    assert gate.posture_of(3.5) is None and gate.posture_of(1.0) is None


def test_a_refused_gait_state_ends_the_known_posture_until_the_owner_speaks_again():
    gate = PoseGate(GateConfig(settle_time_s=0.1))
    gate.on_gait_state('photograph', 1.0)
    assert gate.check(1.5) == ''
    # A gait_state came while a second publisher shared the topic: the posture is unknown
    # from then on, also for later frames of the interval that was open.
    gate.on_gait_state_refused(2.0)
    assert gate.check(1.5) == ''  # taken before: its pose was known
    assert gate.check(2.5) == 'gait_state_refused'
    gate.on_gait_state_refused(3.0)
    assert gate.check(2.5) == 'gait_state_refused'
    gate.on_gait_state('photograph', 4.0)  # the owner alone again: a new interval
    assert gate.check(2.5) == 'not_in_posture'
    assert gate.check(4.05) == 'settling'
    assert gate.check(4.2) == ''


@pytest.mark.parametrize('bad', [dict(settle_time_s=-1), dict(posture_tolerance_rad=np.nan),
                                 dict(history=0)])
def test_bad_gate_config_raises(bad):
    with pytest.raises(ValueError):
        GateConfig(**bad)


PERIOD = 0.1037


@pytest.fixture(scope='module')
def calibration_file(tmp_path_factory):
    path = tmp_path_factory.mktemp('gate') / 'calibration.yaml'
    scenes.calibrate_in_the_loop().save(path)
    return str(path)


@pytest.fixture(scope='module')
def frame():
    field = render.HoleField(period=PERIOD, width=0.04, first_centre=0.16)
    return render.render(camera.DEFAULT_INTRINSICS, camera.DEFAULT_MOUNT.pose(),
                         render.Scene(objects=(field,)), scenes.HARD_EFFECTS, rng=5)


@pytest.mark.ros
def test_node_publishes_only_frames_from_the_settled_posture(ros_context, executor,
                                                             calibration_file, frame):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from ros_helpers import Collector, spin_until, wait_for_subscribers
    from std_msgs.msg import String

    from hexfft_perception.perception_node import PerceptionNode

    node = PerceptionNode(context=ros_context, parameter_overrides=[
        Parameter('calibration_file', value=calibration_file),
        Parameter('max_rate_hz', value=100.0), Parameter('pipeline_process', value=False),
        Parameter('settle_time_s', value=0.07), Parameter('posture_tolerance_rad', value=0.01)])
    client = Node('gate_test_client', context=ros_context)
    camera_pub = create_publisher(client, topics.CAMERA_IMAGE)
    state_pub = create_publisher(client, topics.GAIT_STATE)
    command_pub = create_publisher(client, topics.JOINT_COMMANDS)
    joints_pub = create_publisher(client, topics.JOINT_STATES)
    periods, holes, status = Collector(), Collector(), Collector()
    create_subscription(client, topics.HOLE_PERIOD, periods)
    create_subscription(client, topics.HOLES, holes)
    create_subscription(client, topics.PERCEPTION_STATUS, status)
    executor.add_node(node)
    executor.add_node(client)

    def now_s():
        return node.get_clock().now().nanoseconds * 1e-9

    def send(stamp_s, until, timeout_s=10.0):
        msg = numpy_to_image(frame, 'bgr8', stamp=seconds_to_stamp(stamp_s))
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            camera_pub.publish(msg)
            if spin_until(executor, until, timeout_s=0.1):
                return True
        return False

    def refused(reason):
        before = node.status()['not_published']['not_in_pose'][reason]
        return lambda: node.status()['not_published']['not_in_pose'][reason] > before

    try:
        for pub in (camera_pub, state_pub, command_pub, joints_pub):
            assert wait_for_subscribers(executor, pub, 1, timeout_s=5.0)
        # No gait_state yet: the pose is unknown, nothing is measured.
        assert send(now_s(), refused('no_gait_state'))
        state_pub.publish(String(data='walking'))
        assert spin_until(executor, lambda: node.status()['gait_state'] == 'walking')
        assert send(now_s(), refused('not_in_posture'))
        state_pub.publish(String(data='photograph'))
        assert spin_until(executor, lambda: node.status()['gait_state'] == 'photograph')
        t_posture = now_s()
        # Taken before the posture was reported: refused whenever it is processed.
        assert send(t_posture - 5.0, refused('not_in_posture'))
        # Joints still on their way (commanded posture 0, measured 0.05 rad off).
        q = np.zeros((6, 3))
        command_pub.publish(joint_state_from_array(q))
        joints_pub.publish(joint_state_from_array(q + 0.05, stamp=seconds_to_stamp(now_s())))
        assert spin_until(executor, lambda: node.status()['joint_feedback'])
        assert send(now_s() + 0.2, refused('joints_not_settled'))
        assert len(periods) == 0 and len(holes) == 0
        t_settled = now_s() + 0.3
        joints_pub.publish(joint_state_from_array(q + 0.002, stamp=seconds_to_stamp(t_settled)))
        assert send(t_settled + 0.1, lambda: len(periods) > 0 and len(holes) > 0)
        assert abs(periods.last.data - PERIOD) < 1e-3
        assert holes.last.header.stamp.sec == seconds_to_stamp(t_settled + 0.1).sec
        # Walking again: frames are counted on perception/status, not published.
        count = len(periods)
        state_pub.publish(String(data='walking'))
        assert spin_until(executor, lambda: node.status()['gait_state'] == 'walking')
        assert send(now_s() + 1.0, refused('not_in_posture'))
        assert len(periods) == count
        assert spin_until(executor, lambda: len(status) > 0)
        payload = json.loads(status.last.data)
        assert payload['frames']['published'] == count
        assert payload['not_published']['not_in_pose']['not_in_posture'] >= 2
        assert payload['require_photograph_posture'] is True
        # A second publisher on gait_state: the posture reported next is refused, and so is
        # every frame from then on, however settled it claims to be.
        intruder = Node('gate_test_intruder', context=ros_context)
        executor.add_node(intruder)
        intruder_pub = create_publisher(intruder, topics.GAIT_STATE)
        assert wait_for_subscribers(executor, intruder_pub, 1, timeout_s=5.0)
        intruder_pub.publish(String(data='photograph'))
        assert send(now_s() + 1.0, refused('gait_state_refused'))
        assert len(periods) == count
        executor.remove_node(intruder)
        intruder.destroy_node()
    finally:
        executor.remove_node(node)
        executor.remove_node(client)
        node.destroy_node()
        client.destroy_node()
