# The fake robot's hole world (read by hexfft_bringup.sim.world.load_world_config): the
# realistic profile, a plant that is not the planner's model (`make demo` and the tests use it).
# config/world_ideal.yaml with config/plant_ideal.yaml is the ideal one (run --plant ideal).
# Frame `world`: x along the walking direction, y left, z up, ground at z = 0 (metres, radians).
# Hole k is the rectangle |x - c_k| <= width/2, |y| <= lateral_extent_m/2; the centres c_k start
# at first_hole_centre_x_m and advance by the period of the segment the hole belongs to.

world:
  # The paper's experiment: holes 9.5 cm apart (section 4.4). The hole width is not in the
  # paper; 4 cm leaves 5.5 cm of solid ground per gap at 9.5 cm.
  hole_width_m: 0.04
  lateral_extent_m: 0.60        # holes span the whole walkway (the robot is ~0.45 m wide)
  first_hole_centre_x_m: 0.30
  hole_depth_m: 0.03            # a foot that falls in finds the hole floor 3 cm down
  # Segments of evenly spaced holes, in order. The first hole of a segment lies one period of
  # that segment after the last hole of the previous one. The second segment is the sudden
  # change of spacing (9.5 -> 12 cm after 60 holes); set its `holes` to 0 to walk a uniform field.
  segments:
    - {period_m: 0.095, holes: 60}
    - {period_m: 0.120, holes: 40}
  # Colours (blue, green, red): the renderer's orange holes on grey concrete.
  hole_bgr: [20, 120, 245]
  ground_bgr: [150, 155, 160]

# The start pose "in the gap before the first hole": the front feet's touchdown points (mean x of
# lf and rf in the standing posture) sit at the centre of that gap, defined as half a period of
# the first segment before the first hole's centre, plus gap_offset_m. The body starts level,
# standing, with its centre at y = y_m and heading yaw_rad.
start:
  gap_offset_m: 0.0
  y_m: 0.0
  yaw_rad: 0.0

# Noise and calibration error (set any to 0 to switch it off).
noise:
  seed: 1
  foot_slip_sigma_m: 0.001          # random slide of a foot at touchdown, per axis (m)
  foot_slip_bias_m: 0.0003          # mean slide per touchdown, backwards along the body (m)
  servo_time_constant_spread: 0.10  # relative spread of the servo time constants
  joint_measurement_sigma_rad: 0.002  # noise on the reported joint angles (rad)
  camera_noise_sigma: 3.0           # additive image noise (grey levels)
  camera_blur_sigma_px: 0.7         # Gaussian blur (px)
  camera_jpeg_quality: 85           # JPEG round trip, as HEXA's camera (0 = off)
  camera_pitch_error_rad: 0.005     # true camera mount pitched 0.29 deg further down than nominal
  camera_height_error_m: 0.001      # and 1 mm higher
  # The mount moved after calibration (a knock): pitched further down and raised by these on
  # top (rad, m); the in-loop calibration does not see them, the walk does.
  camera_pitch_shift_rad: 0.0
  camera_height_shift_m: 0.0
  # The in-loop calibration's ground chessboard lies 3 mm from where the user is told to put it
  # (direction from the seed); the calibration assumes it does not. Its yaw error is 0 here:
  # with 1 degree (0.0175) the walk through the HEXA bridge stops or puts feet in holes (see
  # docs/known_issues.md).
  calibration_board_position_error_m: 0.003
  calibration_board_yaw_error_rad: 0.0
  # The fake robot's servo imperfections (full widths, rad: about 0.3 degree each, a hobby
  # servo's) and its joint read-back: true reports measured angles, false echoes the commands
  # as a HEXA skill must (the MIND SDK has no joint getter). The servo's time constant (40 ms)
  # and slew limit (6 rad/s) are in config/fake_robot.yaml, the MuJoCo plant's servo in
  # config/mujoco_robot.yaml, and the servo model the gait manager is configured with in
  # config/gait_manager.yaml (twin_servo_*).
  servo_deadband_rad: 0.005
  servo_backlash_rad: 0.005
  joint_readback: false
  # Plant kinematics against the HEXA model the planner uses (m): links, hip radius and the
  # height the body stands at for the same joint angles, each off by a millimetre or two, as
  # the estimates of config/hexa.yaml would be. Used by the fake robot and the MuJoCo plant;
  # the planner, CPG and calibration only know config/hexa.yaml.
  plant_coxa_length_error_m: 0.001
  plant_femur_length_error_m: 0.002
  plant_tibia_length_error_m: -0.001
  plant_hip_radius_error_m: 0.002
  plant_standing_height_error_m: 0.001
