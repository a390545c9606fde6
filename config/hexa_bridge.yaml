# Parameters of hexfft_bringup's hexa_bridge node (ros__parameters form). Protocol:
# docs/hexa-protocol.md; robot swap: docs/hexa_bridge.md.
# Run: HEXFFT_HEXA_TOKEN=... python -m hexfft_bringup.hexa.bridge_node \
#        --ros-args --params-file config/hexa_bridge.yaml -p url:=ws://<hexa-ip>:7590/hexfft
hexa_bridge:
  ros__parameters:
    # Where the robot-side skill listens. The bridge connects here and nowhere else (no proxy,
    # no redirects). Use wss:// on a shared network: ws:// sends the token in clear.
    url: "ws://127.0.0.1:7590/hexfft"
    # The shared token: from this environment variable, or from token_file when set
    # (first line; chmod 600). It is never logged.
    token_env: "HEXFFT_HEXA_TOKEN"
    token_file: ""
    # '' = config/hexa.yaml (offsets, signs) and config/camera.yaml (intrinsics of the frames
    # the robot sends; frames of another size are dropped).
    hexa_model_file: ""
    camera_file: ""
    # Safety. No joint command for watchdog_timeout_s -> hold. The skill holds by itself when
    # the bridge sends nothing for robot_hold_timeout_s (heartbeats keep it fed while idle).
    watchdog_timeout_s: 0.1
    robot_hold_timeout_s: 0.25
    heartbeat_period_s: 0.05
    # Slew limit per joint (coxa, femur, tibia), deg/s; speed of the start-up move to the ready
    # posture, and of the start of every engage after a hold (ramping up over engage_ramp_s
    # until within engage_tolerance_deg of the command).
    max_speed_deg_s: [360.0, 360.0, 360.0]
    ready_speed_deg_s: 30.0
    engage_ramp_s: 1.0
    engage_tolerance_deg: 1.0
    # Stay this far inside HEXA's ranges (35..145, 10..170, 10..160 deg).
    range_margin_deg: 0.5
    # Timing: expected command rate (first estimate of the move duration), most frames/s sent,
    # bounds of a frame's move duration, and the bridge's own tick.
    command_rate_hz: 100.0
    max_send_rate_hz: 150.0
    min_move_ms: 5
    max_move_ms: 100
    tick_rate_hz: 50.0
    # Link: connect limit, robot silence that counts as a lost link, reconnect backoff.
    connect_timeout_s: 2.0
    link_timeout_s: 1.0
    reconnect_initial_s: 0.2
    reconnect_max_s: 5.0
    reconnect_factor: 2.0
    # Larger frames from the robot are dropped and counted.
    max_text_bytes: 65536
    max_jpeg_bytes: 2097152
    # What the skill is asked to send: camera frames (JPEG quality) and joint feedback.
    camera_rate_hz: 10.0
    camera_quality: 85
    feedback_rate_hz: 50.0
    # Clock sync (protocol revision 1.1, with a skill that lists time_sync): camera frames are
    # stamped with their capture time. Pings every 0.1 s until clock_sync_window samples are in,
    # then every clock_sync_period_s; the least-delay sample of the window is used.
    clock_sync_period_s: 1.0
    clock_sync_window: 16
    # Seconds between repeated warnings of the same kind.
    warn_period_s: 2.0
