"""The command line of ``python -m hexfft_bringup.run``: checks and world overrides (no ROS)."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup import footfall_map, run


@pytest.mark.parametrize('argv, match', [
    (['--steps', '0'], '--steps'),
    (['--spacing', '-0.1'], '--spacing'),
    (['--hole-width', 'nan'], '--hole-width'),
    (['--holes', '0'], '--holes'),
    (['--real-time-factor', '0'], '--real-time-factor'),
    (['--robot', 'hexa'], '--hexa-url'),
    (['--record-camera-every', '0'], '--record-camera-every'),
    (['--switch-interval', '-0.001'], '--switch-interval'),
    (['--thread-priority', '100'], '--thread-priority'),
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


def test_the_switch_interval_is_1_ms_through_the_hexa_bridge_only():
    hexa = ['--robot', 'hexa', '--hexa-url', 'ws://127.0.0.1:7590/hexfft']
    assert run.parse_args(hexa).switch_interval == pytest.approx(0.001)
    assert run.parse_args(hexa + ['--switch-interval', '0']).switch_interval == 0.0
    assert run.parse_args([]).switch_interval == 0.0
    assert run.parse_args(['--switch-interval', '0.002']).switch_interval == 0.002


def test_the_other_threads_run_real_time_through_the_hexa_bridge_only():
    hexa = ['--robot', 'hexa', '--hexa-url', 'ws://127.0.0.1:7590/hexfft']
    assert run.parse_args(hexa).thread_priority == 1
    assert run.parse_args(hexa + ['--thread-priority', '0']).thread_priority == 0
    assert run.parse_args([]).thread_priority == 0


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


def test_the_realistic_plant_ships_and_the_ideal_one_is_an_option(tmp_path):
    import yaml

    from hexfft_bringup.sim.world import load_world_config
    from hexfft_interfaces.config import config_path
    from hexfft_interfaces.parameter_files import check_parameter_file

    shipped = run.parse_args([])
    assert (shipped.plant, shipped.world, shipped.params) == ('realistic', None, [])
    realistic = load_world_config(config_path('world.yaml')).noise
    # The shipped plant is not the planner's model: no read-back, servo play, kinematics off.
    assert realistic.joint_readback is False
    assert realistic.servo_deadband_rad > 0 and realistic.servo_backlash_rad > 0
    assert 0 < abs(realistic.plant_femur_length_error_m) <= 0.003
    assert 0 < realistic.plant_hip_radius_error_m <= 0.003
    defaults = {name: yaml.safe_load(config_path(f'{name}.yaml').read_text())[name][
        'ros__parameters'] for name in ('fake_robot', 'gait_manager')}
    assert 0.02 < defaults['fake_robot']['servo_time_constant_s'] < 0.1
    # The twin is configured with the servo the realistic plant is rated at.
    assert defaults['gait_manager']['twin_servo_time_constant_s'] == \
        defaults['fake_robot']['servo_time_constant_s']
    assert defaults['gait_manager']['twin_servo_slew_rate_rad_s'] == \
        defaults['fake_robot']['servo_slew_rate_rad_s']

    mine = tmp_path / 'mine.yaml'
    mine.write_text('cpg:\n  ros__parameters: {}\n')
    ideal = run.parse_args(['--plant', 'ideal', '--params', str(mine)])
    assert ideal.world == str(config_path('world_ideal.yaml'))
    # The ideal profile's parameters come before the user's files, which win.
    assert ideal.params == [str(config_path('plant_ideal.yaml')), str(mine)]
    check_parameter_file(ideal.params[0])
    noise = load_world_config(ideal.world).noise
    assert noise.joint_readback is True
    assert noise.servo_deadband_rad == noise.servo_backlash_rad == 0.0
    assert noise.plant_femur_length_error_m == noise.plant_hip_radius_error_m == 0.0
    own = run.parse_args(['--plant', 'ideal', '--world', str(config_path('world.yaml'))])
    assert own.world == str(config_path('world.yaml'))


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
        footfall_map.plot_footfalls(str(path), world, *_walk_record(length), title='test')
        image = cv2.imread(str(path))
        assert image is not None and image.shape[1] > 1000
        heights[length] = image.shape[0]
    rows = math.ceil((10.5 - 0.05 + 0.4) / footfall_map.PLOT_ROW_M)
    assert heights[10.5] > 0.8 * rows * heights[1.5] / 1.5  # one row each PLOT_ROW_M of field


_WORLD = """world:
  hole_width_m: {width}
  lateral_extent_m: 0.60
  first_hole_centre_x_m: 0.30
  hole_depth_m: 0.03
  segments:
    - {{period_m: 0.095, holes: {holes}}}
  hole_bgr: [20, 120, 245]
  ground_bgr: [150, 155, 160]
{extra}"""


def _run_main_expecting_exit_2(argv, capsys):
    """``run.main`` stops before any node starts: exit 2, one line on stderr, no traceback."""
    assert run.main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert 'Traceback' not in captured.err + captured.out
    assert lines[0].startswith('hexfft: ')
    return lines[0]


@pytest.mark.parametrize('text, needles', [
    ('cpg_node:\n  ros__parameters:\n    rate_hzz: 100.0\n',
     ('node cpg_node', 'rate_hzz', 'did you mean rate_hz')),
    ('cpg_node:\n  ros__parameters:\n    rate_hz: "fast"\n',
     ('node cpg_node', 'rate_hz', 'must be a number')),
    ('cpg_node:\n  ros__parameters:\n    rate_hz: -5.0\n', ('rate_hz', 'must be > 0')),
    ('perception_node:\n  ros__parameters:\n    min_confidence: 5.0\n',
     ('node perception_node', 'min_confidence', '<= 1')),
    ('gait_manager:\n  ros__parameters:\n    total_steps: -1\n', ('total_steps', '>= 0')),
    ('cpg_node:\n  ros__parameters:\n    rate_hz: [100.0\n', ('YAML syntax error', 'line')),
    ('no_such_node:\n  ros__parameters:\n    x: 1\n', ('unknown node',)),
])
def test_bad_params_files_stop_with_one_line(tmp_path, capsys, text, needles):
    path = tmp_path / 'mine.yaml'
    path.write_text(text)
    line = _run_main_expecting_exit_2(['--params', str(path)], capsys)
    assert str(path) in line
    for needle in needles:
        assert needle in line


def test_an_int_for_a_double_in_a_params_file_is_accepted(tmp_path):
    path = tmp_path / 'mine.yaml'
    path.write_text('cpg_node:\n  ros__parameters:\n    rate_hz: 100\n'
                    'fake_robot:\n  ros__parameters:\n    camera_rate_hz: 15\n')
    run.check_configuration(run.parse_args(['--params', str(path)]))


@pytest.mark.parametrize('world, needle', [
    (_WORLD.format(width=-0.04, holes=60, extra=''), 'hole_width_m'),
    (_WORLD.format(width=0.04, holes=0, extra=''), 'at least one hole'),
    (_WORLD.format(width='.nan', holes=60, extra=''), 'hole_width_m'),
    (_WORLD.format(width=0.04, holes=60, extra='  colour: red\n'), 'unknown world keys'),
    (_WORLD.format(width=0.04, holes=60, extra='bogus: {'), 'YAML syntax error'),
    (None, 'no such world file'),
])
def test_bad_world_files_stop_with_one_line(tmp_path, capsys, world, needle):
    path = tmp_path / 'world.yaml'
    if world is not None:
        path.write_text(world)
    line = _run_main_expecting_exit_2(['--world', str(path)], capsys)
    assert needle in line
    assert str(path) in line


def test_the_summary_names_the_footfalls_nearest_a_hole_least_margin_first():
    # Columns t_s, leg, x, y, z, in_hole, margin (hexfft_interfaces.footfalls).
    rows = np.array([[1.0, 0, 0.20, 0.1, 0.0, 0.0, 0.012],
                     [2.0, 1, 0.27, -0.1, -0.03, 1.0, -0.002],
                     [3.0, 4, 0.05, 0.1, 0.0, 0.0, 0.004]])
    closest = run._closest_footfalls(rows, count=2)
    assert [c['leg'] for c in closest] == ['rf', 'lr']
    assert closest[0] == {'t_s': 2.0, 'leg': 'rf', 'x_m': 0.27, 'margin_m': -0.002,
                          'in_hole': True}
    assert run._closest_footfalls(np.zeros((0, 7))) == []
