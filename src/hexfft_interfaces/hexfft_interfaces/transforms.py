"""Rotations and rigid transforms: one convention for every hexfft package (pure, numpy + scipy).

Conventions
-----------
- A rotation matrix ``R`` (3, 3) maps coordinates in a child frame to its parent frame:
  ``p_parent = R @ p_child + t`` (e.g. body to world, camera optical frame to ``base_link``).
- Roll, pitch and yaw (rad) are rotations about the parent's fixed x, y and z axes, applied in
  that order: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (REP 103; a positive pitch tips a body's
  nose down, a positive yaw turns it counter-clockwise seen from above).
- Quaternions are ``(x, y, z, w)``, the field order of ``geometry_msgs/Quaternion``, of unit
  norm; returned with ``w >= 0``.
- Homogeneous transforms ``T`` (4, 4) are ``[[R, t], [0, 0, 0, 1]]`` with ``t`` in metres.
- Axis-angle: a unit axis (3,) and a right-handed angle (rad) about it.
- A camera's optical frame has z out of the lens, x right and y down
  (:data:`BODY_FROM_OPTICAL`).

The arithmetic is :class:`scipy.spatial.transform.Rotation`'s (but for
:func:`rotation_from_rpy`, written out); this module fixes the conventions and checks its inputs
(ValueError for wrong shapes or non-finite values).
"""

import math
import warnings

import numpy as np
from scipy.spatial.transform import Rotation

BODY_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""Rotation (3, 3) from a camera's optical frame (z out of the lens, x right, y down) to its
body-like frame (x forward, y left, z up): ``x_opt = -y``, ``y_opt = -z``, ``z_opt = +x``."""
BODY_FROM_OPTICAL.setflags(write=False)


def _finite_angles(**angles):
    for name, value in angles.items():
        if not math.isfinite(value):
            raise ValueError(f'{name} must be a finite angle in radians, got {value!r}')
    return tuple(float(value) for value in angles.values())


def _rotation_matrix(R):
    R = np.asarray(R, dtype=np.float64)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f'a rotation matrix must be 3x3 and finite, got shape {R.shape}')
    return R


def _quaternion(q):
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise ValueError(f'a quaternion must be 4 finite numbers (x, y, z, w), got {q!r}')
    if np.linalg.norm(q) < 1e-12:
        raise ValueError('a quaternion of zero norm is no rotation')
    return q


def _rpy(rotation):
    with warnings.catch_warnings():
        # Gimbal lock: scipy sets the last angle (yaw) to zero, as documented here.
        warnings.simplefilter('ignore', UserWarning)
        angles = rotation.as_euler('xyz')
    return tuple(float(angle) for angle in angles)


def rotation_from_rpy(roll, pitch, yaw):
    """Rotation matrix of roll, pitch and yaw.

    Parameters
    ----------
    roll, pitch, yaw : float
        Angles about the fixed x, y and z axes (rad).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
        ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
    """
    roll, pitch, yaw = _finite_angles(roll=roll, pitch=pitch, yaw=yaw)
    # The closed form of the product, not scipy's route through a quaternion: the inverse
    # kinematics of every pose runs on it, and its rounding is that of the three elementary
    # rotations multiplied out (scipy's agrees within 3e-15).
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rpy_from_rotation(R):
    """Roll, pitch and yaw of a rotation matrix (inverse of :func:`rotation_from_rpy`).

    Parameters
    ----------
    R : array_like, shape (3, 3)

    Returns
    -------
    (roll, pitch, yaw) : tuple of float
        Radians; pitch in [-pi/2, pi/2], roll and yaw in [-pi, pi]. At pitch +-pi/2 (gimbal
        lock) only ``roll -+ yaw`` is determined: yaw is then 0 and roll carries it.
    """
    return _rpy(Rotation.from_matrix(_rotation_matrix(R)))


def quaternion_from_rotation(R):
    """Unit quaternion of a rotation matrix.

    Parameters
    ----------
    R : array_like, shape (3, 3)

    Returns
    -------
    numpy.ndarray, shape (4,)
        ``(x, y, z, w)`` with ``w >= 0``.
    """
    return Rotation.from_matrix(_rotation_matrix(R)).as_quat(canonical=True)


def rotation_from_quaternion(q):
    """Rotation matrix of a quaternion.

    Parameters
    ----------
    q : array_like, shape (4,)
        ``(x, y, z, w)``; normalised first.

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    return Rotation.from_quat(_quaternion(q)).as_matrix()


def quaternion_from_rpy(roll, pitch, yaw):
    """Unit quaternion ``(x, y, z, w)``, ``w >= 0``, shape (4,), of roll, pitch and yaw (rad)
    (the rotation of :func:`rotation_from_rpy`)."""
    angles = _finite_angles(roll=roll, pitch=pitch, yaw=yaw)
    return Rotation.from_euler('xyz', angles).as_quat(canonical=True)


def rpy_from_quaternion(q):
    """Roll, pitch and yaw (rad) of a quaternion ``(x, y, z, w)`` (see
    :func:`rpy_from_rotation`)."""
    return _rpy(Rotation.from_quat(_quaternion(q)))


def yaw_from_quaternion(q):
    """The yaw of a unit quaternion, as :func:`rpy_from_quaternion` gives it.

    For reading messages: the quaternion is not checked or normalised (a non-finite one gives
    NaN, a zero one 0).

    Parameters
    ----------
    q : array_like, shape (4,)
        ``(x, y, z, w)``.

    Returns
    -------
    float
        Heading (rad, in [-pi, pi]) of the rotated x axis in the parent's xy plane.
    """
    x, y, z, w = (float(v) for v in np.asarray(q, dtype=np.float64).reshape(4))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def rotation_from_axis_angle(axis, angle):
    """Rotation by ``angle`` about ``axis`` (Rodrigues' formula).

    Parameters
    ----------
    axis : array_like, shape (3,)
        Direction of the axis (normalised first; not zero).
    angle : float
        Right-handed angle (rad).

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    axis = np.asarray(axis, dtype=np.float64)
    (angle,) = _finite_angles(angle=angle)
    norm = np.linalg.norm(axis) if axis.shape == (3,) else 0.0
    if not (np.all(np.isfinite(axis)) and norm > 1e-12):
        raise ValueError(f'axis must be 3 finite numbers, not all zero, got {axis!r}')
    return Rotation.from_rotvec(axis / norm * angle).as_matrix()


def axis_angle_from_rotation(R):
    """Axis and angle of a rotation matrix (inverse of :func:`rotation_from_axis_angle`).

    Parameters
    ----------
    R : array_like, shape (3, 3)

    Returns
    -------
    axis : numpy.ndarray, shape (3,)
        Unit axis; ``(1, 0, 0)`` for the identity.
    angle : float
        Angle in [0, pi] (rad).
    """
    rotvec = Rotation.from_matrix(_rotation_matrix(R)).as_rotvec()
    angle = float(np.linalg.norm(rotvec))
    if angle == 0.0:
        return np.array([1.0, 0.0, 0.0]), 0.0
    return rotvec / angle, angle


def homogeneous(R, t):
    """Homogeneous transform of a rotation and a translation.

    Parameters
    ----------
    R : array_like, shape (3, 3)
    t : array_like, shape (3,)
        Translation (m): the child frame's origin in the parent frame.

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        ``[[R, t], [0, 0, 0, 1]]``.
    """
    t = np.asarray(t, dtype=np.float64)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise ValueError(f'a translation must be 3 finite numbers (m), got {t!r}')
    T = np.eye(4)
    T[:3, :3] = _rotation_matrix(R)
    T[:3, 3] = t
    return T


def _transform(T):
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f'a homogeneous transform must be 4x4 and finite, got shape {T.shape}')
    return T


def invert_transform(T):
    """Inverse of a rigid homogeneous transform (4, 4): ``[[R.T, -R.T @ t], [0, 0, 0, 1]]``
    (the parent frame in the child's)."""
    T = _transform(T)
    R, t = T[:3, :3], T[:3, 3]
    return homogeneous(R.T, -R.T @ t)


def transform_points(T, points):
    """Points mapped by a homogeneous transform: ``R @ p + t`` for each.

    Parameters
    ----------
    T : array_like, shape (4, 4)
    points : array_like, shape (..., 3)
        Points in the child frame (m).

    Returns
    -------
    numpy.ndarray, shape (..., 3)
        The same points in the parent frame (m).
    """
    T = _transform(T)
    points = np.asarray(points, dtype=np.float64)
    if points.shape[-1:] != (3,):
        raise ValueError(f'points must have shape (..., 3), got {points.shape}')
    return points @ T[:3, :3].T + T[:3, 3]
