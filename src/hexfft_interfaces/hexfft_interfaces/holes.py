"""``holes``: hole centre lines as a geometry_msgs/PoseArray in ``base_footprint``.

Each pose sits at a hole's centre on the ground (z = 0) and points along the hole's centre line,
so a hole straight across the walking direction has yaw +pi/2. The header carries the source
image's stamp, which is how consumers tell a fresh estimate from an old one.
"""

import math

import numpy as np
from geometry_msgs.msg import Pose, PoseArray

from . import frames
from .transforms import quaternion_from_rpy, yaw_from_quaternion


def holes_to_pose_array(centres_x, centres_y=None, line_yaw=math.pi / 2, stamp=None,
                        frame_id=frames.BASE_FOOTPRINT):
    """Build the ``holes`` message.

    Parameters
    ----------
    centres_x : array_like, shape (N,)
        Hole centres along x (m, forward), in ``frame_id``.
    centres_y : array_like, shape (N,), optional
        Lateral centres (m); zero by default.
    line_yaw : float
        Direction of the centre lines (rad); pi/2 for holes straight across the walk.
    stamp : builtin_interfaces.msg.Time, optional
        The source image's stamp.
    frame_id : str

    Returns
    -------
    geometry_msgs.msg.PoseArray
    """
    xs = np.asarray(centres_x, dtype=np.float64).ravel()
    ys = np.zeros_like(xs) if centres_y is None else np.asarray(centres_y, float).ravel()
    if xs.shape != ys.shape:
        raise ValueError(f'centres_x and centres_y differ in length: {xs.size} vs {ys.size}')
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys)) and math.isfinite(line_yaw)):
        raise ValueError('hole centres and line_yaw must be finite')
    msg = PoseArray()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    _, _, qz, qw = (float(v) for v in quaternion_from_rpy(0.0, 0.0, line_yaw))
    poses = []
    for x, y in zip(xs, ys, strict=True):
        pose = Pose()
        pose.position.x, pose.position.y = float(x), float(y)
        pose.orientation.z, pose.orientation.w = qz, qw
        poses.append(pose)
    msg.poses = poses
    return msg


def pose_array_to_holes(msg):
    """Read the ``holes`` message.

    Returns
    -------
    centres : numpy.ndarray, shape (N, 2)
        Hole centres (x, y) in metres in ``msg.header.frame_id``.
    line_yaw : numpy.ndarray, shape (N,)
        Direction of each centre line (rad).
    """
    n = len(msg.poses)
    centres = np.empty((n, 2))
    yaw = np.empty(n)
    for i, pose in enumerate(msg.poses):
        centres[i] = pose.position.x, pose.position.y
        q = pose.orientation
        yaw[i] = yaw_from_quaternion((q.x, q.y, q.z, q.w))
    return centres, yaw
