"""What every simulated plant records and reports the same way (pure, no rclpy).

:class:`~hexfft_bringup.sim.fake_robot.FakeRobot` and
:class:`~hexfft_bringup.sim.mujoco_plant.MujocoPlant` keep their footfalls, the per-footfall
"fell in" flags and the body path as lists of rows; :class:`PlantRecords` turns them into the
arrays and summary figures the nodes and tools read, so both plants answer alike.
"""

import math

import numpy as np

from hexfft_interfaces.footfalls import FOOTFALL_COLUMNS

BODY_PATH_COLUMNS = ('t_s', 'x_m', 'y_m', 'z_m', 'roll_rad', 'pitch_rad', 'yaw_rad',
                     'stance_feet', 'support_margin_m')
"""Columns of :attr:`PlantRecords.body_path`: time, ``base_link`` position and attitude in
``world``, number of stance feet and the signed distance (m) of the body centre's ground
projection from the edge of the support polygon (positive inside, -inf with < 3 feet)."""


class PlantRecords:
    """Mixin: the footfall and body-path records of a plant.

    The plant keeps ``self._footfalls`` (rows of ``FOOTFALL_COLUMNS``), ``self._fell`` (bool per
    footfall), ``self._path`` (rows of :data:`BODY_PATH_COLUMNS`), ``self.time_s`` and a
    ``body_transform`` (4, 4) property.
    """

    @property
    def footfalls(self):
        """Every footfall so far, shape (N, 7), columns ``FOOTFALL_COLUMNS``."""
        return np.array(self._footfalls, dtype=np.float64).reshape(-1, len(FOOTFALL_COLUMNS))

    @property
    def footfall_fell_in(self):
        """Per footfall (N,) bool: the footprint lay wholly inside a hole and the foot fell in."""
        return np.array(self._fell, dtype=bool)

    @property
    def body_path(self):
        """Body path (M, 9), columns :data:`BODY_PATH_COLUMNS`, every ``path_log_period_s``."""
        return np.array(self._path, dtype=np.float64).reshape(-1, len(BODY_PATH_COLUMNS))

    def camera_pose(self, T_base_camera):
        """Pose ``T_world_camera`` (4, 4) of a camera rigidly mounted at ``T_base_camera``."""
        T = np.asarray(T_base_camera, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f'T_base_camera must be (4, 4), got {T.shape}')
        return self.body_transform @ T

    def footfall_summary(self):
        """The footfall figures of :meth:`summary` (plain Python types, JSON-ready)."""
        falls = self.footfalls
        return {
            'time_s': self.time_s,
            'footfalls': int(falls.shape[0]),
            'footfalls_in_holes': int(falls[:, 5].sum()) if falls.size else 0,
            'feet_fallen_in': int(np.count_nonzero(self._fell)),
            'min_margin_m': float(falls[:, 6].min()) if falls.size else math.nan,
        }
