"""The command line of ``python -m hexfft_bringup.run``: checks and world overrides (no ROS)."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup import run


@pytest.mark.parametrize('argv, match', [
    (['--steps', '0'], '--steps'),
    (['--spacing', '-0.1'], '--spacing'),
    (['--hole-width', 'nan'], '--hole-width'),
    (['--holes', '0'], '--holes'),
    (['--real-time-factor', '0'], '--real-time-factor'),
    (['--robot', 'hexa'], '--hexa-url'),
    (['--record-camera-every', '0'], '--record-camera-every'),
])
def test_bad_options_exit_with_a_message(argv, match, capsys):
    with pytest.raises(SystemExit) as exited:
        run.parse_args(argv)
    assert exited.value.code == 2
    assert match in capsys.readouterr().err


def test_record_never_overwrites_a_directory(tmp_path, capsys):
    with pytest.raises(SystemExit):
        run.parse_args(['--record', str(tmp_path)])
    assert 'never overwritten' in capsys.readouterr().err
    args = run.parse_args(['--record', str(tmp_path / 'new'), '--record-camera-every', '3'])
    assert (args.record, args.record_camera_every) == (str(tmp_path / 'new'), 3)


def test_world_overrides_give_a_longer_uniform_field():
    args = run.parse_args(['--spacing', '0.105', '--holes', '130', '--hole-width', '0.035'])
    world = run._world_for(args)
    assert world.num_holes == 130
    npt.assert_allclose(np.diff(world.centres_x), 0.105)
    npt.assert_allclose(world.widths, 0.035)


def test_without_overrides_the_world_file_holds():
    world = run._world_for(run.parse_args([]))
    assert len(world.segments) == 2  # config/world.yaml: 9.5 cm, then the sudden change
    assert world.segments[0].period_m == pytest.approx(0.095)


def _walk_record(length_m):
    """Footfalls (t, leg, x, y, z, in_hole, margin) every 5 cm, one in a hole, and a body path."""
    x = np.arange(0.1, length_m, 0.05)
    footfalls = np.zeros((x.size, 7))
    footfalls[:, 1] = np.arange(x.size) % 6
    footfalls[:, 2] = x
    footfalls[:, 3] = np.where(np.arange(x.size) % 2, 0.15, -0.15)
    footfalls[3, 5] = 1.0
    body = np.column_stack([x, np.zeros(x.size)])
    return footfalls, body


def test_footfall_map_wraps_a_long_walk_into_rows(tmp_path):
    import cv2

    world = run._world_for(run.parse_args(['--spacing', '0.105', '--holes', '130']))
    heights = {}
    for length in (1.5, 10.5):
        path = tmp_path / f'map_{length}.png'
        run.plot_footfalls(str(path), world, *_walk_record(length), title='test')
        image = cv2.imread(str(path))
        assert image is not None and image.shape[1] > 1000
        heights[length] = image.shape[0]
    rows = math.ceil((10.5 - 0.05 + 0.4) / run.PLOT_ROW_M)
    assert heights[10.5] > 0.8 * rows * heights[1.5] / 1.5  # one row each PLOT_ROW_M of field
