"""The ``markers`` builder: numpy in, visualization_msgs/MarkerArray out (no ROS graph)."""

import math

import numpy as np
import numpy.testing as npt
import pytest
from visualization_msgs.msg import Marker

from hexfft_interfaces import frames
from hexfft_interfaces.markers import NAMESPACES, holes_in_world, walk_markers


def _xyz(marker):
    return np.array([[p.x, p.y, p.z] for p in marker.points])


def test_every_kind_is_one_list_marker_in_the_world_frame():
    rng = np.random.default_rng(3)
    holes = np.column_stack([0.4 + 0.095 * np.arange(5), np.zeros(5)])
    rows = np.zeros((6, 7))
    rows[:, 2:5] = rng.uniform(-0.2, 0.6, (6, 3))
    rows[[1, 4], 5] = 1.0
    path = np.column_stack([np.linspace(0, 0.3, 40), rng.normal(0, 0.002, 40), np.full(40, 0.1)])
    planned = rng.uniform(-0.2, 0.6, (6, 2))
    msg = walk_markers(holes, 0.03, rows, path, planned_xy=planned)
    assert [m.ns for m in msg.markers] == list(NAMESPACES)
    assert all(m.header.frame_id == frames.WORLD and m.action == Marker.ADD and m.id == 0
               for m in msg.markers)
    cubes, safe, bad, line, touchdowns = msg.markers
    assert touchdowns.type == Marker.SPHERE_LIST
    npt.assert_allclose(_xyz(touchdowns), np.column_stack([planned, np.zeros(6)]))
    assert (cubes.type, safe.type, bad.type, line.type) == (
        Marker.CUBE_LIST, Marker.SPHERE_LIST, Marker.SPHERE_LIST, Marker.LINE_STRIP)
    npt.assert_allclose(_xyz(cubes)[:, :2], holes)
    assert cubes.scale.x == pytest.approx(0.03) and cubes.scale.y == pytest.approx(0.3)
    npt.assert_allclose(_xyz(safe), rows[[0, 2, 3, 5], 2:5])
    npt.assert_allclose(_xyz(bad), rows[[1, 4], 2:5])
    assert safe.color.g > safe.color.r and bad.color.r > bad.color.g
    npt.assert_allclose(_xyz(line), path)
    assert all(m.color.a > 0 for m in msg.markers)


def test_empty_kinds_are_deleted_not_sent_empty():
    msg = walk_markers(np.zeros((0, 2)), math.nan, np.zeros((0, 7)), [[0.0, 0.0, 0.1]])
    assert [m.action for m in msg.markers] == [Marker.DELETE] * 5
    assert [m.ns for m in msg.markers] == list(NAMESPACES)
    assert walk_markers([[0.5, 0.0]], math.nan, [], []).markers[0].scale.x == pytest.approx(0.01)


def test_bad_input_raises():
    with pytest.raises(ValueError, match='footfalls'):
        walk_markers([], 0.03, [[0, 0, math.nan, 0, 0, 0, 0]], [])
    with pytest.raises(ValueError, match='planned_xy'):
        walk_markers([], 0.03, [], [], planned_xy=[[math.inf, 0.0]])
    with pytest.raises(ValueError):
        walk_markers([[0.1, 0.2, 0.3]], 0.03, [], [])


def test_holes_are_placed_with_the_body_pose():
    centres = np.array([[0.45, 0.0], [0.545, 0.01]])
    npt.assert_allclose(holes_in_world(centres, (1.0, 2.0), 0.0), centres + [1.0, 2.0])
    turned = holes_in_world(centres, (1.0, 2.0), math.pi / 2)
    npt.assert_allclose(turned, [[1.0, 2.45], [0.99, 2.545]], atol=1e-12)
