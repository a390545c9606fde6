# Parameters of hexfft_perception.perception_node (perception_node, ros__parameters form).
# Run: python -m hexfft_perception.perception_node --ros-args --params-file config/perception.yaml
# Generated from the schema: python -m hexfft_interfaces.parameters --write
# (reference: docs/parameters.md).
perception_node:
  ros__parameters:
    # bird's-eye calibration YAML from python -m hexfft_perception.calibrate (required)
    calibration_file: "calibration.yaml"
    # lower HSV bound of the hole colour (OpenCV: H 0..179, S and V 0..255); 0 .. 255
    hsv_lower: [5, 100, 70]
    # upper HSV bound of the hole colour; 0 .. 255
    hsv_upper: [25, 255, 255]
    # estimates below this confidence are not published; 0 .. 1; live
    min_confidence: 0.5
    # most frames processed per second; newer frames replace older ones while busy [Hz]; > 0,
    # <= 1000; live
    max_rate_hz: 10.0
    # period estimator (argmax: the paper's); centres, fft, interp, argmax
    method: "centres"
    # pixels to metres: the calibration's scale, or the pinhole model (Eqs. 9-10); calibration,
    # pinhole
    metric: "calibration"
    # focal length for metric pinhole [px]; > 0
    focal_px: 685.0
    # camera to image-centre ground distance for metric pinhole [m]; > 0
    pinhole_distance_m: 0.257
    # time between repeated warnings of one kind [s]; > 0
    warn_period_s: 5.0
    # run the pipeline in a child process, off this process's GIL (adds a few ms per frame)
    pipeline_process: true
    # with pipeline_process: a child process that gives no result for a frame within this is
    # hung (or stopped): it is killed and a new one started [s]; > 0, <= 600
    child_timeout_s: 2.0
    # measure only frames taken in the settled photograph posture (gait_state, joint_states):
    # the calibrated camera pose; false measures every frame
    require_photograph_posture: true
    # frames stamped less than this after the photograph posture was reported are not measured
    # (as the gait manager's settle time with its twin's servo lag: 0.07 s and 3 time constants
    # of a 40 ms servo, which without read-back no joint_states can show) [s]; 0 .. 10
    settle_time_s: 0.19
    # with joint feedback, frames count from the first joint_states within this of the
    # joint_commands in the posture; 0: the settle time alone [rad]; 0 .. 1
    posture_tolerance_rad: 0.01
    # check the camera's pitch against the calibration's from the holes' spacing, correct the
    # period for it, and publish no frame whose period it cannot pin (needs a calibration with
    # intrinsics; status says what it found)
    pitch_check: true
    # largest pitch error the check corrects; beyond it frames are refused (recalibrate) [rad];
    # > 0, <= 0.06
    max_pitch_error_rad: 0.026
    # largest period uncertainty (1 sigma) after the pitch correction that is published [m]; >
    # 0, <= 0.01
    max_period_sigma_m: 0.0005
    # photograph postures whose frames measure the pitch, the first ones (the robot stands as
    # for the calibration: a pitch there is the mount's); later ones are corrected by it, since
    # each has the body's own tilt; 0: every posture afresh; >= 0
    pitch_check_postures: 1
