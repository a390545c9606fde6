"""The results tool's robustness page: the rows' files and the table (pure; no run)."""

import pathlib

import yaml

from hexfft_bringup.tools import results
from hexfft_bringup.tools.robustness import ROWS, SETTINGS, robustness_table, row_files
from hexfft_interfaces.config import config_path


def test_each_row_writes_the_world_and_parameters_it_names(tmp_path):
    combined = ROWS[-1]
    world_path, params_path = row_files(combined, tmp_path, 8)
    world = yaml.safe_load(world_path.read_text())
    assert world['noise']['joint_readback'] is False
    assert world['noise']['foot_slip_bias_m'] == 0.001
    assert abs(world['start']['yaw_rad'] - 0.05236) < 1e-4
    params = yaml.safe_load(params_path.read_text())
    assert params['fake_robot']['ros__parameters']['servo_time_constant_s'] == 0.1
    # The twin is told the servo model a robot with these servos would be configured with.
    assert params['gait_manager']['ros__parameters']['twin_servo_slew_rate_rad_s'] == 4.0
    # The shipped row changes nothing.
    world_path, params_path = row_files(ROWS[0], tmp_path, 0)
    assert yaml.safe_load(params_path.read_text()) == {}
    shipped = yaml.safe_load(config_path('world.yaml').read_text())
    assert yaml.safe_load(world_path.read_text())['noise'] == shipped['noise']
    assert 'robustness' in results.ITEMS and len(SETTINGS['quick'][0]) == 2


def test_the_table_has_the_columns_and_the_stop_reason():
    lines = robustness_table([
        ('ideal', '0.095', {'steps': 30, 'footfalls': 183, 'footfalls_in_holes': 0,
                            'min_margin_m': 0.0044, 'mean_photograph_pause_s': 0.37,
                            'outcome': 'done', 'reason': 'walked 30 steps'}),
        ('harsh', '0.095', {'steps': 1, 'footfalls': 12, 'footfalls_in_holes': 0,
                            'min_margin_m': 0.0054, 'mean_photograph_pause_s': 0.83,
                            'outcome': 'stopped', 'reason': 'no safe step: a | b'}),
        ('broken', '0.12', None)])
    assert lines[0].startswith('| setting | spacing (m) | steps | footfalls in holes | least')
    assert '| ideal | 0.095 | 30 | 0 of 183 | +4.4 | 0.37 | done |' in lines
    assert '| harsh | 0.095 | 1 | 0 of 12 | +5.4 | 0.83 | stopped: no safe step: a / b |' in lines
    assert lines[-1] == '| broken | 0.12 | - | - | - | - | no summary |'


def test_the_mujoco_page_walks_closed_and_open_loop_and_shows_the_real_time_factor(tmp_path):
    import json

    from hexfft_bringup.tools.results import Run
    from hexfft_bringup.tools.robustness import MUJOCO_WALKS, mujoco

    calls = []

    def fake_run(argv, env=None, timeout_s=None):
        calls.append(list(argv))
        if '--summary' in argv:
            in_holes = 7 if '--open-loop' in argv else 0
            pathlib.Path(argv[argv.index('--summary') + 1]).write_text(json.dumps(
                {'steps': 30, 'footfalls': 180, 'footfalls_in_holes': in_holes,
                 'min_margin_m': -0.01 if in_holes else 0.005, 'outcome': 'done',
                 'mean_photograph_pause_s': None if in_holes else 0.5}))
        out = 'walking (tripod)          :   1.80 x real time\n' if '--summary' not in argv \
            else ''
        return Run(tuple(argv), 'now', 1.0, (0, 0, 0), (0, 0, 0), 0, out)

    runs, body = mujoco('full', tmp_path, {}, fake_run)
    assert len(runs) == len(MUJOCO_WALKS['full']) + 1
    walks = [c for c in calls if 'hexfft_bringup.run' in c]
    assert all(c[c.index('--robot') + 1] == 'mujoco' and '0.095' in c for c in walks)
    assert ['--open-loop' in c for c in walks] == [False, True]
    assert calls[-1][:2] == ['-m', 'hexfft_bringup.tools.bench_mujoco']
    assert any(line.startswith('| closed loop | 0.095 | 30 | 0 of 180 |') for line in body)
    assert any(line.startswith("| the paper's open loop (fixed 10 cm step) | 0.095 | 30 | 7 of")
               for line in body)
    assert any('1.80 x real time' in line for line in body)
    assert 'mujoco' in results.ITEMS and 'mujoco' not in results.OPTIONAL_ITEMS


def test_the_mujoco_rows_run_the_mujoco_plant_with_its_own_parameters(tmp_path):
    import json

    from hexfft_bringup.tools.results import Run
    from hexfft_bringup.tools.robustness import MUJOCO_ROWS, robustness

    servo_row = next(row for row in MUJOCO_ROWS if row.servo is not None)
    _, params_path = row_files(servo_row, tmp_path, 0)
    params = yaml.safe_load(params_path.read_text())
    assert params['mujoco_robot']['ros__parameters']['servo_time_constant_s'] == 0.1
    assert 'fake_robot' not in params
    assert params['gait_manager']['ros__parameters']['twin_servo_time_constant_s'] == 0.1

    calls = []

    def fake_run(argv, env=None, timeout_s=None):
        calls.append(list(argv))
        pathlib.Path(argv[argv.index('--summary') + 1]).write_text(json.dumps(
            {'steps': 30, 'footfalls': 180, 'footfalls_in_holes': 0, 'min_margin_m': 0.006,
             'mean_photograph_pause_s': 0.6, 'outcome': 'done'}))
        return Run(tuple(argv), 'now', 1.0, (0, 0, 0), (0, 0, 0), 0, '')

    _, body = robustness('full', tmp_path, {}, fake_run)
    rows, spacings, _ = SETTINGS['full']
    fake_rows = [row for row in rows if row.robot == 'fake']
    mujoco_calls = [c for c in calls if '--robot' in c]
    assert all(c[c.index('--robot') + 1] == 'mujoco' for c in mujoco_calls)
    assert len(calls) - len(mujoco_calls) == len(fake_rows) * len(spacings)
    # The shipped MuJoCo plant walks both spacings, every change the paper's 9.5 cm.
    mujoco_spacings = [c[c.index('--spacing') + 1] for c in mujoco_calls]
    assert sorted(set(mujoco_spacings)) == ['0.095', '0.12']
    assert mujoco_spacings.count('0.095') == len(MUJOCO_ROWS)
    assert sum(line.startswith('| MuJoCo: ') for line in body) == len(mujoco_calls)
