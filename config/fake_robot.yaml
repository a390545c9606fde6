# Parameters of hexfft_bringup.sim.fake_robot_node (fake_robot, ros__parameters form).
# Run: python -m hexfft_bringup.sim.fake_robot_node --ros-args --params-file config/fake_robot.yaml
# The hole world, the start pose and the noise are in config/world.yaml.
# Generated from the schema: python -m hexfft_interfaces.parameters --write
# (reference: docs/parameters.md).
fake_robot:
  ros__parameters:
    # world YAML ('': config/world.yaml)
    world_file: ""
    # HEXA model YAML ('': config/hexa.yaml)
    hexa_model_file: ""
    # camera YAML ('': config/camera.yaml)
    camera_file: ""
    # hole period of one uniform field (0: the world file) [m]; >= 0
    override_hole_period_m: 0.0
    # hole width (0: the world file) [m]; >= 0
    override_hole_width_m: 0.0
    # holes of one uniform field (0: the world file); >= 0
    override_hole_count: 0
    # false switches off every noise and calibration error of the world file
    noise: true
    # random seed (-1: the world file's); >= -1
    seed: -1
    # fixed physics step [s]; > 0
    physics_dt_s: 0.002
    # simulated time advanced per timer tick (at least physics_dt_s) [s]; > 0
    update_period_s: 0.01
    # most simulated time advanced per tick when following the node clock [s]; > 0
    max_catch_up_s: 0.1
    # own simulated time and publish /clock (the other nodes then need use_sim_time true)
    publish_clock: false
    # simulated seconds per wall second with publish_clock; > 0
    real_time_factor: 1.0
    # foot radius for footfall judging [m]; > 0
    foot_radius_m: 0.01
    # servo lag (config/plant_ideal.yaml: 0.02) [s]; > 0
    servo_time_constant_s: 0.04
    # servo slew limit [rad/s]; > 0
    servo_slew_rate_rad_s: 6.0
    # a foot this close to the ground touches it [m]; > 0
    touch_tolerance_m: 0.0001
    # a stance foot lifts off (and a new footfall is armed) this far above its anchor [m]; > 0
    release_height_m: 0.0005
    # a stance foot strained farther than this from where it stands slides [m]; > 0
    slide_threshold_m: 0.001
    # period of the body-path log kept for summaries and plots [s]; > 0
    path_log_period_s: 0.02
    # render and publish camera frames; live
    camera_enabled: true
    # camera frame rate in simulated time [Hz]; > 0
    camera_rate_hz: 15.0
    # render frames with no subscriber too
    camera_always: false
    # encoding of camera/image_raw; bgr8, rgb8
    camera_encoding: "bgr8"
    # time between repeated warnings of one kind [s]; > 0
    warn_period_s: 2.0
    # 18 joint angles in canonical order to start in ([0.0]: the core's standing posture) [rad]
    initial_joint_positions: [0.0]
