# Parameters of hexfft_perception's perception_node (ros__parameters form).
# Run: python -m hexfft_perception.perception_node --ros-args --params-file config/perception.yaml
perception_node:
  ros__parameters:
    # Bird's-eye calibration from `python -m hexfft_perception.calibrate` (required).
    calibration_file: "calibration.yaml"
    # HSV bounds of the hole colour (OpenCV units: H 0..179, S and V 0..255); orange.
    hsv_lower: [5, 100, 70]
    hsv_upper: [25, 255, 255]
    # Estimates below this confidence (0..1) are not published.
    min_confidence: 0.5
    # Frames processed per second at most; newer frames replace older ones while busy.
    max_rate_hz: 10.0
    # Period estimator: centres (default), fft, interp, argmax (the paper's).
    method: "centres"
    # Pixels to metres: "calibration" (the calibration's scale) or "pinhole" (Eqs. 9-10).
    metric: "calibration"
    focal_px: 685.0
    pinhole_distance_m: 0.257
    # Seconds between repeated warnings of the same kind.
    warn_period_s: 5.0
    # Run the pipeline in one child process, off the GIL of a CPG in the same process: with it
    # the CPG's 100 Hz keeps p99 10.0-10.1 ms beside 30 frames a second (in this process's
    # thread: 10.0-11.0 ms); it adds 4-6 ms per frame. false: the pipeline runs in this process.
    pipeline_process: true
    # Measure only frames taken in the photograph posture the calibration was made in, once it
    # has settled: at least settle_time_s after the CPG's gait_state reports it and, with joint
    # feedback, after the first joint_states within posture_tolerance_rad of joint_commands.
    # Other frames are counted on perception/status, never published. false: every frame.
    require_photograph_posture: true
    settle_time_s: 0.07
    posture_tolerance_rad: 0.01
