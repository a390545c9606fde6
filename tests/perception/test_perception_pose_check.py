"""The camera pitch check: a pitch error seen in the holes' spacing, corrected or refused."""

import dataclasses
import math

import numpy as np
import pytest

from hexfft_perception import render, scenes
from hexfft_perception.camera import DEFAULT_INTRINSICS, DEFAULT_MOUNT
from hexfft_perception.camera_info import CameraInfoFile
from hexfft_perception.pipeline import HolePipeline, PipelineConfig
from hexfft_perception.pose_check import (
    PitchCheckConfig,
    PitchTracker,
    camera_centre_from_calibration,
    check_pitch,
    correct_points,
)

CENTRE = np.array([0.05, 0.0, 0.14])


@pytest.fixture(scope='module')
def calibration():
    """The default camera calibrated in the loop through its (ideal) camera_info."""
    k = DEFAULT_INTRINSICS
    return scenes.calibrate_in_the_loop(
        intrinsics=k, camera=CameraInfoFile(k.width, k.height, k.matrix, np.zeros(5)))


def test_a_camera_pitched_down_sees_the_ground_nearer_than_the_view_says():
    np.testing.assert_allclose(correct_points([[0.3, 0.02]], CENTRE, 0.0), [[0.3, 0.02]])
    delta = math.radians(0.5)
    d = 0.3 - CENTRE[0]
    expected = CENTRE[0] + CENTRE[2] / math.tan(math.atan2(CENTRE[2], d) + delta)
    np.testing.assert_allclose(correct_points([[0.3, 0.0]], CENTRE, delta)[0, 0], expected)
    # A height error scales the view about the camera's foot point.
    np.testing.assert_allclose(correct_points([[0.3, 0.0]], CENTRE, 0.0, 0.014)[0, 0],
                               CENTRE[0] + 1.1 * d)


def test_the_camera_centre_comes_back_from_the_calibration(calibration):
    np.testing.assert_allclose(camera_centre_from_calibration(calibration), CENTRE, atol=0.001)
    with pytest.raises(ValueError, match='intrinsics'):
        camera_centre_from_calibration(scenes.calibrate_in_the_loop())
    with pytest.raises(ValueError, match='intrinsics'):
        HolePipeline(scenes.calibrate_in_the_loop(),
                     PipelineConfig(pitch_check=PitchCheckConfig()))


def _seen_edges(period, width, first, count, pitch):
    """Edges of evenly spaced holes where a view calibrated at pitch 0 puts them."""
    from scipy.optimize import brentq

    def seen(x):
        return brentq(lambda q: correct_points([[q, 0.0]], CENTRE, pitch)[0, 0] - x, 0.06, 3.0)

    centres = first + period * np.arange(count)
    return np.array([[seen(c - width / 2), seen(c + width / 2)] for c in centres])


def test_exact_edges_give_back_the_pitch_and_the_period():
    edges = _seen_edges(0.095, 0.04, 0.22, 4, math.radians(0.5))
    apparent = float(np.mean(np.diff(edges.mean(axis=1))))
    assert apparent - 0.095 > 0.003  # what the error does to the view
    check = check_pitch(edges, np.zeros(4), apparent, CENTRE)
    assert check.ok, check.reason
    assert check.source == 'holes'  # the holes overrule the calibration's pitch
    assert math.degrees(check.pitch_error_rad) == pytest.approx(0.5, abs=1e-3)
    assert check.period_m == pytest.approx(0.095, abs=2e-6)
    assert check.hole_width_m == pytest.approx(0.04, abs=2e-6)
    assert check.period_effect_m == pytest.approx(check.uncorrected_period_m - 0.095)
    np.testing.assert_allclose(check.hole_centres_x, 0.22 + 0.095 * np.arange(4), atol=2e-6)


def test_too_large_a_pitch_error_or_too_few_holes_is_refused_saying_why():
    edges = _seen_edges(0.095, 0.04, 0.22, 3, math.radians(2.5))
    check = check_pitch(edges, np.zeros(3), float(np.mean(np.diff(edges.mean(axis=1)))),
                        CENTRE)
    assert not check.ok and 'recalibrate' in check.reason
    assert math.degrees(check.pitch_error_rad) == pytest.approx(2.5, abs=0.01)
    assert 'needs 2' in check_pitch(edges[:1], [0.0], 0.1, CENTRE).reason
    # Two noisy holes cannot pin the pitch: they agree with the calibration's, which stands;
    # with a calibration that does not vouch for its pitch, the period is too uncertain.
    noisy = _seen_edges(0.12, 0.04, 0.3, 2, 0.0) + [[0.0003, -0.0002], [0.0, 0.0004]]
    check = check_pitch(noisy, np.zeros(2), 0.12, CENTRE,
                        PitchCheckConfig(edge_sigma_m=0.0003))
    assert check.ok and check.source == 'calibration and holes'
    assert abs(math.degrees(check.pitch_error_rad)) < 0.01
    assert abs(math.degrees(check.frame_pitch_error_rad)) > 0.05
    check = check_pitch(noisy, np.zeros(2), 0.12, CENTRE,
                        PitchCheckConfig(edge_sigma_m=0.0003, calibration_sigma_rad=0.02))
    assert not check.ok and 'not yet measured well enough' in check.reason


def test_the_tracker_fuses_frames_by_inverse_variance():
    tracker = PitchTracker(window=2)
    assert tracker.prior() is None

    @dataclasses.dataclass
    class Frame:
        frame_pitch_error_rad: float
        frame_pitch_sigma_rad: float

    tracker.update(Frame(0.01, 0.001))
    tracker.update(Frame(0.02, 0.002))
    pitch, sigma = tracker.prior()
    assert pitch == pytest.approx((0.01 / 1e-6 + 0.02 / 4e-6) / (1 / 1e-6 + 1 / 4e-6))
    assert sigma == pytest.approx(1 / math.sqrt(1 / 1e-6 + 1 / 4e-6))
    tracker.update(Frame(math.nan, math.nan))  # no estimate: ignored
    tracker.update(Frame(0.03, 0.001))  # the window drops the oldest
    assert tracker.prior()[0] == pytest.approx((0.02 / 4e-6 + 0.03 / 1e-6) / (1.25e6))


@pytest.mark.parametrize('pitch_deg', [0.5, -0.5])
def test_half_a_degree_of_pitch_costs_at_most_half_a_millimetre_after_correction(
        calibration, pitch_deg):
    mount = dataclasses.replace(DEFAULT_MOUNT, pitch=DEFAULT_MOUNT.pitch
                                + math.radians(pitch_deg))
    checked = HolePipeline(calibration, PipelineConfig(pitch_check=PitchCheckConfig()))
    plain = HolePipeline(calibration)
    corrected, uncorrected, refused = [], [], []
    for seed in range(10):
        rng = np.random.default_rng(900 + seed)
        hole_scene = scenes.random_hole_scene(rng)
        frame = render.render(DEFAULT_INTRINSICS, mount.pose(), hole_scene.scene,
                              scenes.HARD_EFFECTS, rng=rng)
        truth = hole_scene.field.period
        uncorrected.append(abs(plain.process(frame).period_m - truth) * 1e3)
        result = checked.process(frame)
        assert result.pitch_check is not None
        if result.ok:
            corrected.append(abs(result.period_m - truth) * 1e3)
        else:
            assert result.reason.startswith('pitch check: ')
            refused.append(result.reason)
    pitch = math.degrees(result.pitch_check.pitch_error_rad)
    print(f'pitch error {pitch_deg:+.1f} deg: estimated {pitch:+.3f} deg; period error '
          f'uncorrected max {max(uncorrected):.2f} mm, corrected max {max(corrected):.2f} mm '
          f'({len(corrected)} published, {len(refused)} refused)')
    assert min(uncorrected) > 3.0
    assert pitch == pytest.approx(pitch_deg, abs=0.1)
    assert len(corrected) >= 7 and max(corrected) <= 0.5


def _pitched_frame(pitch_deg, seed):
    mount = dataclasses.replace(DEFAULT_MOUNT, pitch=DEFAULT_MOUNT.pitch
                                + math.radians(pitch_deg))
    rng = np.random.default_rng(seed)
    hole_scene = scenes.random_hole_scene(rng)
    frame = render.render(DEFAULT_INTRINSICS, mount.pose(), hole_scene.scene,
                          scenes.HARD_EFFECTS, rng=rng)
    return frame, hole_scene.field.period


def test_with_measured_postures_0_each_posture_starts_the_pitch_check_afresh(calibration):
    pipeline = HolePipeline(calibration, PipelineConfig(
        pitch_check=PitchCheckConfig(measured_postures=0)))
    frame, _ = _pitched_frame(0.0, 31)
    for _ in range(3):
        pipeline.process(frame, pose_key=1.0)
    assert len(pipeline.pitch_tracker._frames) == 3
    pipeline.process(frame)  # no key: the same posture as before
    assert len(pipeline.pitch_tracker._frames) == 4
    pipeline.process(frame, pose_key=2.0)
    assert len(pipeline.pitch_tracker._frames) == 1


def test_the_first_posture_measures_the_mount_and_later_ones_are_corrected_by_it(
        calibration):
    # The first posture stands as at calibration: a pitch there is the mount's. Later
    # postures (the body's own tilt on other feet) are not measured: corrected by the mount's
    # pitch when it moved, not checked at all when it did not.
    for pitch_deg, moved in ((0.5, True), (0.0, False)):
        pipeline = HolePipeline(calibration, PipelineConfig(pitch_check=PitchCheckConfig()))
        for seed in range(6):
            frame, _ = _pitched_frame(pitch_deg, 700 + seed)
            pipeline.process(frame, pose_key='first')
        frames = len(pipeline.pitch_tracker._frames)
        frame, truth = _pitched_frame(pitch_deg, 800)
        result = pipeline.process(frame, pose_key='second')
        assert len(pipeline.pitch_tracker._frames) == frames  # not measured again
        if moved:
            assert result.pitch_check is not None and result.ok
            assert abs(result.period_m - truth) <= 0.5e-3
        else:
            assert result.pitch_check is None and result.ok
