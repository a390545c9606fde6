"""Hole world of the fake robot: geometry, footprint judging and config/world.yaml."""

import math
import pathlib

import numpy as np
import numpy.testing as npt
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from hexfft_bringup.sim.world import (
    HoleSegment,
    HoleWorld,
    NoiseConfig,
    StartPose,
    load_world_config,
)

CONFIG = pathlib.Path(__file__).resolve().parents[2] / 'config' / 'world.yaml'


def paper_world():
    return HoleWorld([HoleSegment(0.095, 10)], 0.04, 0.6, 0.3)


def test_hole_centres_follow_the_segments():
    world = HoleWorld([HoleSegment(0.1, 3), HoleSegment(0.12, 2, width_m=0.05)], 0.04, 0.5, 1.0)
    npt.assert_allclose(world.centres_x, [1.0, 1.1, 1.2, 1.32, 1.44])
    npt.assert_allclose(world.widths, [0.04, 0.04, 0.04, 0.05, 0.05])
    npt.assert_allclose(world.hole_rectangles()[3], [1.295, 1.345, -0.25, 0.25])
    assert world.period_at(0.0) == pytest.approx(0.1)
    assert world.period_at(1.25) == pytest.approx(0.12)
    assert world.period_at(9.0) == pytest.approx(0.12)
    assert world.num_holes == 5


def test_empty_segments_are_skipped():
    world = HoleWorld([HoleSegment(0.1, 2), HoleSegment(0.2, 0), HoleSegment(0.15, 1)],
                      0.04, 0.5, 0.0)
    npt.assert_allclose(world.centres_x, [0.0, 0.1, 0.25])


@pytest.mark.parametrize('xy, expected', [
    ((0.30, 0.0), -0.02),         # hole centre: half the width inside
    ((0.32, 0.0), 0.0),           # on the edge
    ((0.2525, 0.0), 0.0275),      # centre of the gap before the first hole: p/2 - w/2
    ((0.3475, 0.1), 0.0275),      # centre of the gap between hole 0 and hole 1
    ((0.30, 0.31), 0.01),         # beside the hole, 1 cm past its lateral end
    ((0.33, 0.31), math.hypot(0.01, 0.01)),  # diagonally off a corner
    ((0.30, 0.295), -0.005),      # inside, nearest edge is the lateral one
    ((2.0, 0.0), 2.0 - (0.3 + 9 * 0.095 + 0.02)),  # past the last hole
])
def test_signed_distance_hand_cases(xy, expected):
    world = paper_world()
    assert world.signed_distance(xy) == pytest.approx(expected, abs=1e-12)


def test_footprint_judging_in_hole_on_edge_and_solid():
    world = paper_world()
    radius = 0.01
    # centre x of the foot: well inside, straddling the edge, just clear, gap centre
    xy = np.array([[0.30, 0.0], [0.325, 0.0], [0.3301, 0.0], [0.3475, 0.0]])
    npt.assert_allclose(world.margin(xy, radius), [-0.03, -0.005, 0.0001, 0.0175], atol=1e-12)
    npt.assert_array_equal(world.is_in_hole(xy, radius), [True, True, False, False])
    npt.assert_array_equal(world.falls_in(xy, radius), [True, False, False, False])
    npt.assert_allclose(world.support_height(xy, radius), [-world.hole_depth_m, 0, 0, 0])
    # A foot of zero size is in the hole only strictly inside.
    assert not world.is_in_hole((0.32, 0.0), 0.0)
    with pytest.raises(ValueError):
        world.margin(xy, -0.01)
    with pytest.raises(ValueError):
        world.signed_distance([[np.nan, 0.0]])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.5, 3.0), st.floats(-0.5, 0.5)), min_size=1,
                max_size=20))
def test_signed_distance_matches_brute_force(points):
    world = HoleWorld([HoleSegment(0.095, 8), HoleSegment(0.13, 5)], 0.04, 0.6, 0.3)
    xy = np.asarray(points)
    brute = []
    for x, y in xy:
        best = math.inf
        for x0, x1, y0, y1 in world.hole_rectangles():
            cx, cy, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
            qx, qy = abs(x - cx) - hx, abs(y - cy) - hy
            d = math.hypot(max(qx, 0), max(qy, 0)) + min(max(qx, qy), 0)
            best = min(best, d)
        brute.append(best)
    npt.assert_allclose(world.signed_distance(xy), brute, atol=1e-12)


@pytest.mark.parametrize('kwargs, match', [
    ({'segments': [HoleSegment(0.04, 3)]}, 'touch or overlap'),
    ({'segments': []}, 'at least one'),
    ({'segments': [HoleSegment(0.1, 0)]}, 'at least one'),
    ({'segments': [HoleSegment(-0.1, 2)]}, 'period_m'),
    ({'segments': [HoleSegment(0.1, 2.5)]}, 'count'),
    ({'hole_width_m': 0.0}, 'hole_width_m'),
    ({'lateral_extent_m': math.inf}, 'lateral_extent_m'),
    ({'hole_bgr': (0, 0, 300)}, 'hole_bgr'),
])
def test_bad_worlds_fail_loudly(kwargs, match):
    args = {'segments': [HoleSegment(0.1, 3)], 'hole_width_m': 0.04, 'lateral_extent_m': 0.5,
            'first_hole_centre_x_m': 0.3}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        HoleWorld(**args)


def test_overrides_make_a_uniform_field():
    world = HoleWorld([HoleSegment(0.095, 3), HoleSegment(0.12, 2, 0.05)], 0.04, 0.6, 0.3)
    uniform = world.with_overrides(period_m=0.11)
    npt.assert_allclose(np.diff(uniform.centres_x), 0.11)
    wide = world.with_overrides(width_m=0.03)
    npt.assert_allclose(wide.widths, 0.03)
    npt.assert_allclose(wide.centres_x, world.centres_x)
    assert HoleWorld.from_dict(world.to_dict()).to_dict() == world.to_dict()


def test_hole_count_override_makes_one_uniform_segment():
    world = HoleWorld([HoleSegment(0.095, 3, 0.03), HoleSegment(0.12, 2)], 0.04, 0.6, 0.3)
    longer = world.with_overrides(holes=7)
    assert longer.num_holes == 7
    npt.assert_allclose(np.diff(longer.centres_x), 0.095)
    npt.assert_allclose(longer.widths, 0.03)  # the first segment's own width
    both = world.with_overrides(period_m=0.105, width_m=0.035, holes=5)
    npt.assert_allclose(np.diff(both.centres_x), 0.105)
    npt.assert_allclose(both.widths, 0.035)
    assert both.centres_x[0] == world.centres_x[0]
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ValueError, match='holes must be a positive integer'):
            world.with_overrides(holes=bad)


def test_config_file_loads_and_has_the_paper_spacing_and_a_sudden_change():
    config = load_world_config(CONFIG)
    world = config.world
    assert world.segments[0].period_m == pytest.approx(0.095)
    assert len(world.segments) == 2
    assert world.segments[1].period_m != world.segments[0].period_m
    assert world.first_gap_centre_x_m == pytest.approx(world.first_hole_centre_x_m - 0.0475)
    assert isinstance(config.start, StartPose)
    assert config.noise.foot_slip_sigma_m > 0
    assert config.noise.camera_pitch_error_rad != 0


def test_config_errors_name_the_problem(tmp_path):
    data = yaml.safe_load(CONFIG.read_text())
    data['world']['hole_widht_m'] = 0.04
    bad = tmp_path / 'world.yaml'
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match='hole_widht_m'):
        load_world_config(bad)
    data = yaml.safe_load(CONFIG.read_text())
    data['noise']['foot_slip_sigma_m'] = -1
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match='foot_slip_sigma_m'):
        load_world_config(bad)
    data = yaml.safe_load(CONFIG.read_text())
    data['world']['segments'][0] = {'period': 0.1, 'holes': 3}
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match='segment 0'):
        load_world_config(bad)


def test_noise_validation():
    with pytest.raises(ValueError, match='jpeg'):
        NoiseConfig(camera_jpeg_quality=101)
    with pytest.raises(ValueError, match='spread'):
        NoiseConfig(servo_time_constant_spread=0.5)
    assert NoiseConfig(seed=4, foot_slip_sigma_m=0.1).without_noise() == NoiseConfig(seed=4)
