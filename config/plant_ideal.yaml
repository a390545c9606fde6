# The ideal profile's node parameters (run --plant ideal applies this file after the defaults of
# config/ and before any --params; its world is config/world_ideal.yaml): a quick servo that the
# gait manager's twin does not model, the MuJoCo plant reporting its true joint angles, with no
# deadband or backlash, and perception's settle time without a servo lag.
# The realistic defaults are those of config/fake_robot.yaml, mujoco_robot.yaml and
# gait_manager.yaml.
fake_robot:
  ros__parameters:
    servo_time_constant_s: 0.02
    servo_slew_rate_rad_s: 6.0
mujoco_robot:
  ros__parameters:
    joint_readback: true
    servo_deadband_rad: 0.0
    servo_backlash_rad: 0.0
gait_manager:
  ros__parameters:
    twin_servo_time_constant_s: 0.0
    twin_servo_slew_rate_rad_s: 0.0
perception_node:
  ros__parameters:
    settle_time_s: 0.07
