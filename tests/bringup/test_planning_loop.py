"""The closed loop without ROS: the node's gait manager and planner on the fake robot's physics."""

import numpy as np
import pytest

from hexfft_bringup.gait.step_planning import GAIT_MANAGER_PARAMETERS
from hexfft_bringup.tools import planning_loop


def test_parameters_come_from_the_yaml_and_overrides_are_checked():
    params = planning_loop.gait_manager_parameters()
    assert set(params) == set(GAIT_MANAGER_PARAMETERS)
    assert planning_loop.gait_manager_parameters(overrides={'min_margin_m': 0.004})[
        'min_margin_m'] == 0.004
    with pytest.raises(ValueError, match='unknown'):
        planning_loop.gait_manager_parameters(overrides={'min_margin': 0.004})


def test_a_params_file_for_other_nodes_changes_no_gait_manager_parameter(tmp_path):
    shipped = planning_loop.gait_manager_parameters()
    for text in ('{}\n', 'fake_robot:\n  ros__parameters:\n    servo_slew_rad_s: 4.0\n',
                 'gait_manager:\n  ros__parameters:\n    min_margin_m: 0.006\n'):
        path = tmp_path / 'params.yaml'
        path.write_text(text)
        params = planning_loop.gait_manager_parameters(path)
        assert params['min_margin_m'] == (0.006 if 'gait_manager' in text
                                          else shipped['min_margin_m'])


@pytest.fixture(scope='module')
def short_walk():
    """Two steps at the paper's spacing, planned in this process."""
    return planning_loop.walk(0.095, 2, seed=2)


def test_a_short_walk_at_the_papers_spacing_keeps_every_foot_on_ground(short_walk):
    result = short_walk
    assert result['outcome'] == 'done', result['reason']
    assert result['steps'] == 2 and result['footfalls'] >= 12
    assert result['plans_ahead_taken'] == 1  # the second step's plan was made ahead
    assert result['footfalls_in_holes'] == 0 and not result['unsafe']
    assert result['min_margin_m'] > 0.0


def test_the_real_pipeline_on_rendered_frames_measures_the_holes_within_a_millimetre():
    result = planning_loop.walk(0.11, 2, seed=3, perception='camera', pose_diagnostics=True)
    assert result['outcome'] == 'done', result['reason']
    assert result['footfalls_in_holes'] == 0
    errors = result['hole_errors_m']
    assert errors['mean'] is not None, 'no settled frame was measured'
    assert abs(errors['mean']) < 0.001 and errors['max_abs'] < 0.002, errors
    # The pose diagnostics: the first photograph (from the ready posture, as the calibration's)
    # is taken from about the calibration's camera pose (this walk's seed draws other servo
    # time constants than the calibration's: the feet strain differently on the way in, 0.2 mm
    # sideways, 0.02 deg), and a frame rendered there reads the period.
    first, *later = result['photographs']
    assert later, 'one photograph only'
    assert max(abs(v) for v in first['camera_offset_mm']) < 0.3, first
    assert max(abs(v) for v in first['camera_rotation_deg']) < 0.05, first
    for photograph in result['photographs']:
        assert abs(photograph['period_at_calibration_pose_m'] - 0.11) < 0.0005, photograph


def test_perception_choice_is_checked():
    with pytest.raises(ValueError, match='perception'):
        planning_loop.walk(0.11, 1, perception='lidar')


def test_the_planner_in_its_own_process_plans_what_it_plans_in_this_one(short_walk):
    here = short_walk
    child = planning_loop.walk(0.095, 2, seed=2, planning_process=True)
    assert child['outcome'] == 'done', child['reason']
    assert child['step_lengths_m'] == here['step_lengths_m']
    assert child['footfalls'] == here['footfalls']
    assert child['min_margin_m'] == here['min_margin_m']
    assert child['plans_ahead_taken'] == here['plans_ahead_taken']


def test_alternatives_made_ahead_hold_where_the_plan_made_ahead_fails_in_either_process():
    # 8 cm, where plans keep 4-7 mm and a step's foot slip breaks the plan made ahead about
    # half the time; seed 3 takes an alternative in its first 4 photographs after the first.
    here = planning_loop.walk(0.08, 5, seed=3)
    assert here['outcome'] == 'done', here['reason']
    assert here['alternatives_taken'] >= 1
    assert here['footfalls_in_holes'] == 0
    # The child plans them between requests, and the loop waits for the rest: the same walk.
    child = planning_loop.walk(0.08, 5, seed=3, planning_process=True)
    assert child['step_lengths_m'] == here['step_lengths_m']
    assert child['alternatives_taken'] == here['alternatives_taken']
    assert child['min_margin_m'] == here['min_margin_m']


def test_the_stand_in_reports_the_region_the_in_loop_calibration_chooses():
    # The stand-in's view follows the camera geometry (photograph posture, mount), as the
    # calibration's region does: a posture that sees less far near the robot reports less.
    from hexfft_bringup.sim.calibration_loop import calibrate_fake_robot_camera
    from hexfft_bringup.sim.simulation import build_simulation
    from hexfft_perception.birdseye import load_calibration

    cpg = planning_loop.build_twin(planning_loop.gait_manager_parameters())
    sim = build_simulation(noise=True, seed=1, initial_q=cpg.ready_q)
    sim.robot.set_command(cpg.tick())
    sim.robot.advance(0.01)
    pause_pose = sim.robot.body_transform.copy()
    cpg.command('photograph')
    for _ in range(200):
        sim.robot.set_command(cpg.tick())
        sim.robot.advance(0.01)
    assert cpg.state_name == 'photograph'
    region = load_calibration(calibrate_fake_robot_camera()).region
    near, far = planning_loop._view_x(sim, pause_pose)
    assert near == pytest.approx(region.x_min + planning_loop.REGION_INSET_M, abs=0.0101)
    assert far == pytest.approx(region.x_max - planning_loop.REGION_INSET_M, abs=1e-9)


def test_a_params_file_sets_the_fake_robots_servos_as_the_ros_graph_would(tmp_path):
    # A robustness row's servo lag and slew are in its fake_robot section: the loop must walk
    # them, not the shipped servo.
    shipped = planning_loop.fake_robot_config()
    assert shipped.servo_time_constant_s == 0.04 and shipped.servo_slew_rate_rad_s == 6.0
    path = tmp_path / 'params.yaml'
    path.write_text('fake_robot:\n  ros__parameters:\n    servo_time_constant_s: 0.1\n'
                    '    servo_slew_rate_rad_s: 4.0\n'
                    'gait_manager:\n  ros__parameters:\n    min_margin_m: 0.006\n')
    config = planning_loop.fake_robot_config(path)
    assert (config.servo_time_constant_s, config.servo_slew_rate_rad_s) == (0.1, 4.0)
    assert config.physics_dt_s == shipped.physics_dt_s


def test_margin_errors_compare_each_plans_promise_with_the_legs_least_true_margin():
    from types import SimpleNamespace

    inf = float('inf')
    promised = SimpleNamespace(margins_m=np.array([0.010, 0.008, inf, inf, inf, inf]),
                               uncertainty_m=0.002)
    later = SimpleNamespace(margins_m=np.full(6, 0.012), uncertainty_m=0.0)
    # Columns t_s, leg, x, y, z, in_hole, margin: rf landed with 9 mm, then was set down
    # again 2 mm into a hole within the same step; lf landed as promised.
    falls = np.array([[1.0, 1, 0.2, -0.1, 0.0, 0.0, 0.009],
                      [1.6, 1, 0.21, -0.1, -0.03, 1.0, -0.002],
                      [1.5, 0, 0.2, 0.1, 0.0, 0.0, 0.012],
                      [3.0, 0, 0.3, 0.1, 0.0, 0.0, 0.011]])
    errors = planning_loop.margin_errors([(0.5, promised), (2.0, later)], falls)
    worst = errors['worst'][0]
    assert (worst['step'], worst['leg']) == (0, 'rf')
    assert worst['planned_m'] == pytest.approx(0.010)
    assert worst['error_m'] == pytest.approx(-0.012)
    assert errors['per_leg_min_m']['lf'] == pytest.approx(-0.001)  # 11 mm of 12 promised
    assert errors['per_leg_min_m']['lm'] is None  # no hole near: nothing promised
    assert planning_loop.margin_errors([], np.zeros((0, 7)))['worst'] == []
