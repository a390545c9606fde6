"""Legs and joints: the one table that names them and maps them to the paper and to HEXA.

Canonical order
---------------
Every array over legs in hexfft has the leg order of :data:`LEGS`, and every array over the 18
joints is leg-major in the order of :data:`JOINT_NAMES` (``lf_coxa, lf_femur, lf_tibia, rf_coxa,
...``). A (6, 3) array indexes ``[leg, joint]``; its leg-major flattening is the (18,) array.

===== ============== ===================== ======== ========
index leg            paper leg (Eqs. 13-15) HEXA leg tripod
===== ============== ===================== ======== ========
0     lf left-front  1                      0        A
1     rf right-front 2                      1        B
2     lm left-middle 3                      5        B
3     rm right-middle 4                     2        A
4     lr left-rear   5                      4        A
5     rr right-rear  6                      3        B
===== ============== ===================== ======== ========

Joints per leg: ``coxa`` (HEXA joint 0, yaw), ``femur`` (HEXA joint 1), ``tibia`` (HEXA joint 2).

The paper's inconsistency
-------------------------
Eqs. 13-15 of the paper do not agree on a leg numbering. Its vectors
``a = [0.22 0.22 0.32 0.22 0.22 0.32]`` and ``c_x0 = [-pi/4 -pi/4 0 pi/4 pi/4 0]`` put the middle
legs at positions 3 and 6, but its coupling matrix K (Eq. 14) groups legs {1, 4, 5} against
{2, 3, 6}, which is a proper tripod (front, middle and rear legs on alternating sides) only when
1 = left-front, 2 = right-front, 3 = left-middle, 4 = right-middle, 5 = left-rear and
6 = right-rear (the numbering of the Snake Monster code the CPG comes from). hexfft keeps K as
printed and uses that numbering; the per-leg vectors are derived again in it by ``hexfft_cpg``
(middle legs at indices 2 and 3), not copied from the paper.

HEXA's own numbering (MIND SDK) runs round the body: 0 = left-front, 1 = right-front,
2 = right-middle, 3 = right-rear, 4 = left-rear, 5 = left-middle.
"""

import array

import numpy as np
from sensor_msgs.msg import JointState

LEGS = ('lf', 'rf', 'lm', 'rm', 'lr', 'rr')
"""Canonical leg order (left/right front, middle, rear)."""

LEG_DESCRIPTIONS = ('left-front', 'right-front', 'left-middle', 'right-middle', 'left-rear',
                    'right-rear')

JOINTS = ('coxa', 'femur', 'tibia')
"""Joints of one leg, from the body outwards (HEXA joints 0, 1, 2)."""

JOINT_NAMES = tuple(f'{leg}_{joint}' for leg in LEGS for joint in JOINTS)
"""The 18 joint names in canonical, leg-major order."""

NUM_LEGS = len(LEGS)
NUM_JOINTS = len(JOINT_NAMES)

PAPER_LEG_NUMBER = (1, 2, 3, 4, 5, 6)
"""Paper leg number (1-based, Eq. 14) of each canonical leg."""

HEXA_LEG_INDEX = (0, 1, 5, 2, 4, 3)
"""HEXA (MIND SDK) leg index of each canonical leg."""

HEXA_JOINT_INDEX = (0, 1, 2)
"""HEXA joint index of coxa, femur and tibia."""

TRIPOD_A = (0, 3, 4)
"""lf, rm, lr: paper legs {1, 4, 5}."""

TRIPOD_B = (1, 2, 5)
"""rf, lm, rr: paper legs {2, 3, 6}."""

LEG_SIDE = (1, -1, 1, -1, 1, -1)
"""+1 for a left leg (+y in base_link), -1 for a right leg."""

_INDEX_OF_NAME = {name: i for i, name in enumerate(JOINT_NAMES)}


def _as_joint_array(values, what):
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape not in ((NUM_LEGS, len(JOINTS)), (NUM_JOINTS,)):
        raise ValueError(f'{what} must have shape (6, 3) or (18,), got {arr.shape}')
    return np.ascontiguousarray(arr.reshape(NUM_JOINTS))


def _doubles(arr):
    out = array.array('d')
    out.frombytes(arr.tobytes())
    return out


def joint_state_from_array(positions, stamp=None, velocities=None, efforts=None):
    """Build the 18-joint JointState in canonical order.

    Parameters
    ----------
    positions : array_like, shape (6, 3) or (18,)
        Joint angles in radians, ``[leg, joint]`` in canonical order.
    stamp : builtin_interfaces.msg.Time, optional
        Header stamp; left at zero when not given.
    velocities, efforts : array_like, shape (6, 3) or (18,), optional
        Joint velocities (rad/s) and efforts (N m).

    Returns
    -------
    sensor_msgs.msg.JointState
    """
    msg = JointState()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.name = list(JOINT_NAMES)
    msg.position = _doubles(_as_joint_array(positions, 'positions'))
    if velocities is not None:
        msg.velocity = _doubles(_as_joint_array(velocities, 'velocities'))
    if efforts is not None:
        msg.effort = _doubles(_as_joint_array(efforts, 'efforts'))
    return msg


def _field_in_canonical_order(msg, field, order):
    values = getattr(msg, field)
    if len(values) != len(msg.name):
        raise ValueError(f'JointState has {len(msg.name)} names but {len(values)} {field} values')
    arr = np.asarray(values, dtype=np.float64)
    return arr if order is None else arr[order]


def joint_order(names):
    """Index array that reorders values given under ``names`` into canonical order.

    Parameters
    ----------
    names : sequence of str
        Joint names as they appear in a message.

    Returns
    -------
    numpy.ndarray of int, shape (18,), or None
        ``None`` when ``names`` is already canonical (no reordering needed).

    Raises
    ------
    ValueError
        If a name is unknown or duplicated, or a joint is missing.
    """
    names = tuple(names)
    if names == JOINT_NAMES:
        return None
    unknown = sorted({n for n in names if n not in _INDEX_OF_NAME})
    if unknown:
        raise ValueError(f'unknown joint names {unknown}; expected names from {JOINT_NAMES}')
    seen = set()
    duplicated = sorted({n for n in names if n in seen or seen.add(n)})
    if duplicated:
        raise ValueError(f'duplicated joint names {duplicated}')
    missing = [n for n in JOINT_NAMES if n not in seen]
    if missing:
        raise ValueError(f'missing joints {missing}')
    where = {n: i for i, n in enumerate(names)}
    return np.array([where[n] for n in JOINT_NAMES])


def array_from_joint_state(msg, field='position', allow_nonfinite=False):
    """Read one field of an 18-joint JointState into a canonical (6, 3) array.

    Parameters
    ----------
    msg : sensor_msgs.msg.JointState
        Names may come in any order; all 18 must be there exactly once.
    field : {'position', 'velocity', 'effort'}
        Which field to read.
    allow_nonfinite : bool
        Accept NaN and infinite values (rejected by default: a command must be a number).

    Returns
    -------
    numpy.ndarray, shape (6, 3)
        Values in canonical ``[leg, joint]`` order (radians for positions).

    Raises
    ------
    ValueError
        On missing, duplicated or unknown names, a length that does not match the names, or
        non-finite values.
    """
    if field not in ('position', 'velocity', 'effort'):
        raise ValueError(f"field must be 'position', 'velocity' or 'effort', got {field!r}")
    order = joint_order(msg.name)
    arr = _field_in_canonical_order(msg, field, order)
    if not allow_nonfinite and not np.all(np.isfinite(arr)):
        bad = [JOINT_NAMES[i] for i in np.flatnonzero(~np.isfinite(arr))]
        raise ValueError(f'non-finite {field} for joints {bad}')
    return arr.reshape(NUM_LEGS, len(JOINTS))
