"""A bird's-eye region the camera does not fully see is refused, with the range it does see."""

import dataclasses
import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_perception import render, scenes
from hexfft_perception.birdseye import CalibrationError
from hexfft_perception.calibration import BoardPlacement, calibrate_birdseye, visible_x_range


def _board_image(mount):
    return render.render(scenes.DEFAULT_INTRINSICS, mount.pose(),
                         render.Scene(objects=(scenes.default_board(),)), render.Effects(), rng=0)


def test_region_out_of_view_is_refused_with_the_visible_range():
    # Pitched up by 6 degrees, the camera no longer sees the near edge of the default region.
    mount = dataclasses.replace(scenes.DEFAULT_MOUNT,
                                pitch=scenes.DEFAULT_MOUNT.pitch - math.radians(6))
    image = _board_image(mount)
    with pytest.raises(CalibrationError, match=r'not entirely in the camera view.*--x-range'):
        calibrate_birdseye([image], BoardPlacement())
    loose = calibrate_birdseye([image], BoardPlacement(), require_in_view=False)
    seen = visible_x_range(np.linalg.inv(loose.homography), loose.region, loose.image_size)
    assert seen is not None and seen[0] > loose.region.x_min + 0.005
    region = dataclasses.replace(loose.region, x_min=math.ceil(seen[0] * 100) / 100)
    strict = calibrate_birdseye([image], BoardPlacement(), region)
    assert strict.provenance['region_fully_in_view']


def test_default_camera_sees_the_default_region():
    cal = calibrate_birdseye([_board_image(scenes.DEFAULT_MOUNT)], BoardPlacement())
    seen = visible_x_range(np.linalg.inv(cal.homography), cal.region, cal.image_size)
    npt.assert_allclose(seen, (cal.region.x_min, cal.region.x_max), atol=1e-9)
