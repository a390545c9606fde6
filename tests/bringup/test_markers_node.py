"""markers_node: body pose, holes and footfalls in, one latched MarkerArray in ``world`` out."""

import numpy as np
import numpy.testing as npt
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from ros_helpers import Collector, spin_until
from std_msgs.msg import Float64, String
from visualization_msgs.msg import Marker

from hexfft_bringup.markers_node import MarkersNode
from hexfft_interfaces import topics
from hexfft_interfaces.footfalls import footfalls_to_msg
from hexfft_interfaces.holes import holes_to_pose_array
from hexfft_interfaces.ros import create_publisher, create_subscription
from hexfft_interfaces.stamps import seconds_to_stamp


def test_markers_node_draws_the_walk_in_the_world(ros_context, executor):
    node = MarkersNode(context=ros_context)
    source = Node('source', context=ros_context)
    executor.add_node(node)
    executor.add_node(source)
    pubs = {spec.name: create_publisher(source, spec) for spec in (
        topics.BODY_POSE, topics.HOLES, topics.HOLE_PERIOD, topics.HOLE_SPACING,
        topics.FOOTFALLS, topics.GAIT_STATE, topics.PLANNED_TOUCHDOWNS)}
    got = Collector()
    create_subscription(source, topics.MARKERS, got)
    assert spin_until(executor, lambda: all(
        p.get_subscription_count() >= 1 for p in pubs.values()), 10.0)
    for i in range(11):  # the body walks 1 cm per 0.1 s along x
        pose = PoseStamped()
        pose.header.stamp = seconds_to_stamp(0.1 * i)
        pose.header.frame_id = 'world'
        pose.pose.position.x, pose.pose.position.z = 0.01 * i, 0.1
        pose.pose.orientation.w = 1.0
        pubs['body_pose'].publish(pose)
        assert spin_until(executor, lambda n=i + 1: len(node._poses) == n, 10.0)
    pubs['hole_period'].publish(Float64(data=0.095))
    pubs['hole_spacing'].publish(Float64(data=0.065))
    # Seen while walking: not drawn (the bird's-eye view holds in the photograph posture).
    pubs['gait_state'].publish(String(data='walking'))
    assert spin_until(executor, lambda: node._gait_state == 'walking', 10.0)
    pubs['holes'].publish(holes_to_pose_array([0.3], stamp=seconds_to_stamp(0.2)))
    assert spin_until(executor, lambda: node.holes_received == 1, 10.0)
    pubs['gait_state'].publish(String(data='photograph'))
    assert spin_until(executor, lambda: node._gait_state == 'photograph', 10.0)
    # Photograph at t = 0.5 s (body at x = 0.05 m): holes 0.45 and 0.545 m ahead.
    pubs['holes'].publish(holes_to_pose_array([0.45, 0.545], stamp=seconds_to_stamp(0.5)))
    pubs['footfalls'].publish(footfalls_to_msg([[0.6, 0, 0.3, 0.1, 0.0, 0.0, 0.01],
                                                [0.6, 3, 0.5, -0.1, 0.0, 1.0, -0.005]]))
    # A plan made in the pause at t = 0.8 s (body at x = 0.08 m), in its base_footprint.
    pubs[topics.PLANNED_TOUCHDOWNS.name].publish(holes_to_pose_array(
        [0.1, 0.12], [0.1, -0.1], line_yaw=0.0, stamp=seconds_to_stamp(0.8)))

    def complete():
        last = got.last
        return last is not None and all(m.action == Marker.ADD for m in last.markers)

    assert spin_until(executor, complete, 10.0)
    cubes, safe, bad, path, planned = got.last.markers
    npt.assert_allclose([[p.x, p.y] for p in cubes.points], [[0.5, 0.0], [0.595, 0.0]])
    assert cubes.scale.x == np.float64(0.095 - 0.065)
    npt.assert_allclose([[p.x, p.y] for p in safe.points], [[0.3, 0.1]])
    npt.assert_allclose([[p.x, p.y] for p in bad.points], [[0.5, -0.1]])
    npt.assert_allclose([p.x for p in path.points], 0.01 * np.arange(11), atol=1e-12)
    npt.assert_allclose([[p.x, p.y] for p in planned.points], [[0.18, 0.1], [0.2, -0.1]],
                        atol=1e-12)
    assert planned.ns == 'planned_touchdowns' and node.plans_received == 1
    assert {m.header.frame_id for m in got.last.markers} == {'world'}
    count = len(got)
    assert not node.publish_if_changed()  # nothing new: nothing sent
    assert len(got) == count
    node.destroy_node()
