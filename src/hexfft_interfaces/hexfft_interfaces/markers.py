"""``markers``: the walk drawn for RViz and Foxglove as a visualization_msgs/MarkerArray.

One fixed frame (``world`` for the fake robot) and one marker per kind, each a list marker with
a fixed namespace and id, so every message replaces the whole picture (``ADD`` of an existing
id modifies it) and a viewer needs nothing but that frame:

- ``measured_holes`` (CUBE_LIST, orange): every hole centre perception reported, placed in the
  world with the body pose at the photograph, as wide as its measured width;
- ``footfalls_safe`` (SPHERE_LIST, green) and ``footfalls_in_hole`` (SPHERE_LIST, red);
- ``body_path`` (LINE_STRIP, black): the body positions;
- ``planned_touchdowns`` (SPHERE_LIST, translucent blue): where the gait manager's plans put
  the feet (``gait_manager/planned_touchdowns``), placed with the body pose of their pause.

An empty list is sent as ``DELETE`` of its marker (a list marker without points is invalid in
RViz).
"""

import math

import numpy as np
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from . import frames

HOLE_COLOUR = (1.0, 0.55, 0.1, 0.6)
SAFE_COLOUR = (0.1, 0.7, 0.2, 1.0)
IN_HOLE_COLOUR = (0.9, 0.1, 0.1, 1.0)
PATH_COLOUR = (0.0, 0.0, 0.0, 1.0)
PLANNED_COLOUR = (0.2, 0.4, 1.0, 0.5)

FOOTFALL_DIAMETER_M = 0.015
PATH_WIDTH_M = 0.005
HOLE_THICKNESS_M = 0.002
PLANNED_DIAMETER_M = 0.02
NAMESPACES = ('measured_holes', 'footfalls_safe', 'footfalls_in_hole', 'body_path',
              'planned_touchdowns')


def holes_in_world(centres, body_xy, body_yaw):
    """Hole centres from ``base_footprint`` to the world frame.

    Parameters
    ----------
    centres : array_like, shape (N, 2)
        Hole centres (m) in ``base_footprint`` at the photograph.
    body_xy : array_like, shape (2,)
        Position (m) of ``base_footprint`` in the world then.
    body_yaw : float
        Heading (rad) then.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 2)
    cos, sin = math.cos(body_yaw), math.sin(body_yaw)
    rotation = np.array([[cos, -sin], [sin, cos]])
    return c @ rotation.T + np.asarray(body_xy, dtype=float).reshape(1, 2)


def _points(xyz):
    return [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in xyz]


def _colour(rgba):
    return ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _marker(ns, kind, points, scale, rgba, frame_id, stamp):
    marker = Marker()
    marker.header.frame_id = frame_id
    if stamp is not None:
        marker.header.stamp = stamp
    marker.ns = ns
    marker.id = 0
    marker.pose.orientation.w = 1.0
    marker.lifetime = Duration()  # forever
    if len(points) == 0 or (kind == Marker.LINE_STRIP and len(points) < 2):
        marker.action = Marker.DELETE
        return marker
    marker.type = kind
    marker.action = Marker.ADD
    marker.scale = Vector3(x=float(scale[0]), y=float(scale[1]), z=float(scale[2]))
    marker.color = _colour(rgba)
    marker.points = _points(points)
    return marker


def walk_markers(holes_xy, hole_width_m, footfalls, body_path, lateral_extent_m=0.3,
                 frame_id=frames.WORLD, stamp=None, planned_xy=()):
    """The ``markers`` message.

    Parameters
    ----------
    holes_xy : array_like, shape (H, 2)
        Measured hole centres (m) in ``frame_id``.
    hole_width_m : float
        Hole width along x (m) for the cubes; non-positive or NaN draws 1 cm.
    footfalls : array_like, shape (F, 7)
        Footfall rows, columns :data:`hexfft_interfaces.footfalls.FOOTFALL_COLUMNS`.
    body_path : array_like, shape (P, 3)
        Body positions (m) in ``frame_id``.
    lateral_extent_m : float
        Length of a hole across the walk (m).
    frame_id : str
    stamp : builtin_interfaces.msg.Time, optional
    planned_xy : array_like, shape (T, 2), optional
        Planned touchdowns (m) in ``frame_id``, drawn on the ground.

    Returns
    -------
    visualization_msgs.msg.MarkerArray
        Five markers, namespaces :data:`NAMESPACES` in that order.

    Raises
    ------
    ValueError
        For arrays of the wrong shape or non-finite values.
    """
    holes = np.asarray(holes_xy, dtype=float).reshape(-1, 2)
    rows = np.asarray(footfalls, dtype=float)
    rows = rows.reshape(-1, 7) if rows.size else np.zeros((0, 7))
    path = np.asarray(body_path, dtype=float)
    path = path.reshape(-1, 3) if path.size else np.zeros((0, 3))
    planned = np.asarray(planned_xy, dtype=float)
    planned = planned.reshape(-1, 2) if planned.size else np.zeros((0, 2))
    for name, array in (('holes_xy', holes), ('footfalls', rows), ('body_path', path),
                        ('planned_xy', planned)):
        if not np.all(np.isfinite(array)):
            raise ValueError(f'{name} must be finite')
    width = hole_width_m if math.isfinite(hole_width_m) and hole_width_m > 0 else 0.01
    in_hole = rows[:, 5] > 0.5
    hole_points = np.column_stack([holes, np.full(len(holes), -HOLE_THICKNESS_M / 2)])
    ball = (FOOTFALL_DIAMETER_M,) * 3
    msg = MarkerArray()
    msg.markers = [
        _marker(NAMESPACES[0], Marker.CUBE_LIST, hole_points,
                (width, lateral_extent_m, HOLE_THICKNESS_M), HOLE_COLOUR, frame_id, stamp),
        _marker(NAMESPACES[1], Marker.SPHERE_LIST, rows[~in_hole, 2:5], ball, SAFE_COLOUR,
                frame_id, stamp),
        _marker(NAMESPACES[2], Marker.SPHERE_LIST, rows[in_hole, 2:5], ball, IN_HOLE_COLOUR,
                frame_id, stamp),
        _marker(NAMESPACES[3], Marker.LINE_STRIP, path, (PATH_WIDTH_M, 0.0, 0.0), PATH_COLOUR,
                frame_id, stamp),
        _marker(NAMESPACES[4], Marker.SPHERE_LIST,
                np.column_stack([planned, np.zeros(len(planned))]), (PLANNED_DIAMETER_M,) * 3,
                PLANNED_COLOUR, frame_id, stamp),
    ]
    return msg
