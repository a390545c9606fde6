"""perception_node's parameters (pure: no rclpy); shipped as ``config/perception.yaml``.

See :mod:`hexfft_interfaces.parameters`. ``min_confidence`` and ``max_rate_hz`` change live
(``ros2 param set``); the others apply at start.
"""

from hexfft_interfaces.parameters import NodeSchema, ParameterSpec

METHODS = ('centres', 'fft', 'interp', 'argmax')
"""Period estimators (:data:`hexfft_perception.pipeline.PIPELINE_METHODS`; a test keeps them
equal)."""

SCHEMA = NodeSchema(
    node='perception_node',
    package='hexfft_perception.perception_node',
    yaml_file='perception.yaml',
    summary='Run: python -m hexfft_perception.perception_node --ros-args --params-file '
            'config/perception.yaml',
    specs=(
        ParameterSpec('calibration_file', 'str', 'calibration.yaml',
                      "bird's-eye calibration YAML from python -m hexfft_perception.calibrate "
                      '(required)'),
        ParameterSpec('hsv_lower', 'int[]', [5, 100, 70], 'lower HSV bound of the hole colour '
                      '(OpenCV: H 0..179, S and V 0..255)', range=(0, 255), lengths=(3,)),
        ParameterSpec('hsv_upper', 'int[]', [25, 255, 255], 'upper HSV bound of the hole '
                      'colour', range=(0, 255), lengths=(3,)),
        ParameterSpec('min_confidence', 'float', 0.5, 'estimates below this confidence are '
                      'not published', range=(0.0, 1.0), read_only=False),
        ParameterSpec('max_rate_hz', 'float', 10.0, 'most frames processed per second; newer '
                      'frames replace older ones while busy', 'Hz', range=(0.0, 1000.0),
                      min_exclusive=True, read_only=False),
        ParameterSpec('method', 'str', 'centres', 'period estimator (argmax: the paper\'s)',
                      choices=METHODS),
        ParameterSpec('metric', 'str', 'calibration', 'pixels to metres: the calibration\'s '
                      'scale, or the pinhole model (Eqs. 9-10)',
                      choices=('calibration', 'pinhole')),
        ParameterSpec('focal_px', 'float', 685.0, 'focal length for metric pinhole', 'px',
                      range=(0.0, None), min_exclusive=True),
        ParameterSpec('pinhole_distance_m', 'float', 0.257, 'camera to image-centre ground '
                      'distance for metric pinhole', 'm', range=(0.0, None),
                      min_exclusive=True),
        ParameterSpec('warn_period_s', 'float', 5.0, 'time between repeated warnings of one '
                      'kind', 's', range=(0.0, None), min_exclusive=True),
        ParameterSpec('pipeline_process', 'bool', True, "run the pipeline in a child process, "
                      "off this process's GIL (adds a few ms per frame)"),
        ParameterSpec('child_timeout_s', 'float', 2.0, 'with pipeline_process: a child '
                      'process that gives no result for a frame within this is hung (or '
                      'stopped): it is killed and a new one started', 's', range=(0.0, 600.0),
                      min_exclusive=True),
        ParameterSpec('require_photograph_posture', 'bool', True, 'measure only frames taken '
                      'in the settled photograph posture (gait_state, joint_states): the '
                      'calibrated camera pose; false measures every frame'),
        ParameterSpec('settle_time_s', 'float', 0.19, 'frames stamped less than this after '
                      'the photograph posture was reported are not measured (as the gait '
                      "manager's settle time with its twin's servo lag: 0.07 s and 3 time "
                      'constants of a 40 ms servo, which without read-back no joint_states '
                      'can show)', 's', range=(0.0, 10.0)),
        ParameterSpec('posture_tolerance_rad', 'float', 0.01, 'with joint feedback, frames '
                      'count from the first joint_states within this of the joint_commands in '
                      'the posture; 0: the settle time alone', 'rad', range=(0.0, 1.0)),
        ParameterSpec('pitch_check', 'bool', True, "check the camera's pitch against the "
                      "calibration's from the holes' spacing, correct the period for it, and "
                      'publish no frame whose period it cannot pin (needs a calibration with '
                      'intrinsics; status says what it found)'),
        ParameterSpec('max_pitch_error_rad', 'float', 0.026, 'largest pitch error the check '
                      'corrects; beyond it frames are refused (recalibrate)', 'rad',
                      range=(0.0, 0.06), min_exclusive=True),
        ParameterSpec('max_period_sigma_m', 'float', 0.0005, 'largest period uncertainty '
                      '(1 sigma) after the pitch correction that is published', 'm',
                      range=(0.0, 0.01), min_exclusive=True),
        ParameterSpec('pitch_check_postures', 'int', 1, 'photograph postures whose frames '
                      "measure the pitch, the first ones (the robot stands as for the "
                      "calibration: a pitch there is the mount's); later ones are corrected "
                      "by it, since each has the body's own tilt; 0: every posture afresh",
                      range=(0, None)),
    ),
)


def pitch_check_config(values):
    """The pitch check's settings from the node's parameters (None when ``pitch_check`` is
    false).

    Returns
    -------
    hexfft_perception.pose_check.PitchCheckConfig or None
    """
    from hexfft_perception.pose_check import PitchCheckConfig

    if not values['pitch_check']:
        return None
    return PitchCheckConfig(max_pitch_error_rad=values['max_pitch_error_rad'],
                            max_period_sigma_m=values['max_period_sigma_m'],
                            measured_postures=values['pitch_check_postures'])
