"""replay: the pipeline run again on recorded frames reproduces the recorded estimates."""

import math

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from hexfft_bringup.recording import BagWriter, qos_profile
from hexfft_interfaces import topics
from hexfft_interfaces.holes import holes_to_pose_array
from hexfft_interfaces.image import numpy_to_image
from hexfft_interfaces.stamps import seconds_to_stamp
from hexfft_perception import camera, render, replay, scenes
from hexfft_perception.pipeline import HolePipeline

PERIODS = (0.095, 0.1037, 0.112)


@pytest.fixture(scope='module')
def calibration():
    return scenes.calibrate_in_the_loop()


def _record(path, calibration, shift_m=0.0, drop_frame=None):
    """A recording as perception_node leaves one: per accepted frame, holes then hole_period."""
    pipeline = HolePipeline(calibration)
    writer = BagWriter(path)
    calibration.save(path / 'calibration.yaml')
    for spec in (topics.CAMERA_IMAGE, topics.HOLES, topics.HOLE_PERIOD):
        writer.add_topic('/' + spec.name, spec.type_name, qos_profile(True, False, 10))
    expected = []
    for i, period in enumerate(PERIODS):
        field = render.HoleField(period=period, width=0.04, first_centre=0.16)
        image = render.render(camera.DEFAULT_INTRINSICS, camera.DEFAULT_MOUNT.pose(),
                              render.Scene(objects=(field,)), scenes.HARD_EFFECTS, rng=i)
        result = pipeline.process(image)
        assert result.ok
        stamp = seconds_to_stamp(1.0 + i)
        t_ns = int((1.0 + i) * 1e9)
        if i != drop_frame:
            writer.write('/' + topics.CAMERA_IMAGE.name, t_ns,
                         serialize_message(numpy_to_image(image, 'bgr8', stamp=stamp)))
        writer.write('/' + topics.HOLES.name, t_ns + 50_000_000, serialize_message(
            holes_to_pose_array(result.hole_centres_x, stamp=stamp)))
        recorded = result.period_m + (shift_m if i == 1 else 0.0)
        writer.write('/' + topics.HOLE_PERIOD.name, t_ns + 50_000_000,
                     serialize_message(Float64(data=float(recorded))))
        expected.append(result.period_m)
    writer.close()
    return expected


def test_replay_reproduces_the_recorded_estimates(tmp_path, calibration, capsys):
    expected = _record(tmp_path / 'bag', calibration)
    rows = replay.replay(tmp_path / 'bag')
    assert [r.stamp_s for r in rows] == pytest.approx([1.0, 2.0, 3.0])
    np.testing.assert_allclose([r.replayed_m for r in rows], expected, atol=1e-9)
    np.testing.assert_allclose([r.replayed_m for r in rows], PERIODS, atol=1.5e-3)
    plot = tmp_path / 'replay.png'
    assert replay.main([str(tmp_path / 'bag'), '--plot', str(plot)]) == 0
    assert plot.stat().st_size > 10_000
    assert '3 of 3 recorded estimates replayed' in capsys.readouterr().out


def test_a_different_recorded_estimate_or_a_missing_frame_fails(tmp_path, calibration, capsys):
    _record(tmp_path / 'shifted', calibration, shift_m=0.05e-3)
    assert replay.main([str(tmp_path / 'shifted')]) == 1
    out = capsys.readouterr().out
    assert 'largest difference 0.05' in out
    _record(tmp_path / 'dropped', calibration, drop_frame=2)
    rows = replay.replay(tmp_path / 'dropped')
    assert rows[2].note == 'frame not recorded' and math.isnan(rows[2].replayed_m)
    assert replay.main([str(tmp_path / 'dropped')]) == 1


def test_a_recording_without_calibration_is_refused(tmp_path, capsys):
    writer = BagWriter(tmp_path / 'bare')
    writer.close()
    assert replay.main([str(tmp_path / 'bare')]) == 2
    assert '--calibration' in capsys.readouterr().err
