"""hexfft joint commands in a ros2_control controller's joint order, signs and zero offsets.

A ``forward_command_controller/ForwardCommandController`` (``position_controllers/
JointGroupPositionController``) takes a ``std_msgs/Float64MultiArray`` whose ``data[i]`` is the
position (rad) of the i-th joint of its ``joints`` parameter. :class:`ControllerJointMap` maps
the 18 canonical hexfft joints (:data:`hexfft_interfaces.joints.JOINT_NAMES`) to that order:
``command[i] = signs[i] * q[source[i]] + offsets_rad[i]``, for a robot whose joints are named,
turned or zeroed differently. A joint trajectory controller takes the same order as the
``joint_names`` of a ``trajectory_msgs/JointTrajectory``.

The map can come from one robot file (:func:`load_robot_file`, example
``config/robot_generic_hexapod.yaml``)::

    robot: my_hexapod                 # free text, for logs
    joints:                           # the controller's joints, in its order
      - {name: leg1_coxa_joint, follows: rf_coxa, sign: -1, offset_rad: 0.0}
      - {name: leg1_femur_joint, follows: rf_femur}          # sign 1, offset 0 by default
      ...

``follows`` defaults to ``name`` (then a hexfft joint name), ``sign`` to +1, ``offset_rad`` to 0.
"""

import math
import pathlib

import numpy as np
import yaml

from hexfft_interfaces.joints import JOINT_NAMES


class ControllerJointMap:
    """Canonical hexfft joint angles -> a controller's command vector.

    Parameters
    ----------
    joints : sequence of str
        The controller's joint names, in its order (N of them, N <= 18).
    source_joints : sequence of str, optional
        The hexfft joint each controller joint follows (default: ``joints`` themselves, which
        must then be hexfft names).
    signs : sequence of float, optional
        +1 or -1 per controller joint (default all +1).
    offsets_rad : sequence of float, optional
        Added after the sign (rad; default 0): the controller's zero minus hexfft's.

    Raises
    ------
    ValueError
        For lengths that differ, unknown or repeated names, signs other than +-1 or non-finite
        offsets.
    """

    def __init__(self, joints, source_joints=None, signs=None, offsets_rad=None):
        self.joints = tuple(str(j) for j in joints)
        n = len(self.joints)
        if n == 0 or len(set(self.joints)) != n:
            raise ValueError(f'joints must be distinct names, got {self.joints}')
        source = self.joints if source_joints is None or len(source_joints) == 0 \
            else tuple(source_joints)
        signs = np.ones(n) if signs is None or len(signs) == 0 else np.asarray(signs, float)
        offsets = np.zeros(n) if offsets_rad is None or len(offsets_rad) == 0 \
            else np.asarray(offsets_rad, float)
        for name, values in (('source_joints', source), ('signs', signs),
                             ('offsets_rad', offsets)):
            if len(values) != n:
                raise ValueError(f'{name} has {len(values)} entries, joints has {n}')
        unknown = [s for s in source if s not in JOINT_NAMES]
        if unknown:
            raise ValueError(f'source joints {unknown} are not hexfft joints {JOINT_NAMES}')
        if len(set(source)) != n:
            raise ValueError('a hexfft joint drives two controller joints')
        if not np.all(np.isin(signs, (-1.0, 1.0))):
            raise ValueError(f'signs must be +1 or -1, got {signs.tolist()}')
        if not all(math.isfinite(v) for v in offsets):
            raise ValueError('offsets_rad must be finite')
        self.source_index = np.array([JOINT_NAMES.index(s) for s in source])
        self.signs = signs
        self.offsets_rad = offsets

    def command(self, canonical_q):
        """The controller's command vector.

        Parameters
        ----------
        canonical_q : array_like, shape (6, 3) or (18,)
            Joint angles (rad) in canonical order.

        Returns
        -------
        numpy.ndarray, shape (N,)
            Positions (rad) in the controller's joint order.
        """
        q = np.asarray(canonical_q, dtype=float).ravel()
        if q.size != len(JOINT_NAMES):
            raise ValueError(f'expected {len(JOINT_NAMES)} joint angles, got {q.size}')
        return self.signs * q[self.source_index] + self.offsets_rad


_ROBOT_JOINT_KEYS = {'name', 'follows', 'sign', 'offset_rad'}


def robot_map_from_mapping(data, source='robot file'):
    """A :class:`ControllerJointMap` from the mapping of a robot file.

    Parameters
    ----------
    data : dict
        ``{'robot': str (optional), 'joints': [{'name', 'follows', 'sign', 'offset_rad'}, ...]}``
        (``follows``, ``sign`` and ``offset_rad`` optional).
    source : str
        What to name in error messages (the file).

    Returns
    -------
    ControllerJointMap

    Raises
    ------
    ValueError
        For a missing or empty ``joints`` list, unknown keys, or a map
        :class:`ControllerJointMap` rejects.
    """
    if not isinstance(data, dict) or not isinstance(data.get('joints'), list) \
            or not data['joints']:
        raise ValueError(f'{source}: needs a non-empty list "joints" of '
                         '{name, follows, sign, offset_rad} entries')
    unknown = set(data) - {'robot', 'joints'}
    if unknown:
        raise ValueError(f'{source}: unknown keys {sorted(unknown)} (known: robot, joints)')
    names, follows, signs, offsets = [], [], [], []
    for i, entry in enumerate(data['joints']):
        if not isinstance(entry, dict) or 'name' not in entry:
            raise ValueError(f'{source}: joints[{i}] must be a mapping with a "name"')
        extra = set(entry) - _ROBOT_JOINT_KEYS
        if extra:
            raise ValueError(f'{source}: joints[{i}] has unknown keys {sorted(extra)} '
                             f'(known: {sorted(_ROBOT_JOINT_KEYS)})')
        names.append(str(entry['name']))
        follows.append(str(entry.get('follows', entry['name'])))
        try:
            signs.append(float(entry.get('sign', 1.0)))
            offsets.append(float(entry.get('offset_rad', 0.0)))
        except (TypeError, ValueError):
            raise ValueError(f'{source}: joints[{i}] sign and offset_rad must be numbers') \
                from None
    try:
        return ControllerJointMap(names, follows, signs, offsets)
    except ValueError as exc:
        raise ValueError(f'{source}: {exc}') from None


def load_robot_file(path):
    """Read a robot file (format in the module docstring).

    Parameters
    ----------
    path : str or pathlib.Path
        YAML file.

    Returns
    -------
    ControllerJointMap

    Raises
    ------
    ValueError
        For a file that is missing, not YAML or not a valid map.
    """
    path = pathlib.Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ValueError(f'robot file {path}: {exc.strerror}') from None
    except yaml.YAMLError as exc:
        raise ValueError(f'robot file {path}: not YAML ({exc})') from None
    return robot_map_from_mapping(data, source=f'robot file {path}')
