# Parameters of hexfft_bringup.hexa.bridge_node (hexa_bridge, ros__parameters form).
# Run: HEXFFT_HEXA_TOKEN=... python -m hexfft_bringup.hexa.bridge_node --ros-args
#   --params-file config/hexa_bridge.yaml -p url:=ws://<hexa-ip>:7590/hexfft
# Protocol: docs/hexa-protocol.md; robot swap: docs/hexa_bridge.md.
# Generated from the schema: python -m hexfft_interfaces.parameters --write
# (reference: docs/parameters.md).
hexa_bridge:
  ros__parameters:
    # WebSocket URL of the robot-side skill (wss:// on a shared network: ws:// sends the token
    # in clear)
    url: "ws://127.0.0.1:7590/hexfft"
    # environment variable holding the shared token (never logged)
    token_env: "HEXFFT_HEXA_TOKEN"
    # file whose first line is the token (chmod 600); used instead of token_env when set
    token_file: ""
    # HEXA model YAML: offsets, signs ('': config/hexa.yaml)
    hexa_model_file: ""
    # camera intrinsics of the robot's frames ('': config/camera.yaml)
    camera_file: ""
    # ROS camera_info YAML of the robot's camera (calibrate --intrinsics, camera_calibration):
    # its K and D are published on camera_info ('': the intrinsics and lens of camera_file)
    camera_info_file: ""
    # no joint command for this long: hold [s]; > 0
    watchdog_timeout_s: 0.1
    # the skill holds by itself when the bridge sends nothing for this long [s]; 0.02 .. 9.999
    robot_hold_timeout_s: 0.25
    # heartbeat period while idle (under half of robot_hold_timeout_s) [s]; > 0
    heartbeat_period_s: 0.05
    # slew limit per joint: coxa, femur, tibia [deg/s]; > 0
    max_speed_deg_s: [360.0, 360.0, 360.0]
    # speed of the start-up move to the ready posture and of the start of every engage [deg/s];
    # > 0
    ready_speed_deg_s: 30.0
    # ramp from ready_speed_deg_s to the slew limit in an engage [s]; > 0; live
    engage_ramp_s: 1.0
    # an engage ends within this of the command [deg]; > 0; live
    engage_tolerance_deg: 1.0
    # stay this far inside HEXA's joint ranges [deg]; >= 0
    range_margin_deg: 0.5
    # expected joint command rate (first estimate of the move duration) [Hz]; > 0
    command_rate_hz: 100.0
    # most joint frames sent per second [Hz]; > 0
    max_send_rate_hz: 150.0
    # shortest move duration of a frame [ms]; >= 0
    min_move_ms: 5
    # longest move duration of a frame [ms]; >= 0
    max_move_ms: 100
    # rate of the bridge's own tick (the start-up move's frames, heartbeats, the watchdog): the
    # command rate [Hz]; > 0
    tick_rate_hz: 100.0
    # SCHED_FIFO priority of the link thread (heartbeats, the start-up move, every frame
    # written) and of the thread that delivers joint commands (0: normal scheduling; needs
    # CAP_SYS_NICE or an rtprio limit); 0 .. 99
    link_thread_priority: 10
    # connect limit [s]; > 0
    connect_timeout_s: 2.0
    # robot silence that counts as a lost link [s]; > 0
    link_timeout_s: 1.0
    # first reconnect delay [s]; > 0
    reconnect_initial_s: 0.2
    # longest reconnect delay [s]; > 0
    reconnect_max_s: 5.0
    # reconnect delay growth per attempt; >= 1
    reconnect_factor: 2.0
    # larger text frames from the robot are dropped and counted [B]; >= 1
    max_text_bytes: 65536
    # larger camera frames from the robot are dropped and counted [B]; >= 1
    max_jpeg_bytes: 2097152
    # camera frames the skill is asked to send (0: none) [Hz]; 0 .. 100
    camera_rate_hz: 10.0
    # JPEG quality the skill is asked for; 1 .. 100
    camera_quality: 85
    # joint feedback the skill is asked to send (0: none) [Hz]; 0 .. 1000
    feedback_rate_hz: 50.0
    # clock-sync ping period once the window is full (protocol 1.1) [s]; > 0
    clock_sync_period_s: 1.0
    # clock-sync samples the least-delay estimate is taken from; 1 .. 1000
    clock_sync_window: 16
    # time between repeated warnings of one kind [s]; > 0
    warn_period_s: 2.0
    # where the start-up move goes: 18 joint angles in canonical order ([0.0]: the model's
    # standing posture) [rad]
    ready_joint_positions: [0.0]
