"""The fake robot's camera: what a camera rigidly mounted on the body sees of the hole world.

Pure (no rclpy). Images come from :mod:`hexfft_perception.render`, the perception package's
renderer, through the lens of the camera's intrinsics (``config/camera.yaml``): optical image,
then the sensor's noise and JPEG (a camera that stands still reuses its optical image and only
draws new noise), with the camera pose
``T_world_camera = T_world_base_link @ T_base_link_camera`` taken from the simulated body pose,
so body height, roll, pitch and yaw (the photograph posture included) all show in the image.

The *true* mount differs from the nominal one by a small calibration error (pitched further down
by ``pitch_error_rad``, raised by ``height_error_m``): perception only ever knows the nominal
mount, or calibrates the real one from a chessboard image.
"""

import math

import numpy as np

from hexfft_bringup.sim.world import HoleWorld
from hexfft_interfaces.transforms import BODY_FROM_OPTICAL, homogeneous, rotation_from_rpy
from hexfft_perception import render
from hexfft_perception.camera import CameraIntrinsics


def scene_from_world(world, chessboard=None):
    """The renderer's scene of a hole world: one :class:`~hexfft_perception.render.HoleField`
    per segment.

    Parameters
    ----------
    world : HoleWorld
    chessboard : hexfft_perception.render.Chessboard, optional
        A calibration board to lay on the ground too (painted over the holes).

    Returns
    -------
    hexfft_perception.render.Scene
    """
    if not isinstance(world, HoleWorld):
        raise ValueError(f'world must be a HoleWorld, got {type(world).__name__}')
    fields = []
    start = 0
    for seg in world.segments:
        if seg.count == 0:
            continue
        fields.append(render.HoleField(
            period=seg.period_m, width=float(world.widths[start]),
            first_centre=float(world.centres_x[start]), count=seg.count,
            lateral_extent=world.lateral_extent_m, lateral_centre=0.0,
            colour_bgr=world.hole_bgr))
        start += seg.count
    objects = tuple(fields) + (() if chessboard is None else (chessboard,))
    return render.Scene(objects=objects, ground_bgr=world.ground_bgr)


def pitch_mount(T_base_camera, pitch_rad, raise_m=0.0):
    """A camera mount tipped further down by ``pitch_rad`` about its own horizontal axis.

    Parameters
    ----------
    T_base_camera : array_like, shape (4, 4)
        Mount: camera optical frame in ``base_link``.
    pitch_rad : float
        Extra downward pitch (rad).
    raise_m : float
        Extra height along ``base_link`` z (m).

    Returns
    -------
    numpy.ndarray, shape (4, 4)
    """
    T = np.array(T_base_camera, dtype=np.float64)
    if T.shape != (4, 4):
        raise ValueError(f'T_base_camera must be (4, 4), got {T.shape}')
    ry = rotation_from_rpy(0.0, pitch_rad, 0.0)
    T[:3, :3] = T[:3, :3] @ (BODY_FROM_OPTICAL.T @ ry @ BODY_FROM_OPTICAL)
    T[2, 3] += raise_m
    return T


def mount_from_body(xyz, pitch_rad):
    """Mount ``T_base_camera`` (4, 4) of a camera at ``xyz`` (m) in ``base_link`` looking
    forward and ``pitch_rad`` down (rad) relative to the body x axis."""
    xyz = np.asarray(xyz, dtype=np.float64)
    if xyz.shape != (3,) or not np.all(np.isfinite(xyz)) or not math.isfinite(pitch_rad):
        raise ValueError('camera mount needs a finite xyz (3,) and pitch')
    return pitch_mount(homogeneous(BODY_FROM_OPTICAL, xyz), pitch_rad)


STILL_POSE = 1e-6
"""Largest change of the camera pose matrix (m, and rotation-matrix entries) for which a new
frame reuses the previous optical image: 1 um, 1 urad."""


class FakeCamera:
    """Renders the hole world from a camera rigidly mounted on the body.

    Parameters
    ----------
    intrinsics : hexfft_perception.camera.CameraIntrinsics
    T_base_camera : array_like, shape (4, 4)
        Nominal mount: the camera optical frame in ``base_link``.
    world : HoleWorld
    effects : hexfft_perception.render.Effects, optional
        Noise, blur and JPEG.
    pitch_error_rad, height_error_m : float
        Calibration error of the true mount against the nominal one.
    seed : int
        Seed of the image noise.
    chessboard : hexfft_perception.render.Chessboard, optional
        Put a calibration board in the world (``world`` frame coordinates).
    reference : bool
        Render by the renderer's reference path (``render_optical(..., reference=True)``)
        instead of its fast one: the same image, for the benchmark's comparison.
    """

    def __init__(self, intrinsics, T_base_camera, world, effects=None, pitch_error_rad=0.0,
                 height_error_m=0.0, seed=0, chessboard=None, reference=False):
        if not isinstance(intrinsics, CameraIntrinsics):
            raise ValueError(f'intrinsics must be a CameraIntrinsics, got '
                             f'{type(intrinsics).__name__}')
        self.intrinsics = intrinsics
        self.nominal_mount = np.array(T_base_camera, dtype=np.float64)
        self.true_mount = pitch_mount(self.nominal_mount, pitch_error_rad, height_error_m)
        self.effects = render.Effects() if effects is None else effects
        self.scene = scene_from_world(world, chessboard)
        self._rng = np.random.default_rng(seed)
        self.reference = bool(reference)
        self.frames = 0
        self.optical_reused = 0
        """Frames exposed from the previous frame's optical image (the camera stood still)."""
        self._optical = None
        self._optical_pose = None
        # The lens' ray table is made now, not in the first frame (which runs in the
        # simulation's tick: a stall there reads as a silent robot).
        render.prepare_lens(intrinsics)

    def pose_in_world(self, T_world_base):
        """True camera pose ``T_world_camera`` (4, 4) for a body pose ``T_world_base`` (4, 4)."""
        T = np.asarray(T_world_base, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f'T_world_base must be (4, 4), got {T.shape}')
        return T @ self.true_mount

    def render(self, T_world_base):
        """Image the camera takes with the body at ``T_world_base`` (4, 4).

        Returns
        -------
        numpy.ndarray, shape (height, width, 3), uint8
            BGR image.

        Raises
        ------
        ValueError
            If the camera is not above the ground (the renderer needs z > 0).
        """
        self.frames += 1
        pose = self.pose_in_world(T_world_base)
        # A camera that has not moved sees the same scene: only the sensor's noise is new. A
        # standing robot's servos settle asymptotically, so "not moved" is within STILL_POSE,
        # far below what one pixel sees (about a millimetre on the ground).
        if self._optical is not None and np.abs(pose - self._optical_pose).max() <= STILL_POSE:
            self.optical_reused += 1
        else:
            self._optical = render.render_optical(self.intrinsics, pose, self.scene, self.effects,
                                                  reference=self.reference)
            self._optical_pose = pose
        return render.expose(self._optical, self.effects, rng=self._rng)
