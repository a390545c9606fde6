"""Pinhole camera model, camera poses and the photograph-posture camera configuration.

Frames follow REP 103 (see ``docs/architecture.md``):

- a *reference* frame (``world`` or ``base_footprint``): x forward, y left, z up, ground at z = 0;
- ``camera_optical_frame``: z out of the lens, x right, y down.

A pose ``T_ref_camera`` is a (4, 4) homogeneous matrix that maps points from the camera optical
frame into the reference frame (its last column is the camera position in the reference frame).

The defaults (:data:`DEFAULT_INTRINSICS`, :data:`DEFAULT_MOUNT`) are the ones written in
``config/camera.yaml``; the fake robot and the perception tests read the same numbers.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

from hexfft_interfaces.config import ConfigError, config_path
from hexfft_interfaces.transforms import BODY_FROM_OPTICAL, homogeneous, rotation_from_rpy

__all__ = [
    'DEFAULT_CAMERA',
    'DEFAULT_DISTORTION',
    'DEFAULT_INTRINSICS',
    'DEFAULT_MOUNT',
    'CameraIntrinsics',
    'CameraMount',
    'camera_pose',
    'default_camera_config_path',
    'ground_to_pixel_homography',
    'load_camera_config',
    'monotonic_radius_sq',
    'pixel_to_ground_homography',
    'project_ground_points',
]


def _finite_positive(name, value):
    value = float(value)
    if not math.isfinite(value) or value <= 0:
        raise ValueError(f'{name} must be a finite positive number, got {value!r}')
    return value


@dataclasses.dataclass(frozen=True)
class CameraIntrinsics:
    """Intrinsics of a pinhole camera with an optional plumb_bob lens distortion.

    Pixel centres sit at integer coordinates (OpenCV convention): the image spans
    u in [-0.5, width - 0.5], v in [-0.5, height - 0.5]. A lens maps the ideal normalised image
    point ``(x, y)`` to ``x (1 + k1 r^2 + k2 r^4 + k3 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)`` (and
    likewise for y), OpenCV's and ROS's ``plumb_bob`` model, before K.

    Attributes
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels.
    distortion : tuple of 5 float
        ``(k1, k2, p1, p2, k3)``; all zero (the default) for an ideal pinhole.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple = (0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ('width', 'height'):
            value = getattr(self, name)
            if int(value) != value or value <= 0:
                raise ValueError(f'{name} must be a positive integer, got {value!r}')
            object.__setattr__(self, name, int(value))
        for name in ('fx', 'fy'):
            object.__setattr__(self, name, _finite_positive(name, getattr(self, name)))
        for name in ('cx', 'cy'):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
            object.__setattr__(self, name, value)
        coeffs = tuple(float(c) for c in np.ravel(self.distortion))
        if len(coeffs) != 5 or not all(math.isfinite(c) for c in coeffs):
            raise ValueError(f'distortion must be 5 finite numbers (k1, k2, p1, p2, k3), got '
                             f'{self.distortion!r}')
        object.__setattr__(self, 'distortion', coeffs)

    @property
    def distorted(self):
        """Whether the lens has any distortion."""
        return any(self.distortion)

    @property
    def distortion_coefficients(self):
        """``(k1, k2, p1, p2, k3)`` as a float64 array of shape (5,), OpenCV's ``distCoeffs``."""
        return np.array(self.distortion, dtype=np.float64)

    def with_distortion(self, k1=0.0, k2=0.0, p1=0.0, p2=0.0, k3=0.0):
        """The same K with another lens."""
        return dataclasses.replace(self, distortion=(k1, k2, p1, p2, k3))

    @classmethod
    def centred(cls, width=640, height=480, focal_px=685.0):
        """Square pixels and the principal point at the image centre.

        Parameters
        ----------
        width, height : int
            Image size in pixels (640x480 by default; HEXA's own frames are 1280x720).
        focal_px : float
            Focal length in pixels (685 px, the paper's Table 1 average, by default).
        """
        return cls(width, height, focal_px, focal_px, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def size(self):
        """``(width, height)`` in pixels, the order OpenCV uses."""
        return (self.width, self.height)

    @property
    def matrix(self):
        """The (3, 3) camera matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled(self, width, height):
        """Intrinsics of the same camera after resizing its images to ``width`` x ``height``."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(width, height, self.fx * sx, self.fy * sy,
                                (self.cx + 0.5) * sx - 0.5, (self.cy + 0.5) * sy - 0.5,
                                self.distortion)

    def distort_pixels(self, ideal_uv):
        """Ideal pinhole pixels (through K, no lens) -> pixels of this lens, shape (N, 2).

        Points beyond the radius where the distortion polynomial stops growing (a strong
        barrel lens folds the far field back into the image there) come back as NaN.
        """
        uv = np.asarray(ideal_uv, dtype=np.float64).reshape(-1, 2)
        if not self.distorted:
            return uv.copy()
        x = (uv[:, 0] - self.cx) / self.fx
        y = (uv[:, 1] - self.cy) / self.fy
        k1, k2, p1, p2, k3 = self.distortion
        r2 = x * x + y * y
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        out = np.column_stack([xd * self.fx + self.cx, yd * self.fy + self.cy])
        out[r2 > monotonic_radius_sq(self.distortion)] = np.nan
        return out

    def undistort_pixels(self, uv):
        """Pixels of this lens -> ideal pinhole pixels through the same K, shape (N, 2)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        if not self.distorted:
            return uv.copy()
        import cv2

        k = self.matrix
        criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
        return cv2.undistortPoints(uv.reshape(-1, 1, 2), k, self.distortion_coefficients,
                                   P=k, criteria=criteria).reshape(-1, 2)


def monotonic_radius_sq(distortion):
    """Largest squared normalised radius up to which ``r (1 + k1 r^2 + k2 r^4 + k3 r^6)``
    still grows (inf when it always does): beyond it a lens model means nothing.

    Parameters
    ----------
    distortion : sequence of float
        ``(k1, k2, p1, p2, k3)``.
    """
    k1, k2, _p1, _p2, k3 = (float(c) for c in distortion)
    # d/dr of r (1 + k1 r^2 + k2 r^4 + k3 r^6) = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3, s = r^2.
    roots = np.roots([7 * k3, 5 * k2, 3 * k1, 1.0]) if (k1 or k2 or k3) else []
    real = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real > 0]
    return min(real) if real else math.inf


@dataclasses.dataclass(frozen=True)
class CameraMount:
    """Camera pose relative to ``base_footprint`` in the photograph posture.

    Attributes
    ----------
    x, y, z : float
        Position of the camera's optical centre (m) in ``base_footprint``; z is the height above
        the ground.
    pitch : float
        Downward tilt of the optical axis below the horizontal (rad, positive looks down).
    yaw : float
        Rotation of the optical axis about +z (rad, positive looks left).
    roll : float
        Rotation about the optical axis (rad, REP 103 sense about the forward axis).
    """

    x: float
    y: float
    z: float
    pitch: float
    yaw: float = 0.0
    roll: float = 0.0

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = float(getattr(self, field.name))
            if not math.isfinite(value):
                raise ValueError(f'camera mount {field.name} must be finite, got {value!r}')
            object.__setattr__(self, field.name, value)
        if self.z <= 0:
            raise ValueError(f'camera height z must be above the ground (> 0 m), got {self.z}')
        if not 0.0 < self.pitch < math.pi / 2:
            raise ValueError(f'camera pitch must look down at the ground, 0 < pitch < pi/2 rad, '
                             f'got {self.pitch}')

    def pose(self):
        """``T_base_footprint_camera_optical``, shape (4, 4)."""
        return camera_pose((self.x, self.y, self.z), self.pitch, self.yaw, self.roll)


DEFAULT_INTRINSICS = CameraIntrinsics.centred(640, 480, 685.0)
"""640x480, f = 685 px (paper, Table 1), principal point at the centre, an ideal pinhole (the
perception tests' camera)."""

DEFAULT_DISTORTION = (-0.2, 0.05, 0.0, 0.0, 0.0)
"""The lens of ``config/camera.yaml``: a plausible wide-angle barrel lens (k1, k2, p1, p2, k3)."""

DEFAULT_CAMERA = dataclasses.replace(DEFAULT_INTRINSICS, distortion=DEFAULT_DISTORTION)
"""``config/camera.yaml``'s camera: :data:`DEFAULT_INTRINSICS` through :data:`DEFAULT_DISTORTION`
(the fake robot's camera)."""

DEFAULT_MOUNT = CameraMount(x=0.05, y=0.0, z=0.14, pitch=math.radians(33.0))
"""Photograph posture: 5 cm ahead of the body centre, 14 cm above the ground, 33 deg down."""


def camera_pose(position, pitch, yaw=0.0, roll=0.0):
    """Pose of a camera optical frame in a REP 103 reference frame.

    The camera is first given a body-like frame (x forward, y left, z up) rotated by
    ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``, so a positive pitch tips the view down; the optical frame
    then has z along that forward axis, x to its right and y down.

    Parameters
    ----------
    position : array_like, shape (3,)
        Optical centre (m) in the reference frame.
    pitch, yaw, roll : float
        Angles (rad).

    Returns
    -------
    numpy.ndarray, shape (4, 4)
        ``T_ref_camera``: maps camera optical coordinates to reference coordinates.
    """
    position = np.asarray(position, dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise ValueError(f'position must be 3 finite numbers, got {position!r}')
    if not all(math.isfinite(a) for a in (pitch, yaw, roll)):
        raise ValueError('pitch, yaw and roll must be finite')
    body = rotation_from_rpy(roll, pitch, yaw)
    return homogeneous(body @ BODY_FROM_OPTICAL, position)


def _check_pose(T_ref_camera):
    pose = np.asarray(T_ref_camera, dtype=float)
    if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
        raise ValueError(f'camera pose must be a finite (4, 4) matrix, got shape {pose.shape}')
    rotation = pose[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or np.linalg.det(
            rotation) < 0:
        raise ValueError('camera pose rotation must be a proper rotation matrix')
    if pose[2, 3] <= 0:
        raise ValueError(f'camera must be above the ground plane z = 0, got z = {pose[2, 3]}')
    return pose


def pixel_to_ground_homography(intrinsics, T_ref_camera):
    """Homography from image pixels to ground-plane coordinates.

    A pixel ``(u, v, 1)`` maps to ``G @ (u, v, 1) ~ (x, y, 1)``, the point where its ray meets the
    ground z = 0 of the reference frame. The result is meaningful where the third component of
    ``G @ p`` is negative before normalisation (the ray points down); see
    :func:`hexfft_perception.render.ground_footprints`.

    Parameters
    ----------
    intrinsics : CameraIntrinsics
    T_ref_camera : array_like, shape (4, 4)

    Returns
    -------
    numpy.ndarray, shape (3, 3)
    """
    pose = _check_pose(T_ref_camera)
    centre = pose[:3, 3]
    k_inv = np.linalg.inv(intrinsics.matrix)
    # Ray d = R K^-1 p meets z = 0 at C + t d with t = -Cz / dz, i.e. (x, y) =
    # (Cx dz - Cz dx, Cy dz - Cz dy) / dz.
    mix = np.array([[-centre[2], 0.0, centre[0]], [0.0, -centre[2], centre[1]], [0.0, 0.0, 1.0]])
    return mix @ pose[:3, :3] @ k_inv


def ground_to_pixel_homography(intrinsics, T_ref_camera):
    """Inverse of :func:`pixel_to_ground_homography`: ground (x, y, 1) -> pixel (u, v, 1)."""
    return np.linalg.inv(pixel_to_ground_homography(intrinsics, T_ref_camera))


def project_ground_points(intrinsics, T_ref_camera, points_xy):
    """Project ground points (z = 0) into the image.

    Parameters
    ----------
    intrinsics : CameraIntrinsics
    T_ref_camera : array_like, shape (4, 4)
    points_xy : array_like, shape (N, 2)
        Ground points (m) in the reference frame.

    Returns
    -------
    pixels : numpy.ndarray, shape (N, 2)
        ``(u, v)`` in pixels, through the lens distortion if any (NaN beyond the radius the
        lens model holds to).
    in_front : numpy.ndarray of bool, shape (N,)
        Whether each point lies in front of the camera (positive depth).
    """
    pose = _check_pose(T_ref_camera)
    pts = np.asarray(points_xy, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f'points_xy must have shape (N, 2), got {pts.shape}')
    world = np.column_stack([pts, np.zeros(len(pts))])
    cam = (world - pose[:3, 3]) @ pose[:3, :3]
    depth = cam[:, 2]
    with np.errstate(divide='ignore', invalid='ignore'):
        uv = (cam[:, :2] / depth[:, None]) * [intrinsics.fx, intrinsics.fy] + [
            intrinsics.cx, intrinsics.cy]
    if intrinsics.distorted:
        with np.errstate(invalid='ignore'):
            uv = intrinsics.distort_pixels(uv)
    return uv, depth > 0


def default_camera_config_path():
    """``camera.yaml`` as :func:`hexfft_interfaces.config.config_path` finds it
    (``HEXFFT_CONFIG_DIR``, the source tree, or ``share/hexfft_perception/config``).

    Raises
    ------
    hexfft_interfaces.config.ConfigError
        When there is none.
    """
    return config_path('camera.yaml')


def load_camera_config(path=None):
    """Read intrinsics and the photograph-posture mount from ``config/camera.yaml``.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        YAML file with ``camera: {width, height, fx, fy, cx, cy}`` (optionally
        ``distortion_model: plumb_bob`` and ``distortion: [k1, k2, p1, p2, k3]``; none means
        an ideal pinhole) and ``photograph_mount: {x, y, z, pitch_deg, yaw_deg, roll_deg}``.
        When omitted, :func:`default_camera_config_path` is read if there is one, else the
        built-in defaults (:data:`DEFAULT_CAMERA`, :data:`DEFAULT_MOUNT`, which equal that
        file) are returned.

    Returns
    -------
    intrinsics : CameraIntrinsics
    mount : CameraMount

    Raises
    ------
    ValueError
        When the file is missing keys or holds invalid values.
    FileNotFoundError
        When an explicit ``path`` does not exist.
    """
    if path is None:
        try:
            path = default_camera_config_path()
        except ConfigError:
            return DEFAULT_CAMERA, DEFAULT_MOUNT
    path = Path(path)
    with path.open() as handle:
        data = yaml.safe_load(handle) or {}
    try:
        cam = data['camera']
        mount = data['photograph_mount']
        model = cam.get('distortion_model', 'plumb_bob')
        if model != 'plumb_bob':
            raise ValueError(f"{path}: camera.distortion_model must be 'plumb_bob', got "
                             f'{model!r}')
        intrinsics = CameraIntrinsics(cam['width'], cam['height'], cam['fx'], cam['fy'],
                                      cam['cx'], cam['cy'],
                                      tuple(cam.get('distortion') or (0.0,) * 5))
        camera_mount = CameraMount(
            x=mount['x'], y=mount['y'], z=mount['z'], pitch=math.radians(mount['pitch_deg']),
            yaw=math.radians(mount.get('yaw_deg', 0.0)),
            roll=math.radians(mount.get('roll_deg', 0.0)))
    except (KeyError, TypeError) as exc:
        raise ValueError(f'{path}: camera config needs camera.{{width,height,fx,fy,cx,cy}} and '
                         f'photograph_mount.{{x,y,z,pitch_deg}}; problem: {exc!r}') from exc
    return intrinsics, camera_mount
