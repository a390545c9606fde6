"""hexa_bridge's parameters (pure: no rclpy); shipped as ``config/hexa_bridge.yaml``.

See :mod:`hexfft_interfaces.parameters`. ``engage_ramp_s`` and ``engage_tolerance_deg``
change live (the next engage after a hold uses them); the others apply at start. Protocol:
``docs/hexa-protocol.md``; robot swap: ``docs/hexa_bridge.md``.
"""

from hexfft_interfaces.parameters import NodeSchema, ParameterSpec

_POSITIVE = {'range': (0.0, None), 'min_exclusive': True}


def _positive(name, default, description, unit, **kwargs):
    return ParameterSpec(name, 'float', default, description, unit, **_POSITIVE, **kwargs)


SCHEMA = NodeSchema(
    node='hexa_bridge',
    package='hexfft_bringup.hexa.bridge_node',
    yaml_file='hexa_bridge.yaml',
    summary='Run: HEXFFT_HEXA_TOKEN=... python -m hexfft_bringup.hexa.bridge_node --ros-args\n'
            '  --params-file config/hexa_bridge.yaml -p url:=ws://<hexa-ip>:7590/hexfft\n'
            'Protocol: docs/hexa-protocol.md; robot swap: docs/hexa_bridge.md.',
    specs=(
        ParameterSpec('url', 'str', 'ws://127.0.0.1:7590/hexfft', 'WebSocket URL of the '
                      'robot-side skill (wss:// on a shared network: ws:// sends the token in '
                      'clear)'),
        ParameterSpec('token_env', 'str', 'HEXFFT_HEXA_TOKEN', 'environment variable holding '
                      'the shared token (never logged)'),
        ParameterSpec('token_file', 'str', '', 'file whose first line is the token (chmod '
                      '600); used instead of token_env when set'),
        ParameterSpec('hexa_model_file', 'str', '', "HEXA model YAML: offsets, signs ('': "
                      'config/hexa.yaml)'),
        ParameterSpec('camera_file', 'str', '', "camera intrinsics of the robot's frames ('': "
                      'config/camera.yaml)'),
        ParameterSpec('camera_info_file', 'str', '', 'ROS camera_info YAML of the robot\'s '
                      'camera (calibrate --intrinsics, camera_calibration): its K and D are '
                      "published on camera_info ('': the intrinsics and lens of camera_file)"),
        _positive('watchdog_timeout_s', 0.1, 'no joint command for this long: hold', 's'),
        ParameterSpec('robot_hold_timeout_s', 'float', 0.25, 'the skill holds by itself when '
                      'the bridge sends nothing for this long', 's', range=(0.02, 9.999)),
        _positive('heartbeat_period_s', 0.05, 'heartbeat period while idle (under half of '
                  'robot_hold_timeout_s)', 's'),
        ParameterSpec('max_speed_deg_s', 'float[]', [360.0, 360.0, 360.0], 'slew limit per '
                      'joint: coxa, femur, tibia', 'deg/s', lengths=(3,), **_POSITIVE),
        _positive('ready_speed_deg_s', 30.0, 'speed of the start-up move to the ready posture '
                  'and of the start of every engage', 'deg/s'),
        _positive('engage_ramp_s', 1.0, 'ramp from ready_speed_deg_s to the slew limit in an '
                  'engage', 's', read_only=False),
        _positive('engage_tolerance_deg', 1.0, 'an engage ends within this of the command',
                  'deg', read_only=False),
        ParameterSpec('range_margin_deg', 'float', 0.5, "stay this far inside HEXA's joint "
                      'ranges', 'deg', range=(0.0, None)),
        _positive('command_rate_hz', 100.0, 'expected joint command rate (first estimate of '
                  'the move duration)', 'Hz'),
        _positive('max_send_rate_hz', 150.0, 'most joint frames sent per second', 'Hz'),
        ParameterSpec('min_move_ms', 'int', 5, 'shortest move duration of a frame', 'ms',
                      range=(0, None)),
        ParameterSpec('max_move_ms', 'int', 100, 'longest move duration of a frame', 'ms',
                      range=(0, None)),
        _positive('tick_rate_hz', 100.0,
                  "rate of the bridge's own tick (the start-up move's frames, heartbeats, the "
                  'watchdog): the command rate', 'Hz'),
        ParameterSpec('link_thread_priority', 'int', 10, 'SCHED_FIFO priority of the link '
                      'thread (heartbeats, the start-up move, every frame written) and of the '
                      'thread that delivers joint commands (0: normal scheduling; needs '
                      'CAP_SYS_NICE or an rtprio limit)', range=(0, 99)),
        _positive('connect_timeout_s', 2.0, 'connect limit', 's'),
        _positive('link_timeout_s', 1.0, 'robot silence that counts as a lost link', 's'),
        _positive('reconnect_initial_s', 0.2, 'first reconnect delay', 's'),
        _positive('reconnect_max_s', 5.0, 'longest reconnect delay', 's'),
        ParameterSpec('reconnect_factor', 'float', 2.0, 'reconnect delay growth per attempt',
                      range=(1.0, None)),
        ParameterSpec('max_text_bytes', 'int', 65536, 'larger text frames from the robot are '
                      'dropped and counted', 'B', range=(1, None)),
        ParameterSpec('max_jpeg_bytes', 'int', 2097152, 'larger camera frames from the robot '
                      'are dropped and counted', 'B', range=(1, None)),
        ParameterSpec('camera_rate_hz', 'float', 10.0, 'camera frames the skill is asked to '
                      'send (0: none)', 'Hz', range=(0.0, 100.0)),
        ParameterSpec('camera_quality', 'int', 85, 'JPEG quality the skill is asked for',
                      range=(1, 100)),
        ParameterSpec('feedback_rate_hz', 'float', 50.0, 'joint feedback the skill is asked '
                      'to send (0: none)', 'Hz', range=(0.0, 1000.0)),
        _positive('clock_sync_period_s', 1.0, 'clock-sync ping period once the window is full '
                  '(protocol 1.1)', 's'),
        ParameterSpec('clock_sync_window', 'int', 16, 'clock-sync samples the least-delay '
                      'estimate is taken from', range=(1, 1000)),
        _positive('warn_period_s', 2.0, 'time between repeated warnings of one kind', 's'),
        ParameterSpec('ready_joint_positions', 'float[]', [0.0], 'where the start-up move '
                      "goes: 18 joint angles in canonical order ([0.0]: the model's standing "
                      'posture)', 'rad', lengths=(1, 18)),
    ),
)
