"""``footfalls``: touchdowns as rows of a labelled std_msgs/Float64MultiArray.

A standard type keeps ``ros2 topic echo /footfalls`` readable on any ROS 2 machine: the layout
names the columns, and ``data`` holds the rows. Each message carries the touchdowns of one
instant (usually the three feet of a tripod).
"""

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

FOOTFALL_COLUMNS = ('t_s', 'leg', 'x_m', 'y_m', 'z_m', 'in_hole', 'margin_m')
"""Columns: time (s), canonical leg index, foot position in ``world`` (m), 1.0 if the foot is
in a hole else 0.0, and the signed distance (m) from the foot's edge to the nearest hole edge
(positive on solid ground)."""

ROW_LABEL = 'footfall'
COLUMN_LABEL = ','.join(FOOTFALL_COLUMNS)


def footfalls_to_msg(rows):
    """Pack touchdown rows into a Float64MultiArray.

    Parameters
    ----------
    rows : array_like, shape (N, 7)
        One row per touchdown, columns :data:`FOOTFALL_COLUMNS`.

    Returns
    -------
    std_msgs.msg.Float64MultiArray
    """
    arr = np.asarray(rows, dtype=np.float64)
    if arr.ndim == 1 and arr.size == len(FOOTFALL_COLUMNS):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != len(FOOTFALL_COLUMNS):
        raise ValueError(f'footfall rows must have shape (N, {len(FOOTFALL_COLUMNS)}), '
                         f'got {arr.shape}')
    n, m = arr.shape
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label=ROW_LABEL, size=n, stride=n * m),
        MultiArrayDimension(label=COLUMN_LABEL, size=m, stride=m),
    ]
    msg.data = arr.ravel().tolist()
    return msg


def footfalls_from_msg(msg):
    """Unpack a ``footfalls`` message into an (N, 7) array.

    Raises
    ------
    ValueError
        If the layout is not the footfall layout or the data length does not match it.
    """
    dims = msg.layout.dim
    if len(dims) != 2 or dims[1].label != COLUMN_LABEL:
        raise ValueError(f'not a footfalls message: layout must be ({ROW_LABEL}, {COLUMN_LABEL})')
    n, m = int(dims[0].size), int(dims[1].size)
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != n * m:
        raise ValueError(f'footfalls message declares {n}x{m} values but carries {data.size}')
    return data.reshape(n, m)
