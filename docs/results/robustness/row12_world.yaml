# robustness row 12: MuJoCo: start yaw 3 deg, 1 cm into the gap, plant links +2 mm, hips +3 mm
world:
  hole_width_m: 0.04
  lateral_extent_m: 0.6
  first_hole_centre_x_m: 0.3
  hole_depth_m: 0.03
  segments:
  - period_m: 0.095
    holes: 60
  - period_m: 0.12
    holes: 40
  hole_bgr:
  - 20
  - 120
  - 245
  ground_bgr:
  - 150
  - 155
  - 160
start:
  gap_offset_m: 0.01
  y_m: 0.0
  yaw_rad: 0.05235987755982989
noise:
  seed: 1
  foot_slip_sigma_m: 0.001
  foot_slip_bias_m: 0.0003
  servo_time_constant_spread: 0.1
  joint_measurement_sigma_rad: 0.002
  camera_noise_sigma: 3.0
  camera_blur_sigma_px: 0.7
  camera_jpeg_quality: 85
  camera_pitch_error_rad: 0.005
  camera_height_error_m: 0.001
  camera_pitch_shift_rad: 0.0
  camera_height_shift_m: 0.0
  calibration_board_position_error_m: 0.003
  calibration_board_yaw_error_rad: 0.0
  servo_deadband_rad: 0.005
  servo_backlash_rad: 0.005
  joint_readback: false
  plant_coxa_length_error_m: 0.001
  plant_femur_length_error_m: 0.002
  plant_tibia_length_error_m: 0.002
  plant_hip_radius_error_m: 0.003
  plant_standing_height_error_m: 0.001
