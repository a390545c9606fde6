"""The fake robot's imperfections: servo deadband and backlash, no read-back, plant kinematics
that differ from the planner's model (all off by default)."""

import dataclasses
import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.sim.fake_robot import FakeRobot
from hexfft_bringup.sim.servo import ServoBank
from hexfft_bringup.sim.simulation import build_simulation
from hexfft_bringup.sim.world import HoleSegment, HoleWorld, NoiseConfig, StartPose
from hexfft_cpg.kinematics import load_hexa_model, standing_posture

MODEL = load_hexa_model()


def far_world():
    return HoleWorld([HoleSegment(0.095, 3)], 0.04, 0.6, 5.0)


def test_deadband_stops_the_motor_half_a_band_short():
    band = math.radians(1.0)
    bank = ServoBank(0.02, 100.0, np.zeros((6, 3)), deadband_rad=band)
    bank.set_command(np.full((6, 3), 0.1))
    for _ in range(2000):
        bank.step(0.002)
    npt.assert_allclose(bank.position_rad, 0.1 - band / 2, atol=1e-9)
    # A command within the band does not move it at all.
    bank.set_command(np.full((6, 3), 0.1 - band / 2 + 0.4 * band))
    before = bank.position_rad.copy()
    bank.step(0.002)
    npt.assert_array_equal(bank.position_rad, before)


def test_backlash_holds_the_output_until_the_play_is_taken_up():
    play = math.radians(2.0)
    bank = ServoBank(0.01, 100.0, np.zeros((6, 3)), backlash_rad=play)
    bank.set_command(np.full((6, 3), 0.2))
    for _ in range(1000):
        bank.step(0.002)
    # Driven forwards the output trails the motor by half the play.
    npt.assert_allclose(bank.motor_rad, 0.2, atol=1e-9)
    npt.assert_allclose(bank.position_rad, 0.2 - play / 2, atol=1e-9)
    # Reversing by less than the play moves the motor but not the output.
    bank.set_command(np.full((6, 3), 0.2 - 0.8 * play))
    for _ in range(1000):
        bank.step(0.002)
    npt.assert_allclose(bank.position_rad, 0.2 - play / 2, atol=1e-9)
    # Reversing further drags it the other way, half the play ahead of the motor.
    bank.set_command(np.full((6, 3), 0.0))
    for _ in range(1000):
        bank.step(0.002)
    npt.assert_allclose(bank.position_rad, play / 2, atol=1e-9)


def test_negative_deadband_or_backlash_is_refused():
    with pytest.raises(ValueError, match='deadband_rad'):
        ServoBank(0.02, 6.0, np.zeros((6, 3)), deadband_rad=-0.01)
    with pytest.raises(ValueError, match='servo_backlash_rad'):
        NoiseConfig(servo_backlash_rad=-0.01)
    with pytest.raises(ValueError, match='joint_readback'):
        NoiseConfig(joint_readback=1.0)


def test_without_read_back_the_robot_echoes_its_commands():
    q0 = standing_posture(MODEL)
    echo = FakeRobot.from_model(MODEL, far_world(), q0, noise=NoiseConfig(
        joint_readback=False, joint_measurement_sigma_rad=0.01))
    command = q0.copy()
    command[:, 1] += 0.1
    echo.set_command(command)
    echo.advance(0.01)  # the servos are still on their way
    npt.assert_array_equal(echo.measured_joint_positions(), command)
    assert np.abs(echo.joint_positions - command).max() > 0.01
    npt.assert_array_equal(echo.joint_velocities, 0.0)
    measured = FakeRobot.from_model(MODEL, far_world(), q0)
    measured.set_command(command)
    measured.advance(0.01)
    npt.assert_allclose(measured.measured_joint_positions(), measured.joint_positions)


def test_noise_off_restores_the_ideal_robot():
    noisy = NoiseConfig(servo_deadband_rad=0.01, servo_backlash_rad=0.01, joint_readback=False,
                        plant_tibia_length_error_m=0.003)
    ideal = noisy.without_noise()
    assert ideal.joint_readback and ideal.servo_backlash_rad == 0.0
    assert ideal.plant_model(MODEL) is MODEL


def test_plant_kinematics_differ_from_the_model_by_the_configured_amounts():
    noise = NoiseConfig(plant_coxa_length_error_m=0.001, plant_femur_length_error_m=-0.002,
                        plant_tibia_length_error_m=0.003, plant_hip_radius_error_m=0.002,
                        plant_standing_height_error_m=0.004)
    plant = noise.plant_model(MODEL)
    npt.assert_allclose([plant.coxa_length - MODEL.coxa_length,
                         plant.femur_length - MODEL.femur_length,
                         plant.tibia_length - MODEL.tibia_length,
                         plant.hip_radius - MODEL.hip_radius,
                         MODEL.hip_height - plant.hip_height],
                        [0.001, -0.002, 0.003, 0.002, 0.004], atol=1e-12)
    q = standing_posture(MODEL)
    ideal = FakeRobot.from_model(MODEL, far_world(), q, start=StartPose(gap_offset_m=-1.0))
    other = FakeRobot.from_model(plant, far_world(), q, start=StartPose(gap_offset_m=-1.0))
    # Same joint angles, a body standing higher: by the standing-height error plus what the
    # longer tibia and shorter femur add.
    feet_ideal = MODEL.forward_kinematics(q)
    feet_plant = plant.forward_kinematics(q)
    expected = -feet_plant[:, 2].min() - (-feet_ideal[:, 2].min())
    npt.assert_allclose(other.body_position[2] - ideal.body_position[2], expected, atol=1e-9)
    assert expected > 0.004


def test_world_file_errors_reach_the_simulation(tmp_path):
    import yaml

    from hexfft_interfaces.config import config_path

    shipped = NoiseConfig.from_dict(yaml.safe_load(config_path('world.yaml').read_text())[
        'noise'])
    assert not shipped.joint_readback and shipped.servo_backlash_rad > 0.0
    assert shipped.plant_model(MODEL) != MODEL  # the shipped, realistic plant is not the model
    data = yaml.safe_load(config_path('world_ideal.yaml').read_text())
    ideal = NoiseConfig.from_dict(data['noise'])
    assert ideal.joint_readback and ideal.servo_backlash_rad == 0.0
    assert ideal.plant_model(MODEL) is MODEL  # the ideal profile's plant is the model
    data['noise'].update(plant_hip_radius_error_m=0.003, joint_readback=False,
                         servo_backlash_rad=0.01)
    path = tmp_path / 'world.yaml'
    path.write_text(yaml.safe_dump(data))
    sim = build_simulation(world_file=path)
    assert sim.model is not None and sim.model.hip_radius == MODEL.hip_radius
    npt.assert_allclose(sim.robot.servos.backlash_rad, 0.01)
    assert not sim.robot.noise.joint_readback
    base = dataclasses.replace(MODEL, hip_radius=MODEL.hip_radius + 0.003)
    q = sim.robot.joint_positions
    npt.assert_allclose(sim.robot.feet_body, base.forward_kinematics(q), atol=1e-12)
