# robustness row 1: servo 60 ms, 8 rad/s
fake_robot:
  ros__parameters:
    servo_time_constant_s: 0.06
    servo_slew_rate_rad_s: 8.0
gait_manager:
  ros__parameters:
    twin_servo_time_constant_s: 0.06
    twin_servo_slew_rate_rad_s: 8.0
