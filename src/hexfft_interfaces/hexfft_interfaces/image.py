"""sensor_msgs/Image and CameraInfo <-> numpy, without cv_bridge.

:func:`image_to_numpy` returns a view of the message's buffer (no copy), also when rows are
padded (``step > width * channels * bytes``) and for big-endian 16-bit data, whose values it
reads correctly through a big-endian dtype. :func:`numpy_to_image` makes one copy into the
message. Errors at the boundary are ValueErrors that name the problem.
"""

import array
import sys
import types

import numpy as np
from sensor_msgs.msg import CameraInfo, Image

ENCODINGS = {
    'rgb8': (np.uint8, 3),
    'bgr8': (np.uint8, 3),
    'rgba8': (np.uint8, 4),
    'bgra8': (np.uint8, 4),
    'mono8': (np.uint8, 1),
    'mono16': (np.uint16, 1),
    '8UC1': (np.uint8, 1),
    '8UC3': (np.uint8, 3),
    '8UC4': (np.uint8, 4),
    '16UC1': (np.uint16, 1),
    '32FC1': (np.float32, 1),
}
"""Supported encodings: (dtype, channels)."""

_HOST_IS_BIG_ENDIAN = sys.byteorder == 'big'


def _encoding_info(encoding):
    try:
        return ENCODINGS[encoding]
    except KeyError:
        raise ValueError(
            f'unsupported image encoding {encoding!r}; supported: {sorted(ENCODINGS)}') from None


def image_to_numpy(msg):
    """View a sensor_msgs/Image as a numpy array.

    Parameters
    ----------
    msg : sensor_msgs.msg.Image

    Returns
    -------
    numpy.ndarray
        Shape (height, width) for one channel, (height, width, channels) otherwise, sharing
        memory with ``msg.data``. Multi-byte data of a big-endian message has a big-endian
        dtype (values are right; call ``.astype`` for native order).

    Raises
    ------
    ValueError
        For an empty image, an unsupported encoding, a step too small for the width, or a data
        length that is not ``height * step``.
    """
    dtype, channels = _encoding_info(msg.encoding)
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    if height <= 0 or width <= 0:
        raise ValueError(f'empty image: {width}x{height}')
    item = np.dtype(dtype).itemsize
    row_bytes = width * channels * item
    if step < row_bytes:
        raise ValueError(f'step {step} is smaller than width x channels x bytes = {row_bytes} '
                         f'for {width} px of {msg.encoding}')
    if len(msg.data) != height * step:
        raise ValueError(f'image data has {len(msg.data)} bytes, expected height x step = '
                         f'{height} x {step} = {height * step}')
    rows = np.frombuffer(msg.data, dtype=np.uint8).reshape(height, step)[:, :row_bytes]
    if item > 1:
        order = '>' if msg.is_bigendian else '<'
        rows = rows.view(np.dtype(dtype).newbyteorder(order))
    else:
        rows = rows.view(dtype)
    if channels == 1:
        return rows.reshape(height, width)
    return rows.reshape(height, width, channels)


_DATA_SLOT = isinstance(getattr(Image, '_data', None), types.MemberDescriptorType)
"""Whether Image keeps ``data`` in the ``_data`` slot. The generated setter copies an
array('B') again (``array.array('B', value)``) unless ROS_PYTHON_CHECK_FIELDS is set: 2-3 ms for
a 1280x720 frame, so :func:`numpy_to_image` fills the slot itself when there is one."""


def numpy_to_image(image, encoding, stamp=None, frame_id='', buffer=None):
    """Build a sensor_msgs/Image from a numpy array (one copy).

    Parameters
    ----------
    image : numpy.ndarray
        Shape (height, width) or (height, width, channels) with the dtype of ``encoding``.
    encoding : str
        One of :data:`ENCODINGS`.
    stamp : builtin_interfaces.msg.Time, optional
    frame_id : str
    buffer : array.array, optional
        An ``array('B')`` to copy the pixels into and use as ``data`` (resized to fit). A
        publisher of large frames passes the same one every time: a fresh 2.8 MB buffer per
        1280x720 frame costs its page faults (2-3 ms on these machines), a reused one a copy.
        Only for messages that are published and dropped: the next call overwrites it.

    Returns
    -------
    sensor_msgs.msg.Image
        Rows unpadded (``step = width * channels * bytes``), ``is_bigendian`` from the dtype.

    Raises
    ------
    ValueError
        For an empty array, or a shape or dtype that does not fit the encoding.
    """
    dtype, channels = _encoding_info(encoding)
    arr = np.asarray(image)
    if arr.ndim == 3 and arr.shape[2] == 1 and channels == 1:
        arr = arr[:, :, 0]
    expected_ndim = 2 if channels == 1 else 3
    if arr.ndim != expected_ndim or (channels > 1 and arr.shape[2] != channels):
        raise ValueError(f'{encoding} needs shape (h, w{"" if channels == 1 else f", {channels}"})'
                         f', got {arr.shape}')
    if arr.size == 0:
        raise ValueError(f'empty image: shape {arr.shape}')
    if arr.dtype.newbyteorder('=') != np.dtype(dtype).newbyteorder('='):
        raise ValueError(f'{encoding} needs dtype {np.dtype(dtype).name}, got {arr.dtype}')
    big_endian = arr.dtype.byteorder == '>' or (arr.dtype.byteorder == '=' and _HOST_IS_BIG_ENDIAN)
    arr = np.ascontiguousarray(arr)
    msg = Image()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(arr.shape[0]), int(arr.shape[1])
    msg.encoding = encoding
    msg.is_bigendian = int(big_endian and arr.dtype.itemsize > 1)
    msg.step = int(arr.shape[1] * channels * arr.dtype.itemsize)
    if buffer is None:
        data = array.array('B')
    elif isinstance(buffer, array.array) and buffer.typecode == 'B':
        data = buffer
    else:
        raise ValueError("buffer must be an array.array('B')")
    pixels = memoryview(arr).cast('B')
    if len(data) == arr.nbytes:
        memoryview(data)[:] = pixels
    else:
        del data[:]
        data.frombytes(pixels)
    if _DATA_SLOT:
        msg._data = data
    else:
        msg.data = data
    return msg


def camera_info(width, height, fx, fy, cx, cy, stamp=None, frame_id='', distortion=None):
    """CameraInfo of a pinhole camera with a plumb_bob lens.

    Parameters
    ----------
    width, height : int
        Image size in pixels.
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels.

    distortion : sequence of 5 float, optional
        ``(k1, k2, p1, p2, k3)``; zero (an ideal pinhole) by default.

    Returns
    -------
    sensor_msgs.msg.CameraInfo
        ``plumb_bob`` model, identity rectification, P = [K | 0].
    """
    if width <= 0 or height <= 0 or fx <= 0 or fy <= 0:
        raise ValueError(f'camera_info needs positive size and focal lengths, got '
                         f'{width}x{height}, fx={fx}, fy={fy}')
    msg = CameraInfo()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.width, msg.height = int(width), int(height)
    msg.distortion_model = 'plumb_bob'
    d = [0.0] * 5 if distortion is None else [float(c) for c in distortion]
    if len(d) != 5 or not all(np.isfinite(d)):
        raise ValueError(f'camera_info distortion must be 5 finite numbers, got {distortion!r}')
    msg.d = d
    msg.k = [float(fx), 0.0, float(cx), 0.0, float(fy), float(cy), 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [float(fx), 0.0, float(cx), 0.0, 0.0, float(fy), float(cy), 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def intrinsics_from_camera_info(msg):
    """(fx, fy, cx, cy, width, height) of a CameraInfo; ValueError if K is unset."""
    k = np.asarray(msg.k, dtype=float)
    if k.shape != (9,) or k[0] <= 0 or k[4] <= 0:
        raise ValueError('CameraInfo has no valid K matrix')
    return float(k[0]), float(k[4]), float(k[2]), float(k[5]), int(msg.width), int(msg.height)
