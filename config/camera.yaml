# Camera intrinsics and the photograph-posture camera pose, shared by the perception package
# (tests, benchmark, calibration defaults) and the fake robot's rendered camera.
# Read with hexfft_perception.camera.load_camera_config(); the built-in defaults equal this file.
camera:
  # 640x480, f = 685 px (the paper's Table 1 average), through a wide-angle barrel lens.
  width: 640
  height: 480
  fx: 685.0
  fy: 685.0
  cx: 319.5
  cy: 239.5
  # ROS/OpenCV plumb_bob lens distortion [k1, k2, p1, p2, k3]; all zero for an ideal pinhole.
  # The fake robot's camera renders through it; perception learns it from
  # `python -m hexfft_perception.calibrate --intrinsics` (the in-loop calibration does).
  distortion_model: plumb_bob
  distortion: [-0.2, 0.05, 0.0, 0.0, 0.0]
photograph_mount:
  # Camera optical centre in base_footprint (m) while the robot holds the photograph posture,
  # and the downward tilt of the optical axis below the horizontal (deg).
  x: 0.05
  y: 0.0
  z: 0.14
  pitch_deg: 33.0
  yaw_deg: 0.0
  roll_deg: 0.0
