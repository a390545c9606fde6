# robustness row 10: MuJoCo: servo 100 ms, 4 rad/s
mujoco_robot:
  ros__parameters:
    servo_time_constant_s: 0.1
    servo_slew_rate_rad_s: 4.0
gait_manager:
  ros__parameters:
    twin_servo_time_constant_s: 0.1
    twin_servo_slew_rate_rad_s: 4.0
