"""Image <-> numpy conversions: round trips, padding, endianness, and clear errors."""

import array

import numpy as np
import numpy.testing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import Image

from hexfft_interfaces.image import (
    ENCODINGS,
    camera_info,
    image_to_numpy,
    intrinsics_from_camera_info,
    numpy_to_image,
)

RNG = np.random.default_rng(7)


def _random_image(encoding, height=5, width=7):
    dtype, channels = ENCODINGS[encoding]
    shape = (height, width) if channels == 1 else (height, width, channels)
    if np.issubdtype(dtype, np.floating):
        return RNG.standard_normal(shape).astype(dtype)
    return RNG.integers(0, np.iinfo(dtype).max, shape, dtype=dtype, endpoint=True)


@pytest.mark.parametrize('encoding', sorted(ENCODINGS))
def test_round_trip_every_encoding(encoding):
    image = _random_image(encoding)
    msg = numpy_to_image(image, encoding, frame_id='cam')
    assert msg.encoding == encoding
    assert msg.header.frame_id == 'cam'
    assert msg.step == image.shape[1] * image.itemsize * (1 if image.ndim == 2 else image.shape[2])
    npt.assert_array_equal(image_to_numpy(msg), image)


def test_view_is_zero_copy():
    msg = numpy_to_image(_random_image('rgb8', 48, 64), 'rgb8')
    view = image_to_numpy(msg)
    assert np.shares_memory(view, np.frombuffer(msg.data, dtype=np.uint8))


def _padded_message(image, encoding, pad, big_endian=False):
    height, width = image.shape[:2]
    row = image.reshape(height, -1)
    if big_endian:
        row = row.astype(row.dtype.newbyteorder('>'))
    raw = np.frombuffer(row.tobytes(), np.uint8).reshape(height, -1)
    padded = np.concatenate([raw, np.full((height, pad), 0xAB, np.uint8)], axis=1)
    msg = Image(height=height, width=width, encoding=encoding, is_bigendian=int(big_endian),
                step=padded.shape[1])
    msg.data = array.array('B', padded.tobytes())
    return msg


@pytest.mark.parametrize('encoding', ['rgb8', 'bgra8', 'mono8', 'mono16'])
def test_row_padding_is_skipped(encoding):
    image = _random_image(encoding, 6, 9)
    view = image_to_numpy(_padded_message(image, encoding, pad=5 if encoding != 'mono16' else 6))
    npt.assert_array_equal(view, image)


def test_big_endian_mono16_reads_the_right_values():
    image = _random_image('mono16', 4, 3)
    view = image_to_numpy(_padded_message(image, 'mono16', pad=2, big_endian=True))
    npt.assert_array_equal(view.astype(np.uint16), image)
    msg = numpy_to_image(image.astype('>u2'), 'mono16')
    assert msg.is_bigendian == 1
    npt.assert_array_equal(image_to_numpy(msg), image)


@settings(max_examples=40, deadline=None)
@given(height=st.integers(1, 12), width=st.integers(1, 12), pad=st.integers(0, 9),
       encoding=st.sampled_from(['rgb8', 'bgr8', 'rgba8', 'bgra8', 'mono8']),
       seed=st.integers(0, 2**16))
def test_property_padded_round_trip(height, width, pad, encoding, seed):
    dtype, channels = ENCODINGS[encoding]
    shape = (height, width) if channels == 1 else (height, width, channels)
    image = np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)
    npt.assert_array_equal(image_to_numpy(_padded_message(image, encoding, pad)), image)
    npt.assert_array_equal(image_to_numpy(numpy_to_image(image, encoding)), image)


def test_unsupported_encoding_is_named():
    msg = numpy_to_image(_random_image('rgb8'), 'rgb8')
    msg.encoding = 'yuv422_yuy2'
    with pytest.raises(ValueError, match="unsupported image encoding 'yuv422_yuy2'"):
        image_to_numpy(msg)


def test_truncated_data_is_reported():
    msg = numpy_to_image(_random_image('rgb8', 8, 8), 'rgb8')
    msg.data = msg.data[:-10]
    with pytest.raises(ValueError, match='expected height x step'):
        image_to_numpy(msg)


def test_empty_image_is_reported():
    with pytest.raises(ValueError, match='empty image'):
        image_to_numpy(Image(height=0, width=640, encoding='rgb8', step=1920))
    with pytest.raises(ValueError, match='empty image'):
        numpy_to_image(np.zeros((0, 4, 3), np.uint8), 'rgb8')


def test_step_smaller_than_row_is_reported():
    msg = numpy_to_image(_random_image('rgb8', 4, 4), 'rgb8')
    msg.step = 5
    with pytest.raises(ValueError, match='step 5 is smaller'):
        image_to_numpy(msg)


def test_wrong_shape_or_dtype_is_reported():
    with pytest.raises(ValueError, match='needs shape'):
        numpy_to_image(np.zeros((4, 4), np.uint8), 'rgb8')
    with pytest.raises(ValueError, match='needs dtype uint16'):
        numpy_to_image(np.zeros((4, 4), np.uint8), 'mono16')


def test_camera_info_round_trip():
    info = camera_info(640, 480, 685.0, 685.0, 319.5, 239.5, frame_id='cam')
    assert intrinsics_from_camera_info(info) == (685.0, 685.0, 319.5, 239.5, 640, 480)
    with pytest.raises(ValueError):
        camera_info(0, 480, 685.0, 685.0, 0.0, 0.0)
    assert list(info.d) == [0.0] * 5
    lens = camera_info(640, 480, 685.0, 685.0, 319.5, 239.5, distortion=(-0.2, 0.05, 0, 0, 0))
    assert list(lens.d) == [-0.2, 0.05, 0.0, 0.0, 0.0] and lens.distortion_model == 'plumb_bob'
    with pytest.raises(ValueError):
        camera_info(640, 480, 685.0, 685.0, 0.0, 0.0, distortion=(0.1, 0.2))


def test_a_reused_buffer_carries_each_frame_and_is_resized_to_fit():
    import array

    rng = np.random.default_rng(21)
    buffer = array.array('B')
    for shape in ((48, 64, 3), (48, 64, 3), (30, 40, 3)):
        frame = rng.integers(0, 256, shape, dtype=np.uint8)
        msg = numpy_to_image(frame, 'bgr8', buffer=buffer)
        assert msg.data is buffer and len(buffer) == frame.size
        npt.assert_array_equal(image_to_numpy(msg), frame)
    with pytest.raises(ValueError, match='buffer'):
        numpy_to_image(frame, 'bgr8', buffer=bytearray(frame.size))
