"""Rotations and rigid transforms (hexfft_interfaces.transforms) against hand-worked values."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_interfaces import transforms as tf

X, Y, Z = np.eye(3)
S = math.sqrt(0.5)


def test_elementary_rotations_follow_rep_103():
    # Yaw +90 deg turns x onto y (counter-clockwise from above).
    npt.assert_allclose(tf.rotation_from_rpy(0.0, 0.0, math.pi / 2),
                        [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    # Pitch +90 deg tips the nose (x) down onto -z.
    npt.assert_allclose(tf.rotation_from_rpy(0.0, math.pi / 2, 0.0) @ X, -Z, atol=1e-15)
    # Roll +90 deg lifts the left side: y onto z.
    npt.assert_allclose(tf.rotation_from_rpy(math.pi / 2, 0.0, 0.0) @ Y, Z, atol=1e-15)
    # A pitch of 30 deg written out.
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    npt.assert_allclose(tf.rotation_from_rpy(0.0, math.radians(30), 0.0),
                        [[c, 0, s], [0, 1, 0], [-s, 0, c]], atol=1e-15)


def test_roll_is_applied_first_and_yaw_last():
    # R = Rz(90) Rx(90): x stays x then turns to y; y rises to z; z goes to -y, then to x.
    R = tf.rotation_from_rpy(math.pi / 2, 0.0, math.pi / 2)
    npt.assert_allclose(R, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    rng = np.random.default_rng(3)
    for roll, pitch, yaw in rng.uniform(-3.0, 3.0, size=(10, 3)):
        product = (tf.rotation_from_rpy(0.0, 0.0, yaw) @ tf.rotation_from_rpy(0.0, pitch, 0.0)
                   @ tf.rotation_from_rpy(roll, 0.0, 0.0))
        npt.assert_allclose(tf.rotation_from_rpy(roll, pitch, yaw), product, atol=1e-14)


def test_rpy_round_trip_and_gimbal_lock():
    rng = np.random.default_rng(1)
    for roll, pitch, yaw in rng.uniform(-1.5, 1.5, size=(50, 3)):
        R = tf.rotation_from_rpy(roll, pitch, yaw)
        npt.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-15)
        npt.assert_allclose(tf.rpy_from_rotation(R), (roll, pitch, yaw), atol=1e-12)
    # At pitch +90 deg only roll - yaw is known: yaw comes back 0, and the rotation is the same.
    R = tf.rotation_from_rpy(0.3, math.pi / 2, 0.5)
    roll, pitch, yaw = tf.rpy_from_rotation(R)
    assert (roll, yaw) == (pytest.approx(-0.2, abs=1e-12), 0.0)
    assert pitch == pytest.approx(math.pi / 2, abs=1e-12)
    npt.assert_allclose(tf.rotation_from_rpy(roll, pitch, yaw), R, atol=1e-15)


def test_quaternions_are_xyzw_with_w_non_negative():
    npt.assert_allclose(tf.quaternion_from_rpy(0.0, 0.0, math.pi / 2), [0, 0, S, S], atol=1e-15)
    npt.assert_allclose(tf.quaternion_from_rotation(np.eye(3)), [0, 0, 0, 1], atol=1e-15)
    # Half a turn about x: (1, 0, 0, 0).
    npt.assert_allclose(tf.quaternion_from_rotation(np.diag([1.0, -1.0, -1.0])), [1, 0, 0, 0],
                        atol=1e-15)
    # A yaw of 270 deg is -90 deg: w >= 0 picks (0, 0, -s, s), not (0, 0, s, -s).
    npt.assert_allclose(tf.quaternion_from_rpy(0.0, 0.0, 1.5 * math.pi), [0, 0, -S, S],
                        atol=1e-15)
    # Not normalised: (0, 0, 1, 1) is the yaw of 90 deg.
    npt.assert_allclose(tf.rotation_from_quaternion([0.0, 0.0, 1.0, 1.0]),
                        [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert tf.rpy_from_quaternion([0.0, 0.0, 1.0, 1.0]) == pytest.approx((0, 0, math.pi / 2))


def test_quaternion_matrix_is_the_textbook_one():
    rng = np.random.default_rng(2)
    for roll, pitch, yaw in rng.uniform(-1.2, 1.2, size=(20, 3)):
        R = tf.rotation_from_rpy(roll, pitch, yaw)
        x, y, z, w = tf.quaternion_from_rotation(R)
        assert w >= 0
        written_out = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ])
        npt.assert_allclose(written_out, R, atol=1e-12)
        npt.assert_allclose(tf.rotation_from_quaternion((x, y, z, w)), R, atol=1e-12)
        npt.assert_allclose(tf.quaternion_from_rpy(roll, pitch, yaw), (x, y, z, w), atol=1e-12)
        assert tf.yaw_from_quaternion((x, y, z, w)) == pytest.approx(yaw, abs=1e-12)


def test_yaw_from_a_message_quaternion_never_raises():
    assert tf.yaw_from_quaternion((0.0, 0.0, 0.0, 0.0)) == 0.0
    assert math.isnan(tf.yaw_from_quaternion((0.0, 0.0, math.nan, 1.0)))


def test_axis_angle():
    npt.assert_allclose(tf.rotation_from_axis_angle([0.0, 0.0, 2.0], math.pi / 2),
                        tf.rotation_from_rpy(0.0, 0.0, math.pi / 2), atol=1e-15)
    # A third of a turn about (1, 1, 1) cycles the axes: x -> y -> z -> x.
    npt.assert_allclose(tf.rotation_from_axis_angle([1.0, 1.0, 1.0], 2 * math.pi / 3),
                        [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    axis, angle = tf.axis_angle_from_rotation([[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    npt.assert_allclose(axis, np.ones(3) / math.sqrt(3), atol=1e-15)
    assert angle == pytest.approx(2 * math.pi / 3, abs=1e-15)
    axis, angle = tf.axis_angle_from_rotation(np.eye(3))
    npt.assert_array_equal(axis, X)
    assert angle == 0.0
    # Rodrigues' formula written out, for a random axis and angle.
    rng = np.random.default_rng(4)
    k = rng.normal(size=3)
    k /= np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    for theta in (-2.5, 0.3, 1.0):
        npt.assert_allclose(tf.rotation_from_axis_angle(k, theta),
                            np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * K @ K,
                            atol=1e-12)


def test_homogeneous_transforms():
    T = tf.homogeneous(tf.rotation_from_rpy(0.0, 0.0, math.pi / 2), [1.0, 2.0, 3.0])
    npt.assert_allclose(T[3], [0, 0, 0, 1])
    # The child's x axis point (1, 0, 0) lies along the parent's y, from (1, 2, 3).
    npt.assert_allclose(tf.transform_points(T, [1.0, 0.0, 0.0]), [1.0, 3.0, 3.0], atol=1e-15)
    npt.assert_allclose(tf.transform_points(T, np.zeros((2, 4, 3))), np.tile([1, 2, 3], (2, 4, 1)))
    inverse = tf.invert_transform(T)
    npt.assert_allclose(inverse @ T, np.eye(4), atol=1e-15)
    npt.assert_allclose(inverse[:3, 3], [-2.0, 1.0, -3.0], atol=1e-15)


def test_the_optical_frame_looks_along_the_body_x_axis():
    npt.assert_array_equal(tf.BODY_FROM_OPTICAL @ Z, X)   # out of the lens: forward
    npt.assert_array_equal(tf.BODY_FROM_OPTICAL @ X, -Y)  # image right: the body's right
    npt.assert_array_equal(tf.BODY_FROM_OPTICAL @ Y, -Z)  # image down: down
    with pytest.raises(ValueError):
        tf.BODY_FROM_OPTICAL[0, 0] = 1.0


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match='pitch'):
        tf.rotation_from_rpy(0.0, math.nan, 0.0)
    with pytest.raises(ValueError):
        tf.rpy_from_rotation(np.eye(4))
    with pytest.raises(ValueError):
        tf.rotation_from_quaternion([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError):
        tf.rotation_from_quaternion([0.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        tf.rotation_from_axis_angle([0.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValueError):
        tf.homogeneous(np.eye(3), [0.0, math.inf, 0.0])
    with pytest.raises(ValueError):
        tf.transform_points(np.eye(4), np.zeros((3, 2)))
