"""fake_robot's parameters (pure: no rclpy); shipped as ``config/fake_robot.yaml``.

See :mod:`hexfft_interfaces.parameters`. ``camera_enabled`` changes live (``ros2 param set
/fake_robot camera_enabled false``: a lost camera); the others apply at start. The hole world,
the start pose and the noise are in ``config/world.yaml``.
"""

from hexfft_interfaces.parameters import NodeSchema, ParameterSpec

_POSITIVE = {'range': (0.0, None), 'min_exclusive': True}
_ZERO_OR_MORE = {'range': (0.0, None)}

SCHEMA = NodeSchema(
    node='fake_robot',
    package='hexfft_bringup.sim.fake_robot_node',
    yaml_file='fake_robot.yaml',
    summary='Run: python -m hexfft_bringup.sim.fake_robot_node --ros-args --params-file '
            'config/fake_robot.yaml\nThe hole world, the start pose and the noise are in '
            'config/world.yaml.',
    specs=(
        ParameterSpec('world_file', 'str', '', "world YAML ('': config/world.yaml)"),
        ParameterSpec('hexa_model_file', 'str', '', "HEXA model YAML ('': config/hexa.yaml)"),
        ParameterSpec('camera_file', 'str', '', "camera YAML ('': config/camera.yaml)"),
        ParameterSpec('override_hole_period_m', 'float', 0.0, 'hole period of one uniform '
                      'field (0: the world file)', 'm', **_ZERO_OR_MORE),
        ParameterSpec('override_hole_width_m', 'float', 0.0, 'hole width (0: the world file)',
                      'm', **_ZERO_OR_MORE),
        ParameterSpec('override_hole_count', 'int', 0, 'holes of one uniform field (0: the '
                      'world file)', range=(0, None)),
        ParameterSpec('noise', 'bool', True, 'false switches off every noise and calibration '
                      'error of the world file'),
        ParameterSpec('seed', 'int', -1, "random seed (-1: the world file's)",
                      range=(-1, None)),
        ParameterSpec('physics_dt_s', 'float', 0.002, 'fixed physics step', 's', **_POSITIVE),
        ParameterSpec('update_period_s', 'float', 0.01, 'simulated time advanced per timer '
                      'tick (at least physics_dt_s)', 's', **_POSITIVE),
        ParameterSpec('max_catch_up_s', 'float', 0.1, 'most simulated time advanced per tick '
                      'when following the node clock', 's', **_POSITIVE),
        ParameterSpec('publish_clock', 'bool', False, 'own simulated time and publish /clock '
                      '(the other nodes then need use_sim_time true)'),
        ParameterSpec('real_time_factor', 'float', 1.0, 'simulated seconds per wall second '
                      'with publish_clock', **_POSITIVE),
        ParameterSpec('foot_radius_m', 'float', 0.01, 'foot radius for footfall judging', 'm',
                      **_POSITIVE),
        ParameterSpec('servo_time_constant_s', 'float', 0.04, 'servo lag (config/'
                      'plant_ideal.yaml: 0.02)', 's', **_POSITIVE),
        ParameterSpec('servo_slew_rate_rad_s', 'float', 6.0, 'servo slew limit', 'rad/s',
                      **_POSITIVE),
        ParameterSpec('touch_tolerance_m', 'float', 0.0001, 'a foot this close to the ground '
                      'touches it', 'm', **_POSITIVE),
        ParameterSpec('release_height_m', 'float', 0.0005, 'a stance foot lifts off (and a new '
                      'footfall is armed) this far above its anchor', 'm', **_POSITIVE),
        ParameterSpec('slide_threshold_m', 'float', 0.001, 'a stance foot strained farther '
                      'than this from where it stands slides', 'm', **_POSITIVE),
        ParameterSpec('path_log_period_s', 'float', 0.02, 'period of the body-path log kept '
                      'for summaries and plots', 's', **_POSITIVE),
        ParameterSpec('camera_enabled', 'bool', True, 'render and publish camera frames',
                      read_only=False),
        ParameterSpec('camera_rate_hz', 'float', 15.0, 'camera frame rate in simulated time',
                      'Hz', **_POSITIVE),
        ParameterSpec('camera_always', 'bool', False, 'render frames with no subscriber too'),
        ParameterSpec('camera_encoding', 'str', 'bgr8', 'encoding of camera/image_raw',
                      choices=('bgr8', 'rgb8')),
        ParameterSpec('warn_period_s', 'float', 2.0, 'time between repeated warnings of one '
                      'kind', 's', **_POSITIVE),
        ParameterSpec('initial_joint_positions', 'float[]', [0.0], '18 joint angles in '
                      "canonical order to start in ([0.0]: the core's standing posture)",
                      'rad', lengths=(1, 18)),
    ),
)


def robot_config(values):
    """The simulation settings of :class:`~hexfft_bringup.sim.fake_robot.FakeRobot` from the
    node's parameters.

    Parameters
    ----------
    values : dict
        ``{name: value}`` of this schema (missing names take their defaults).

    Returns
    -------
    hexfft_bringup.sim.fake_robot.FakeRobotConfig

    Raises
    ------
    ValueError
        For a value that is not finite and > 0 (the message names it).
    """
    from hexfft_bringup.sim.fake_robot import FakeRobotConfig

    p = {**SCHEMA.defaults(), **values}
    return FakeRobotConfig(**{name: p[name] for name in (
        'physics_dt_s', 'foot_radius_m', 'servo_time_constant_s', 'servo_slew_rate_rad_s',
        'touch_tolerance_m', 'release_height_m', 'path_log_period_s', 'slide_threshold_m')})
