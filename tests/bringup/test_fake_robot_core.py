"""FakeRobot core: standing, walking, contact, slip and footfall judging with the real HEXA model.

The walking tests drive the robot with an analytic tripod gait solved by the HEXA model's own
inverse kinematics: stance feet move straight back in ``base_link`` at constant speed, so with
ideal servos the body must advance exactly one step length per cycle.
"""

import math
import sys

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.sim.fake_robot import FakeRobot, FakeRobotConfig
from hexfft_bringup.sim.plant_records import BODY_PATH_COLUMNS
from hexfft_bringup.sim.world import HoleSegment, HoleWorld, NoiseConfig, StartPose
from hexfft_cpg.kinematics import load_hexa_model, standing_posture
from hexfft_interfaces.footfalls import FOOTFALL_COLUMNS
from hexfft_interfaces.joints import TRIPOD_A

MODEL = load_hexa_model()
# Ideal servos, and a touch tolerance that only absorbs round-off, make the walk exact.
IDEAL_SERVOS = FakeRobotConfig(servo_time_constant_s=1e-5, servo_slew_rate_rad_s=1e6,
                               touch_tolerance_m=1e-9)
LIFT_M = 0.02
CYCLE_S = 1.0
TICK_S = 0.01
COL = {name: i for i, name in enumerate(FOOTFALL_COLUMNS)}


def far_world():
    """One hole 5 m ahead of a robot that starts 3 m before the gap: nothing to step in."""
    return HoleWorld([HoleSegment(0.1, 1)], 0.04, 0.6, 5.0)


def tripod_feet(phase, step_length_m):
    """Feet (6, 3) in base_link at a gait phase in [0, 1); tripod A swings in [0, 0.5)."""
    neutral = MODEL.feet_at_yaw(MODEL.hip_yaw)
    stroke = step_length_m / 2.0
    feet = neutral.copy()
    for leg in range(6):
        p = (phase + (0.0 if leg in TRIPOD_A else 0.5)) % 1.0
        if p < 0.5:
            s = p / 0.5
            feet[leg, 0] += -stroke / 2 + stroke * (0.5 - 0.5 * math.cos(math.pi * s))
            feet[leg, 2] += LIFT_M * math.sin(math.pi * s)
        else:
            feet[leg, 0] += stroke / 2 - stroke * (p - 0.5) / 0.5
    return feet


def ik(feet):
    solution = MODEL.inverse_kinematics(feet)
    solution.raise_if_invalid()
    return solution.q


def walk(robot, cycles, step_length_m, on_tick=None):
    ticks = round(CYCLE_S / TICK_S)
    for _ in range(cycles):
        for j in range(ticks):
            robot.set_command(ik(tripod_feet(j / ticks, step_length_m)))
            robot.advance(TICK_S)
            if on_tick is not None:
                on_tick(robot, j / ticks)
    robot.set_command(ik(tripod_feet(0.0, step_length_m)))
    robot.advance(0.2)


def gait_robot(world, step_length_m, config=IDEAL_SERVOS, noise=None, start=None):
    return FakeRobot.from_model(MODEL, world, ik(tripod_feet(0.0, step_length_m)),
                                config=config, noise=noise, start=start)


def test_core_does_not_import_rclpy():
    assert 'hexfft_bringup.sim.fake_robot' in sys.modules
    assert 'rclpy' not in sys.modules or 'hexfft_bringup.sim.fake_robot_node' in sys.modules


def test_start_pose_puts_front_feet_in_the_gap_centre_standing_level():
    world = HoleWorld([HoleSegment(0.095, 5)], 0.04, 0.6, 0.3)
    robot = FakeRobot.from_model(MODEL, world)
    feet = robot.feet_world
    npt.assert_allclose(feet[:2, 0].mean(), 0.3 - 0.095 / 2, atol=1e-12)
    npt.assert_allclose(feet[:, 2], 0.0, atol=1e-12)
    npt.assert_allclose(robot.body_position[2], MODEL.standing_height, atol=1e-12)
    npt.assert_allclose(robot.body_rotation, np.eye(3), atol=1e-12)
    assert robot.contacts.all()


def test_start_offset_and_yaw_are_applied():
    world = HoleWorld([HoleSegment(0.1, 5)], 0.04, 0.6, 1.0)
    robot = FakeRobot.from_model(MODEL, world,
                                 start=StartPose(gap_offset_m=-0.02, y_m=0.05, yaw_rad=0.1))
    npt.assert_allclose(robot.feet_world[:2, 0].mean(), 1.0 - 0.05 - 0.02, atol=1e-12)
    npt.assert_allclose(robot.body_position[1], 0.05, atol=1e-12)
    npt.assert_allclose(robot.body_rpy, (0.0, 0.0, 0.1), atol=1e-12)


def test_standing_still_keeps_the_body_still():
    robot = FakeRobot.from_model(MODEL, far_world(), noise=NoiseConfig(seed=3,
                                                                       foot_slip_sigma_m=0.01))
    pose0 = robot.body_transform
    robot.set_command(standing_posture(MODEL))
    rows = robot.advance(3.0)
    assert rows.shape == (0, 7)
    npt.assert_allclose(robot.body_transform, pose0, atol=1e-12)
    path = robot.body_path
    assert path.shape[1] == len(BODY_PATH_COLUMNS)
    npt.assert_allclose(path[:, 1:7], np.tile(path[0, 1:7], (len(path), 1)), atol=1e-12)
    npt.assert_allclose(path[-1, 0], 3.0)
    assert robot.summary()['footfalls'] == 0


def test_advance_accumulates_fractional_steps():
    a = FakeRobot.from_model(MODEL, far_world())
    b = FakeRobot.from_model(MODEL, far_world())
    for _ in range(300):
        a.advance(0.0033)
    b.advance(0.99)
    assert a.time_s == pytest.approx(b.time_s)
    with pytest.raises(ValueError):
        a.advance(-1.0)
    with pytest.raises(ValueError):
        a.advance(math.nan)


@pytest.mark.parametrize('step_length_m', [0.06, 0.095])
def test_tripod_walk_advances_one_step_length_per_cycle_without_sliding(step_length_m):
    robot = gait_robot(far_world(), step_length_m, start=StartPose(gap_offset_m=-3.0))
    x0 = robot.body_position.copy()
    anchors = {}
    sliding = []

    def check_stance(r, phase):
        # Mid single-support of either tripod: the stance feet stay where they touched down.
        if abs(phase % 0.5 - 0.25) < 0.1:
            for leg in np.flatnonzero(r.contacts):
                key = (leg, round(r.time_s - (phase % 0.5)))
                p = r.feet_world[leg]
                anchors.setdefault(key, p)
                sliding.append(np.linalg.norm(p - anchors[key]))

    cycles = 6
    walk(robot, cycles, step_length_m, on_tick=check_stance)
    npt.assert_allclose(robot.body_position - x0, (cycles * step_length_m, 0.0, 0.0), atol=1e-6)
    npt.assert_allclose(robot.body_rpy, (0.0, 0.0, 0.0), atol=1e-9)
    assert max(sliding) < 1e-9
    assert robot.slide_distance_m == 0.0
    falls = robot.footfalls
    for leg in range(6):
        x = falls[falls[:, COL['leg']] == leg, COL['x_m']]
        assert len(x) >= cycles - 1
        npt.assert_allclose(np.diff(x), step_length_m, atol=1e-6)
    assert not falls[:, COL['in_hole']].any()
    npt.assert_allclose(falls[:, COL['z_m']], 0.0)
    # The feet of a tripod touch down together (within a few physics steps), and the two
    # tripods alternate half a cycle apart.
    times = np.sort(falls[:, COL['t_s']])
    starts = times[np.r_[True, np.diff(times) > 0.05]]
    npt.assert_allclose(np.diff(starts), CYCLE_S / 2, atol=0.011)
    assert len(starts) * 3 == len(times)


def test_non_rigid_stance_commands_make_the_feet_slide():
    # From the standing posture, command the gait's first posture with every foot down:
    # tripod A's feet go back and tripod B's forward by stroke / 2 in base_link. No rigid body
    # motion can follow that, so each foot strains up to the threshold, then slides.
    step = 0.08
    robot = FakeRobot.from_model(MODEL, far_world())  # lagging servos: gradual strain
    target = tripod_feet(0.0, step)
    target[:, 2] = MODEL.ground_z
    robot.set_command(ik(target))
    robot.advance(1.0)
    assert robot.contacts.all()
    threshold = robot.config.slide_threshold_m
    # The fit turns the body a little (tripod A has two left legs) and takes part of the
    # strain; the feet slide the rest, at most the full stroke / 2 each.
    assert 0.5 * 6 * step / 4 < robot.slide_distance_m < 6 * step / 4
    assert robot.max_stance_residual_m < 0.005  # vs stroke / 2 = 20 mm without sliding
    strain = np.linalg.norm(robot.feet_world[:, :2] - robot._anchor[:, :2], axis=1)
    assert strain.max() <= threshold + 1e-12


def test_servo_lag_shortens_the_stride_a_little():
    ideal = gait_robot(far_world(), 0.08, start=StartPose(gap_offset_m=-3.0))
    lagging = gait_robot(far_world(), 0.08, config=FakeRobotConfig(servo_time_constant_s=0.03),
                         start=StartPose(gap_offset_m=-3.0))
    x0 = ideal.body_position[0], lagging.body_position[0]
    walk(ideal, 4, 0.08)
    walk(lagging, 4, 0.08)
    advance_ideal = ideal.body_position[0] - x0[0]
    advance_lag = lagging.body_position[0] - x0[1]
    assert 0.85 * advance_ideal < advance_lag < advance_ideal - 1e-3


def test_slip_noise_scatters_footfalls_with_the_configured_sigma_and_bias():
    step = 0.08
    clean = gait_robot(far_world(), step, start=StartPose(gap_offset_m=-3.0))
    noisy = gait_robot(far_world(), step, start=StartPose(gap_offset_m=-3.0),
                       noise=NoiseConfig(seed=7, foot_slip_sigma_m=0.002))
    biased = gait_robot(far_world(), step, start=StartPose(gap_offset_m=-3.0),
                        noise=NoiseConfig(seed=7, foot_slip_bias_m=0.001))
    for r in (clean, noisy, biased):
        walk(r, 8, step)
    # Each foot's touchdown relative to the body at touchdown time is what slip disturbs:
    # compare successive touchdowns of the same leg.
    def strides(robot):
        f = robot.footfalls
        return np.concatenate([np.diff(f[f[:, 1] == leg, 2]) for leg in range(6)])

    npt.assert_allclose(strides(clean), step, atol=1e-6)
    spread = np.std(strides(noisy) - step)
    assert 0.001 < spread < 0.006
    # A backward slide at every touchdown costs stride: the biased robot walks less far.
    assert biased.body_position[0] < clean.body_position[0] - 0.005


def test_footfalls_in_holes_are_judged_and_feet_fall_in():
    step = 0.08
    # Start so that the first touchdown of lf (tripod A) lands on the first hole's centre.
    probe = gait_robot(far_world(), step, start=StartPose(gap_offset_m=-3.0))
    walk(probe, 1, step)
    first = probe.footfalls[probe.footfalls[:, 1] == 0][0]
    start_front_x = probe.world.first_gap_centre_x_m - 3.0
    lf_advance = first[COL['x_m']] - start_front_x
    radius = probe.config.foot_radius_m

    width = 0.04
    world = HoleWorld([HoleSegment(0.5, 3)], width, 0.6, 1.0, hole_depth_m=0.03)
    # first_gap_centre = 1.0 - 0.25; put lf's first touchdown at x = 1.0.
    offset = 1.0 - lf_advance - world.first_gap_centre_x_m
    robot = gait_robot(world, step, start=StartPose(gap_offset_m=offset))
    walk(robot, 2, step)
    falls = robot.footfalls
    lf = falls[falls[:, 1] == 0]
    npt.assert_allclose(lf[0, COL['x_m']], 1.0, atol=1e-6)
    assert lf[0, COL['in_hole']] == 1.0
    npt.assert_allclose(lf[0, COL['margin_m']], -width / 2 - radius, atol=1e-6)
    npt.assert_allclose(lf[0, COL['z_m']], -0.03)
    assert robot.footfall_fell_in[np.flatnonzero(falls[:, 1] == 0)[0]]
    assert robot.summary()['feet_fallen_in'] >= 1
    # The other legs stay on solid ground, 0.5 m periods leave them well clear.
    others = falls[(falls[:, 1] != 0) & (falls[:, COL['t_s']] < lf[0, COL['t_s']] + 0.1)]
    assert not others[:, COL['in_hole']].any()


def test_footfall_on_a_hole_edge_is_in_hole_but_supported():
    step = 0.08
    probe = gait_robot(far_world(), step, start=StartPose(gap_offset_m=-3.0))
    walk(probe, 1, step)
    first = probe.footfalls[probe.footfalls[:, 1] == 0][0]
    lf_advance = first[COL['x_m']] - (probe.world.first_gap_centre_x_m - 3.0)
    world = HoleWorld([HoleSegment(0.5, 3)], 0.04, 0.6, 1.0)
    radius = probe.config.foot_radius_m
    # The foot centre 4 mm outside the near edge of the first hole: footprint overlaps it.
    target = 1.0 - 0.02 - 0.004
    offset = target - lf_advance - world.first_gap_centre_x_m
    robot = gait_robot(world, step, start=StartPose(gap_offset_m=offset))
    walk(robot, 1, step)
    index = np.flatnonzero(robot.footfalls[:, 1] == 0)[0]
    row = robot.footfalls[index]
    npt.assert_allclose(row[COL['margin_m']], 0.004 - radius, atol=1e-6)
    assert row[COL['in_hole']] == 1.0
    assert not robot.footfall_fell_in[index]
    assert row[COL['z_m']] == 0.0


def test_bad_commands_are_rejected_and_the_last_one_is_held():
    robot = FakeRobot.from_model(MODEL, far_world())
    q = standing_posture(MODEL)
    bad = q.copy()
    bad[0, 0] = np.nan
    with pytest.raises(ValueError):
        robot.set_command(bad)
    with pytest.raises(ValueError):
        robot.set_command(np.zeros(18))
    npt.assert_allclose(robot.servos.command_rad, q)
    far = q.copy()
    far[0, 0] = 3.0
    assert robot.set_command(far)
    assert robot.servos.command_rad[0, 0] == pytest.approx(MODEL.joint_upper[0])


def test_fk_must_return_six_feet():
    with pytest.raises(ValueError, match='forward kinematics'):
        FakeRobot(lambda q: np.zeros((5, 3)), far_world(), np.zeros((6, 3)))



def test_a_body_left_on_feet_that_do_not_surround_it_tips_onto_the_next_foot():
    # The state a late foot leaves at a tripod handover: lm, lr and rr in stance, the body's
    # centre beyond the lm-rr edge, lf, rf and rm held 1 cm up. (Released by hand: the
    # release rule alone reaches it only when feet land and lift within one physics step.)
    neutral = MODEL.feet_at_yaw(MODEL.hip_yaw)
    robot = FakeRobot.from_model(MODEL, far_world(), ik(neutral), config=IDEAL_SERVOS)
    up = [0, 1, 3]
    lifted = neutral.copy()
    lifted[up, 2] += 0.01
    robot.set_command(ik(lifted))
    robot._contact[up] = False
    robot._armed[up] = True
    rows = robot.advance(0.2)
    # It falls over the lm-rr edge onto rf, the foot farthest from it (0.277 m), and lr
    # lifts off: the body stands on the rf, lm, rr tripod, which surrounds its centre.
    assert rows[:, COL['leg']].tolist() == [1.0]
    assert robot.contacts.tolist() == [False, True, True, False, False, True]
    (ax, ay), (px, py) = neutral[5, :2] - neutral[2, :2], neutral[1, :2] - neutral[2, :2]
    distance = abs(ax * py - ay * px) / math.hypot(ax, ay)
    turned = robot.body_rotation @ np.array([0.0, 0.0, 1.0])
    assert math.acos(turned[2]) == pytest.approx(math.asin(0.01 / distance), rel=0.02)
    assert robot.summary()['tips'] == 1
    assert robot.body_path[-1, BODY_PATH_COLUMNS.index('support_margin_m')] > 0.04
