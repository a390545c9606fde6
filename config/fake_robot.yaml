# Parameters of hexfft_bringup's fake_robot node (ros__parameters form).
# Run: python -m hexfft_bringup.sim.fake_robot_node --ros-args --params-file config/fake_robot.yaml
# The hole world, the start pose and the noise are in config/world.yaml.
fake_robot:
  ros__parameters:
    # Configuration files; '' = config/world.yaml, config/hexa.yaml, config/camera.yaml.
    world_file: ""
    hexa_model_file: ""
    camera_file: ""
    # World overrides (m); 0 keeps the world file. A period override makes the field uniform.
    override_hole_period_m: 0.0
    override_hole_width_m: 0.0
    # > 0: the field becomes one uniform segment of this many holes (longer walks).
    override_hole_count: 0
    # false switches off every noise and calibration error of the world file.
    noise: true
    # Random seed; -1 takes the world file's.
    seed: -1
    # Simulation: fixed physics step, and simulated time advanced per timer tick (s).
    physics_dt_s: 0.002
    update_period_s: 0.01
    # Following the node clock, never advance more than this per tick (s).
    max_catch_up_s: 0.1
    # Own simulated time: publish /clock and run real_time_factor times faster than real time.
    # Every other node then needs use_sim_time: true (this one must keep it false).
    publish_clock: false
    real_time_factor: 1.0
    # Robot model: foot radius for footfall judging (m), servo lag (s) and slew limit (rad/s).
    foot_radius_m: 0.01
    servo_time_constant_s: 0.02
    servo_slew_rate_rad_s: 6.0
    # Contact hysteresis (m): on the ground within touch_tolerance_m; a stance foot lifts off,
    # and a new footfall is armed, once it is pulled release_height_m above its anchor.
    touch_tolerance_m: 0.0001
    release_height_m: 0.0005
    # A stance foot the legs strain more than this far (m) from where it stands slides
    # (non-rigid stance commands); rigid stance motion never slides.
    slide_threshold_m: 0.001
    # Period of the body-path log kept for summaries and plots (s).
    path_log_period_s: 0.02
    # Camera: rendered at camera_rate_hz of simulated time, only while someone subscribes to
    # camera/image_raw or camera/camera_info unless camera_always is true.
    camera_enabled: true
    camera_rate_hz: 15.0
    camera_always: false
    camera_encoding: "bgr8"
    # Seconds between repeated warnings of the same kind.
    warn_period_s: 2.0
    # Joint angles (rad, 18, canonical order) to start in; [0.0] = the core's standing posture.
    # hexfft_bringup.run passes the CPG's ready posture so the first command drags no foot.
    initial_joint_positions: [0.0]
