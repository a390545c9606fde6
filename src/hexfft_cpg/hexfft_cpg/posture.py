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

Unidirectional approach. A hobby servo settles up to half its deadband short of its command, and
its gear play leaves the output up to half the backlash behind the motor, on the side it came
from: the settled joint angle depends on the direction each joint last moved, and so does the
camera pose. With an ``approach`` (a :class:`BodyPose` offset) the transition goes to the pose
beyond the target by that offset, and its last move (:meth:`PhotographPosture.approach_joints_at`)
comes back to the target, every foot still fixed; every joint then arrives from one side that
the posture fixes, by at least ``min_travel`` (more than backlash plus deadband takes up both),
so the settled pose repeats whatever the gait did before. A body offset is the only way to
move the joints with the feet fixed (six body coordinates decide all 18 joints): raising the
body moves every femur and tibia, and a yaw every coxa, with the same sign from every pause.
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
    approach : BodyPose, optional
        Offset of the approach's start from ``target`` (each field added; ``pitch`` and
        ``height`` included): the transition ends at ``target + approach`` and the last move
        comes back to ``target`` (module docstring). None: straight to the target.
    min_travel : float
        Least travel (rad) every joint must make, in one direction, in the last move (the
        servos' backlash plus deadband, and a margin); only with ``approach``.

    Raises
    ------
    ValueError
        If the photograph posture, or any pose on the way, cannot keep every foot in place
        within the joint limits (the message gives the largest feasible pitch), or a joint
        travels less than ``min_travel`` or not in one direction in the approach.
    """

    def __init__(self, model, ready_q, target, explain=True, approach=None, min_travel=0.0):
        self.model = model
        self.ready_q = np.array(ready_q, dtype=np.float64)
        if self.ready_q.shape != (6, 3):
            raise ValueError(f'ready_q must have shape (6, 3), got {self.ready_q.shape}')
        self.ready_pose = BodyPose(pitch=0.0, height=model.standing_height)
        self.target = target
        self.feet_world = self.ready_pose.to_footprint(model.forward_kinematics(self.ready_q))
        self.approach_start = None if approach is None else BodyPose(**{
            field.name: getattr(target, field.name) + getattr(approach, field.name)
            for field in dataclasses.fields(BodyPose)})
        """BodyPose where the approach starts (None: no approach)."""
        fractions = np.linspace(0.0, 1.0, 41)
        solution = self._solve(fractions)
        if solution.ok and approach is not None:
            solution = self._solve(fractions, self.approach_start)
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
        self.approach_travel = None
        """Joint travel (6, 3) rad of the approach's last move (None: no approach)."""
        if approach is not None:
            self._check_approach(float(min_travel))

    def _check_approach(self, min_travel):
        """Every joint moves one way, by at least ``min_travel``, in the approach's last move."""
        solution = self._approach_solve(np.linspace(0.0, 1.0, 21))
        if not solution.ok:
            raise ValueError('photograph approach infeasible: '
                             f'{"; ".join(solution.describe()[:3])}')
        path = solution.q
        self.approach_travel = path[-1] - path[0]
        steps = np.diff(path, axis=0)
        one_way = np.all(steps * np.sign(self.approach_travel) >= -1e-9, axis=0)
        short = np.abs(self.approach_travel) < min_travel
        if short.any() or not one_way.all():
            leg, joint = np.argwhere(short | ~one_way)[0]
            raise ValueError(
                f'photograph approach moves joint {joint} of leg {leg} by '
                f'{abs(self.approach_travel[leg, joint]):.4f} rad'
                f'{"" if one_way[leg, joint] else " and not in one direction"}; it must move '
                f'every joint one way by at least {min_travel:.4f} rad (backlash + deadband): '
                f'raise the approach offsets')

    @property
    def has_approach(self):
        """bool: the transition ends with the unidirectional approach."""
        return self.approach_start is not None

    def pose_at(self, s):
        """BodyPose a fraction ``s`` (0 ready .. 1 photograph) of the way."""
        return self.ready_pose.blend(self.target, float(s))

    def _solve(self, fractions, end=None):
        end = self.target if end is None else end
        poses = [self.ready_pose.blend(end, float(s)) for s in np.atleast_1d(fractions)]
        feet = np.stack([pose.to_body(self.feet_world) for pose in poses])
        return self.model.inverse_kinematics(feet)

    def _approach_solve(self, fractions):
        poses = [self.approach_pose_at(a) for a in np.atleast_1d(fractions)]
        feet = np.stack([pose.to_body(self.feet_world) for pose in poses])
        return self.model.inverse_kinematics(feet)

    def entry_joints_at(self, s):
        """Joint angles (6, 3) rad a fraction ``s`` in [0, 1] of the way from the ready
        posture to where the transition in ends: the approach's start, or the target
        without an approach (:meth:`joints_at`)."""
        if not self.has_approach:
            return self.joints_at(s)
        s = float(s)
        if not 0.0 <= s <= 1.0:
            raise ValueError(f's must be in [0, 1], got {s}')
        if s == 0.0:
            return self.ready_q.copy()
        solution = self._solve([s], self.approach_start)
        solution.raise_if_invalid()
        return solution.q[0]

    def approach_joints_at(self, a):
        """Joint angles (6, 3) rad a fraction ``a`` in [0, 1] of the approach's last move
        (0: its start, 1: the photograph posture, exactly :meth:`joints_at` ``(1)``)."""
        if not self.has_approach:
            raise ValueError('this photograph posture has no approach')
        a = float(a)
        if not 0.0 <= a <= 1.0:
            raise ValueError(f'a must be in [0, 1], got {a}')
        if a == 1.0:
            return self.joints_at(1.0)
        solution = self._approach_solve([a])
        solution.raise_if_invalid()
        return solution.q[0]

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

    def entry_pose_at(self, s):
        """BodyPose a fraction ``s`` of the way in, to where :meth:`entry_joints_at` ends."""
        end = self.target if self.approach_start is None else self.approach_start
        return self.ready_pose.blend(end, float(s))

    def approach_pose_at(self, a):
        """BodyPose a fraction ``a`` of the approach's last move (:meth:`approach_joints_at`)."""
        if not self.has_approach:
            raise ValueError('this photograph posture has no approach')
        return self.approach_start.blend(self.target, float(a))

    def slippage(self, q, s=None, pose=None):
        """Distance of each foot from its ready position (m) for joints ``q`` at fraction ``s``.

        Parameters
        ----------
        q : array_like, shape (6, 3)
            Joint angles (rad) as commanded.
        s : float, optional
            Body-pose fraction (:meth:`pose_at`) the joints are meant for.
        pose : BodyPose, optional
            Or the body pose itself (:meth:`entry_pose_at`, :meth:`approach_pose_at`).

        Returns
        -------
        numpy.ndarray, shape (6,)
        """
        if (s is None) == (pose is None):
            raise ValueError('give one of s and pose')
        pose = self.pose_at(s) if pose is None else pose
        feet = pose.to_footprint(self.model.forward_kinematics(q))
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
