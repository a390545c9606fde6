"""ROS camera_info YAML: the file ``camera_calibration`` writes and ``camera_info_manager`` reads.

Pure (no rclpy). The layout is the one of ``ros2 run camera_calibration cameracalibrator``::

    image_width: 640
    image_height: 480
    camera_name: hexa_camera
    camera_matrix:
      rows: 3
      cols: 3
      data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]
    distortion_model: plumb_bob
    distortion_coefficients:
      rows: 1
      cols: 5
      data: [k1, k2, p1, p2, k3]
    rectification_matrix:
      rows: 3
      cols: 3
      data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
    projection_matrix:
      rows: 3
      cols: 4
      data: [fx', 0, cx', 0, 0, fy', cy', 0, 0, 0, 1, 0]

:func:`read_camera_info` and :func:`write_camera_info` convert it to and from
:class:`CameraInfoFile`; :meth:`CameraInfoFile.intrinsics` gives the
:class:`~hexfft_perception.camera.CameraIntrinsics` the renderer and perception use.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from .camera import CameraIntrinsics

__all__ = [
    'CameraInfoError',
    'CameraInfoFile',
    'DISTORTION_MODELS',
    'read_camera_info',
    'write_camera_info',
]

DISTORTION_MODELS = {'plumb_bob': (4, 5), 'rational_polynomial': (8,)}
"""Distortion models this package can undistort (OpenCV's ``distCoeffs``), and their lengths."""


class CameraInfoError(ValueError):
    """A camera_info file is missing, unreadable or not usable; the message says why."""


def _matrix(name, value, shape):
    arr = np.asarray(value, dtype=np.float64)
    if arr.size != shape[0] * shape[1] or not np.all(np.isfinite(arr)):
        raise CameraInfoError(f'{name} must be {shape[0]}x{shape[1]} finite numbers, got '
                              f'{np.size(value)} values')
    arr = arr.reshape(shape).copy()
    arr.setflags(write=False)
    return arr


@dataclasses.dataclass(frozen=True, eq=False)
class CameraInfoFile:
    """The contents of a camera_info YAML file (a monocular camera).

    Attributes
    ----------
    width, height : int
        Image size (px).
    camera_matrix : numpy.ndarray, shape (3, 3)
        K.
    distortion : numpy.ndarray, shape (N,)
        Coefficients of ``distortion_model`` (plumb_bob: k1, k2, p1, p2[, k3]).
    distortion_model : str
        ``plumb_bob`` or ``rational_polynomial``.
    rectification_matrix : numpy.ndarray, shape (3, 3)
        R (identity for a monocular camera).
    projection_matrix : numpy.ndarray, shape (3, 4)
        P: the camera matrix of the rectified image and, for stereo, the baseline.
    camera_name : str
    """

    width: int
    height: int
    camera_matrix: np.ndarray
    distortion: np.ndarray
    distortion_model: str = 'plumb_bob'
    rectification_matrix: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    projection_matrix: np.ndarray | None = None
    camera_name: str = 'camera'

    def __post_init__(self):
        for name in ('width', 'height'):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value <= 0:
                raise CameraInfoError(f'{name} must be a positive integer, got {value!r}')
            object.__setattr__(self, name, int(value))
        k = _matrix('camera_matrix', self.camera_matrix, (3, 3))
        if not (k[0, 0] > 0 and k[1, 1] > 0 and k[2, 2] == 1 and k[1, 0] == 0
                and k[2, 0] == 0 and k[2, 1] == 0):
            raise CameraInfoError(f'camera_matrix must be [fx, s, cx, 0, fy, cy, 0, 0, 1] with '
                                  f'fx, fy > 0, got {k.ravel().tolist()}')
        object.__setattr__(self, 'camera_matrix', k)
        if self.distortion_model not in DISTORTION_MODELS:
            raise CameraInfoError(
                f'distortion_model {self.distortion_model!r} is not supported; use one of '
                f'{sorted(DISTORTION_MODELS)} (a fisheye "equidistant" lens needs another '
                f'model)')
        d = np.asarray(self.distortion, dtype=np.float64).ravel()
        lengths = DISTORTION_MODELS[self.distortion_model]
        if d.size not in lengths or not np.all(np.isfinite(d)):
            raise CameraInfoError(f'{self.distortion_model} needs '
                                  f'{" or ".join(map(str, lengths))} finite distortion '
                                  f'coefficients, got {d.size}')
        d = d.copy()
        d.setflags(write=False)
        object.__setattr__(self, 'distortion', d)
        r = _matrix('rectification_matrix', self.rectification_matrix, (3, 3))
        object.__setattr__(self, 'rectification_matrix', r)
        p = (np.hstack([k, np.zeros((3, 1))]) if self.projection_matrix is None
             else self.projection_matrix)
        object.__setattr__(self, 'projection_matrix', _matrix('projection_matrix', p, (3, 4)))
        object.__setattr__(self, 'camera_name', str(self.camera_name))

    @property
    def size(self):
        """``(width, height)``."""
        return (self.width, self.height)

    def check_monocular(self, source='camera_info'):
        """Raise CameraInfoError unless R is the identity (a stereo rectification is not
        handled here: the bird's-eye view is made from one camera)."""
        if not np.allclose(self.rectification_matrix, np.eye(3), atol=1e-9):
            raise CameraInfoError(f'{source}: rectification_matrix is not the identity (a '
                                  f'stereo camera); give the monocular calibration')

    def intrinsics(self):
        """The :class:`~hexfft_perception.camera.CameraIntrinsics` of this camera.

        Raises
        ------
        CameraInfoError
            For a skewed K or a model other than plumb_bob (the renderer's lens).
        """
        k = self.camera_matrix
        if k[0, 1] != 0:
            raise CameraInfoError('camera_matrix has a skew term; CameraIntrinsics has none')
        if self.distortion_model != 'plumb_bob':
            raise CameraInfoError(f'CameraIntrinsics models plumb_bob only, not '
                                  f'{self.distortion_model}')
        d = np.zeros(5)
        d[:self.distortion.size] = self.distortion
        return CameraIntrinsics(self.width, self.height, k[0, 0], k[1, 1], k[0, 2], k[1, 2],
                                tuple(float(c) for c in d))

    @classmethod
    def from_intrinsics(cls, intrinsics, camera_name='camera', projection_matrix=None):
        """A camera_info of :class:`~hexfft_perception.camera.CameraIntrinsics` (plumb_bob)."""
        return cls(intrinsics.width, intrinsics.height, intrinsics.matrix,
                   intrinsics.distortion_coefficients, 'plumb_bob', np.eye(3),
                   projection_matrix, camera_name)

    def to_dict(self):
        """The camera_info YAML layout (plain Python)."""
        def block(arr):
            rows, cols = (1, arr.size) if arr.ndim == 1 else arr.shape
            return {'rows': int(rows), 'cols': int(cols),
                    'data': [float(v) for v in np.ravel(arr)]}

        return {
            'image_width': self.width,
            'image_height': self.height,
            'camera_name': self.camera_name,
            'camera_matrix': block(self.camera_matrix),
            'distortion_model': self.distortion_model,
            'distortion_coefficients': block(self.distortion),
            'rectification_matrix': block(self.rectification_matrix),
            'projection_matrix': block(self.projection_matrix),
        }

    @classmethod
    def from_dict(cls, data, source='camera_info'):
        """Inverse of :meth:`to_dict`, validating every field."""
        if not isinstance(data, dict):
            raise CameraInfoError(f'{source} is not a camera_info YAML mapping')

        def block(name, shape):
            entry = data.get(name)
            if not isinstance(entry, dict) or 'data' not in entry:
                raise CameraInfoError(f'{source}: {name} needs rows, cols and data')
            rows, cols = entry.get('rows'), entry.get('cols')
            values = entry['data']
            if not isinstance(values, list) or rows is None or cols is None or \
                    int(rows) * int(cols) != len(values):
                raise CameraInfoError(f'{source}: {name} has rows {rows} x cols {cols} but '
                                      f'{len(values) if isinstance(values, list) else "no"} '
                                      f'data values')
            if shape is not None and (int(rows), int(cols)) != shape:
                raise CameraInfoError(f'{source}: {name} must be {shape[0]}x{shape[1]}, got '
                                      f'{rows}x{cols}')
            return values

        missing = [key for key in ('image_width', 'image_height', 'camera_matrix',
                                   'distortion_model', 'distortion_coefficients')
                   if key not in data]
        if missing:
            raise CameraInfoError(f'{source} lacks {", ".join(missing)}: not a camera_info '
                                  f'file (write one with python -m hexfft_perception.calibrate '
                                  f'--intrinsics, or ros2 run camera_calibration '
                                  f'cameracalibrator)')
        try:
            return cls(
                width=data['image_width'], height=data['image_height'],
                camera_matrix=block('camera_matrix', (3, 3)),
                distortion=block('distortion_coefficients', None),
                distortion_model=str(data['distortion_model']),
                rectification_matrix=(block('rectification_matrix', (3, 3))
                                      if 'rectification_matrix' in data else np.eye(3)),
                projection_matrix=(block('projection_matrix', (3, 4))
                                   if 'projection_matrix' in data else None),
                camera_name=data.get('camera_name') or 'camera')
        except CameraInfoError as exc:
            raise CameraInfoError(f'{source}: {exc}') from None
        except (TypeError, ValueError) as exc:
            raise CameraInfoError(f'{source} is invalid: {exc}') from exc


def read_camera_info(path):
    """Read a camera_info YAML file.

    Returns
    -------
    CameraInfoFile

    Raises
    ------
    CameraInfoError
        When the file is missing, unreadable or not a usable camera_info.
    """
    path = Path(path).expanduser()
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise CameraInfoError(f'camera_info file {path} does not exist') from None
    except (OSError, yaml.YAMLError) as exc:
        raise CameraInfoError(f'cannot read camera_info file {path}: {exc}') from exc
    return CameraInfoFile.from_dict(data, source=str(path))


def write_camera_info(path, info):
    """Write ``info`` (:class:`CameraInfoFile`) as camera_info YAML, atomically."""
    if not isinstance(info, CameraInfoFile):
        raise ValueError(f'info must be a CameraInfoFile, got {type(info).__name__}')
    path = Path(path)
    data = info.to_dict()
    # The layout camera_calibration writes: scalars, then each matrix in block style with its
    # data as one flow-style list.
    lines = [f'image_width: {data["image_width"]}', f'image_height: {data["image_height"]}',
             f'camera_name: {yaml.safe_dump(data["camera_name"]).splitlines()[0]}']
    for key in ('camera_matrix', 'distortion_model', 'distortion_coefficients',
                'rectification_matrix', 'projection_matrix'):
        value = data[key]
        if isinstance(value, str):
            lines.append(f'{key}: {value}')
            continue
        numbers = ', '.join(_number(v) for v in value['data'])
        lines += [f'{key}:', f'  rows: {value["rows"]}', f'  cols: {value["cols"]}',
                  f'  data: [{numbers}]']
    text = '\n'.join(lines) + '\n'
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix='.' + path.name, dir=path.parent)
    try:
        with os.fdopen(fd, 'w') as handle:
            handle.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _number(value):
    # repr round-trips a float exactly; integers stay short (1, 0) as camera_calibration's.
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f'camera_info values must be finite, got {value}')
    return repr(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)
