"""Photograph posture (paper section 4.3): pitch the body down with every foot fixed (no rclpy).

The photograph posture is an absolute pose of ``base_link`` in ``base_footprint`` of the pose
the robot stands in (the ready posture or the paused handover: the body is level at standing
height in both), so the camera pose in ``base_footprint`` is the same for every photograph
whatever the feet do, and one bird's-eye calibration serves them all. The body turns about the
``base_link`` origin by ``yaw`` (about +z), ``pitch`` (positive = nose down, about +y, REP 103)
and ``roll`` (about +x), in that order (``R = Rz(yaw) Ry(pitch) Rx(roll)``), and its origin
moves by ``(dx, dy, dz)``. Every foot keeps its ground position, so each intermediate pose is
solved by full 3-joint inverse kinematics; the slippage of a foot is the distance between where
the commanded joints put it (forward kinematics at that body pose) and where it stood.
The transition follows a minimum-jerk profile in time, and the return ends exactly in the
ready posture it started from.
"""

import dataclasses
import math

import numpy as np

from hexfft_interfaces.transforms import rotation_from_rpy


def min_jerk(tau):
    """Minimum-jerk blend ``10 t^3 - 15 t^4 + 6 t^5`` of ``t`` clipped to [0, 1].

    Parameters
    ----------
    tau : float or array_like
        Normalised time (dimensionless).

    Returns
    -------
    float or numpy.ndarray
        Blend in [0, 1], with zero velocity and acceleration at both ends.
    """
    t = np.minimum(np.maximum(tau, 0.0), 1.0)  # as np.clip, without its overhead (per tick)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


@dataclasses.dataclass(frozen=True)
class BodyPose:
    """Pose of ``base_link`` in the ready posture's ``base_footprint``.

    Attributes
    ----------
    pitch : float
        Nose-down pitch (rad).
    height : float
        Height of the ``base_link`` origin above the ground (m).
    x : float
        Forward shift of the ``base_link`` origin (m).
    y : float
        Leftward shift of the ``base_link`` origin (m).
    roll, yaw : float
        Body roll (about +x) and yaw (about +z) (rad); ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
    """

    pitch: float
    height: float
    x: float = 0.0
    y: float = 0.0
    roll: float = 0.0
    yaw: float = 0.0

    def rotation(self):
        """numpy.ndarray, shape (3, 3): ``base_link`` axes in ``base_footprint``."""
        return rotation_from_rpy(self.roll, self.pitch, self.yaw)

    def translation(self):
        """numpy.ndarray, shape (3,): ``base_link`` origin in ``base_footprint`` (m)."""
        return np.array([self.x, self.y, self.height])

    def to_body(self, points):
        """Points (..., 3) from ``base_footprint`` into this ``base_link`` (m)."""
        return (np.asarray(points) - self.translation()) @ self.rotation()

    def to_footprint(self, points):
        """Points (..., 3) from this ``base_link`` into ``base_footprint`` (m)."""
        return np.asarray(points) @ self.rotation().T + self.translation()

    def blend(self, other, s):
        """The pose a fraction ``s`` in [0, 1] of the way to ``other`` (linear in each field)."""
        return BodyPose(**{field.name: getattr(self, field.name) + s * (
            getattr(other, field.name) - getattr(self, field.name))
            for field in dataclasses.fields(self)})


def photograph_body_pose(model, pitch, dz=0.0, dx=0.0, dy=0.0, roll=0.0, yaw=0.0):
    """Body pose of the photograph posture (pure; the fake robot uses it to place the camera).

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
    pitch : float
        Nose-down body pitch (rad).
    dz, dx, dy : float
        Height change, forward and leftward shift of the body (m).
    roll, yaw : float
        Body roll and yaw (rad): they even out how far each leg must reach, so the posture
        can be taken from more of the paused poses.

    Returns
    -------
    BodyPose
    """
    return BodyPose(pitch=float(pitch), height=model.standing_height + float(dz), x=float(dx),
                    y=float(dy), roll=float(roll), yaw=float(yaw))


def camera_pose(model, body_pose):
    """Camera optical centre and downward pitch for a body pose.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
        Supplies ``camera_mount_xyz`` (m, ``base_link``) and ``camera_mount_pitch`` (rad).
    body_pose : BodyPose

    Returns
    -------
    position : numpy.ndarray, shape (3,)
        In ``base_footprint`` (m).
    pitch : float
        Downward pitch of the optical axis from horizontal (rad).
    """
    position = body_pose.to_footprint(model.camera_mount_xyz)
    return position, body_pose.pitch + model.camera_mount_pitch


class PhotographPosture:
    """Feet-fixed transition between the ready posture and the photograph posture.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
    ready_q : array_like, shape (6, 3)
        Joints of the ready posture (rad); the feet are on the ground.
    target : BodyPose
        Body pose of the photograph posture (:func:`photograph_body_pose`).
    explain : bool
        On failure, find the largest feasible pitch for the message (a bisection: about 20
        times the check itself); False for callers that only need to know.

    Raises
    ------
    ValueError
        If the photograph posture, or any pose on the way, cannot keep every foot in place
        within the joint limits; the message gives the largest feasible pitch.
    """

    def __init__(self, model, ready_q, target, explain=True):
        self.model = model
        self.ready_q = np.array(ready_q, dtype=np.float64)
        if self.ready_q.shape != (6, 3):
            raise ValueError(f'ready_q must have shape (6, 3), got {self.ready_q.shape}')
        self.ready_pose = BodyPose(pitch=0.0, height=model.standing_height)
        self.target = target
        self.feet_world = self.ready_pose.to_footprint(model.forward_kinematics(self.ready_q))
        fractions = np.linspace(0.0, 1.0, 41)
        solution = self._solve(fractions)
        if not solution.ok:
            if not explain:
                raise ValueError(f'photograph posture with pitch '
                                 f'{math.degrees(target.pitch):.1f} deg infeasible')
            best = max_feasible_pitch(model, self.ready_q, target.height - model.standing_height,
                                      target.x)
            raise ValueError(
                f'photograph posture with pitch {math.degrees(target.pitch):.1f} deg infeasible '
                f'({"; ".join(solution.describe()[:3])}); the largest feasible pitch at this '
                f'height is {math.degrees(best):.1f} deg')

    def pose_at(self, s):
        """BodyPose a fraction ``s`` (0 ready .. 1 photograph) of the way."""
        return self.ready_pose.blend(self.target, float(s))

    def _solve(self, fractions):
        poses = [self.pose_at(s) for s in np.atleast_1d(fractions)]
        feet = np.stack([pose.to_body(self.feet_world) for pose in poses])
        return self.model.inverse_kinematics(feet)

    def joints_at(self, s):
        """Joint angles (6, 3) rad that hold the feet at body-pose fraction ``s`` in [0, 1].

        ``s = 0`` returns :attr:`ready_q` itself, so the return ends in the identical posture.
        """
        s = float(s)
        if not 0.0 <= s <= 1.0:
            raise ValueError(f's must be in [0, 1], got {s}')
        if s == 0.0:
            return self.ready_q.copy()
        solution = self._solve([s])
        solution.raise_if_invalid()
        return solution.q[0]

    def slippage(self, q, s):
        """Distance of each foot from its ready position (m) for joints ``q`` at fraction ``s``.

        Parameters
        ----------
        q : array_like, shape (6, 3)
            Joint angles (rad) as commanded.
        s : float
            Body-pose fraction the joints are meant for.

        Returns
        -------
        numpy.ndarray, shape (6,)
        """
        feet = self.pose_at(s).to_footprint(self.model.forward_kinematics(q))
        return np.linalg.norm(feet - self.feet_world, axis=-1)

    def fraction(self, elapsed, duration):
        """Minimum-jerk fraction after ``elapsed`` of a ``duration`` s transition."""
        if not duration > 0:
            raise ValueError(f'duration must be positive (s), got {duration}')
        return float(min_jerk(elapsed / duration))


def max_feasible_pitch(model, ready_q, dz=0.0, dx=0.0, upper=1.0, resolution=1e-3):
    """Largest nose-down pitch whose feet-fixed posture (and every pose on the way) is feasible.

    Parameters
    ----------
    model : hexfft_cpg.kinematics.HexaModel
    ready_q : array_like, shape (6, 3)
        Ready posture (rad).
    dz, dx : float
        Body height change and forward shift in the photograph posture (m).
    upper : float
        Largest pitch tried (rad).
    resolution : float
        Precision (rad).

    Returns
    -------
    float
        Pitch (rad); 0 if none is feasible.
    """
    ready_pose = BodyPose(0.0, model.standing_height)
    feet_world = ready_pose.to_footprint(model.forward_kinematics(np.asarray(ready_q)))

    def feasible(pitch):
        target = BodyPose(pitch, model.standing_height + dz, dx)
        feet = np.stack([ready_pose.blend(target, s).to_body(feet_world)
                         for s in np.linspace(0.0, 1.0, 21)])
        return model.inverse_kinematics(feet).ok

    if feasible(upper):
        return float(upper)
    lo, hi = 0.0, float(upper)
    if not feasible(lo):
        return 0.0
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if feasible(mid) else (lo, mid)
    return lo
