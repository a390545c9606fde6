# Parameters of hexfft_bringup.sim.mujoco_node (mujoco_robot, ros__parameters form).
# Run: python -m hexfft_bringup.sim.mujoco_node --ros-args --params-file config/mujoco_robot.yaml, or python -m hexfft_bringup.run --robot mujoco.
# The hole world (real gaps with walls and a floor), the start pose and the noise are in config/world.yaml; masses, torques and servo stiffness are estimates.
# Generated from the schema: python -m hexfft_interfaces.parameters --write
# (reference: docs/parameters.md).
mujoco_robot:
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
    # report the true joint angles (true) or echo the commands (false, as a HEXA skill without
    # read-back)
    joint_readback: false
    # time to come to rest on the ground before time 0 [s]; >= 0
    settle_s: 0.5
    # rise above the last contact that arms the next touchdown [m]; > 0
    release_height_m: 0.003
    # first-order lag of the servo motor side [s]; > 0
    servo_time_constant_s: 0.03
    # largest servo speed [rad/s]; > 0
    servo_slew_rate_rad_s: 6.0
    # full width of the servo deadband [rad]; >= 0
    servo_deadband_rad: 0.005235987755982988
    # full width of the gear play [rad]; >= 0
    servo_backlash_rad: 0.005235987755982988
    # stiffness holding the output to the motor (an estimate) [N m/rad]; > 0
    servo_stiffness_nm_rad: 40.0
    # servo stall torque (an estimate) [N m]; > 0
    servo_max_torque_nm: 2.0
    # joint damping, the motor back-EMF [N m s/rad]; >= 0
    joint_damping_nm_s: 0.3
    # reflected rotor inertia per joint [kg m^2]; >= 0
    joint_armature_kg_m2: 0.001
    # dry friction of each gear train [N m]; >= 0
    joint_friction_nm: 0.01
    # foot sphere radius, also the footprint of footfall judging [m]; > 0
    foot_radius_m: 0.01
    # foot-ground sliding friction coefficient; > 0
    ground_friction: 0.8
    # MuJoCo contact solref time constant [s]; > 0
    contact_time_constant_s: 0.005
    # body mass (an estimate) [kg]; > 0
    body_mass_kg: 0.9
    # coxa link mass per leg (an estimate) [kg]; > 0
    coxa_mass_kg: 0.035
    # femur link mass per leg (an estimate) [kg]; > 0
    femur_mass_kg: 0.045
    # tibia link mass per leg (an estimate) [kg]; > 0
    tibia_mass_kg: 0.025
