# Parameters of hexfft_bringup's mujoco_robot node (ros__parameters form): HEXA in MuJoCo.
# Run: python -m hexfft_bringup.sim.mujoco_node --ros-args --params-file config/mujoco_robot.yaml
# or: python -m hexfft_bringup.run --robot mujoco
# The hole world (real gaps with walls and a floor), the start pose and the noise are in
# config/world.yaml; the kinematics in config/hexa.yaml. Masses, torques and the servo's
# stiffness are ESTIMATES (HEXA's are not published), see hexfft_bringup/sim/mjcf.py.
mujoco_robot:
  ros__parameters:
    # Configuration files; '' = config/world.yaml, config/hexa.yaml, config/camera.yaml.
    world_file: ""
    hexa_model_file: ""
    camera_file: ""
    # World overrides (m); 0 keeps the world file. A period override makes the field uniform.
    override_hole_period_m: 0.0
    override_hole_width_m: 0.0
    override_hole_count: 0
    noise: true
    seed: -1
    # MuJoCo time step, and simulated time advanced per timer tick (s).
    physics_dt_s: 0.002
    update_period_s: 0.01
    max_catch_up_s: 0.1
    # Own simulated time (hexfft_bringup.run sets it): publish /clock at real_time_factor.
    publish_clock: false
    real_time_factor: 1.0
    path_log_period_s: 0.02
    # Joint read-back: true reports the true angles (with the world's measurement noise);
    # false echoes the commands, as a HEXA skill can only do (the MIND SDK has no getter).
    joint_readback: true
    # Standing time before time 0 (s), and the rise that arms the next touchdown (m).
    settle_s: 0.5
    release_height_m: 0.003
    # Servo: the motor follows the command with a first-order lag, a slew limit and a
    # deadband; gear play (backlash) and a stiffness hold the output; torque is limited to the
    # stall torque; the joint has back-EMF damping, rotor inertia and dry friction.
    servo_time_constant_s: 0.03
    servo_slew_rate_rad_s: 6.0
    servo_deadband_rad: 0.005235987755982988   # 0.3 deg
    servo_backlash_rad: 0.005235987755982988   # 0.3 deg
    servo_stiffness_nm_rad: 40.0
    servo_max_torque_nm: 2.0
    joint_damping_nm_s: 0.3
    joint_armature_kg_m2: 0.001
    joint_friction_nm: 0.01
    # Feet and ground.
    foot_radius_m: 0.01
    ground_friction: 0.8
    contact_time_constant_s: 0.005
    # Masses (kg): 0.90 + 6 x (0.035 + 0.045 + 0.025 + 0.001 foot) = 1.536 kg.
    body_mass_kg: 0.90
    coxa_mass_kg: 0.035
    femur_mass_kg: 0.045
    tibia_mass_kg: 0.025
    # Camera (the project's renderer, posed from the MuJoCo body pose).
    camera_enabled: true
    camera_rate_hz: 15.0
    camera_always: false
    camera_encoding: "bgr8"
    warn_period_s: 2.0
    # Joint angles (rad, 18, canonical order) to start in; [0.0] = the standing posture.
    initial_joint_positions: [0.0]
