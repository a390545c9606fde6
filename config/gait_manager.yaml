# Parameters of hexfft_bringup.gait.gait_manager_node (gait_manager, ros__parameters form).
# Run: python -m hexfft_bringup.gait.gait_manager_node --ros-args --params-file config/gait_manager.yaml
# Robot time in seconds, lengths in metres.
# Generated from the schema: python -m hexfft_interfaces.parameters --write
# (reference: docs/parameters.md).
gait_manager:
  ros__parameters:
    # gait cycles between photographs (the paper: 1); >= 1
    steps_per_photograph: 1
    # steps before done (0: no limit); >= 0
    total_steps: 0
    # frames stamped less than this (plus 3 time constants of the twin servo model) after the
    # photograph posture is reached are ignored [s]; > 0
    settle_time_s: 0.07
    # frames count only once every measured joint is this close to its command (0: the settle
    # time alone) [rad]; >= 0
    posture_tolerance_rad: 0.01
    # longest wait for the estimates of one photograph [s]; > 0
    estimate_timeout_s: 1.5
    # estimates whose median is taken; >= 1
    min_estimates: 2
    # estimates that suffice when each lies within known_period_tolerance_m of the accepted
    # period (at most min_estimates); >= 1
    known_period_estimates: 1
    # see known_period_estimates [m]; > 0
    known_period_tolerance_m: 0.001
    # least confidence of an estimate; 0 .. 1
    min_confidence: 0.5
    # largest spread of the estimates of one photograph [m]; > 0
    max_estimate_spread_m: 0.003
    # a period this far from the accepted one is a sudden change, confirmed by a new batch [m];
    # > 0
    change_threshold_m: 0.004
    # shortest walkable hole period (0: the CPG twin's shortest step) [m]; >= 0
    feasible_period_min_m: 0.0
    # longest walkable hole period (0: the CPG twin's longest step) [m]; >= 0
    feasible_period_max_m: 0.0
    # camera silence after which the robot stops [s]; > 0
    camera_timeout_s: 0.5
    # robot silence after which the robot stops [s]; > 0
    robot_timeout_s: 0.5
    # longest wait for a posture change [s]; > 0
    transition_timeout_s: 5.0
    # longest wait for the CPG to report the planned stroke in effect (cpg/status) [s]; > 0
    stroke_timeout_s: 1.0
    # rate of the state-machine update [Hz]; > 0; live
    update_rate_hz: 50.0
    # plan step lengths and offsets from the holes (false: the period alone)
    phase_correction: true
    # foot radius the planner keeps off hole edges [m]; > 0
    foot_radius_m: 0.01
    # least solid ground a planned foot keeps beyond its radius, else the robot stops [m]; >= 0
    min_margin_m: 0.004
    # largest step-length change per step [m]; >= 0
    max_step_correction_m: 0.03
    # most steps in a row planned from the carried hole map without a photograph; >= 0
    max_blind_steps: 4
    # largest change of one leg's stroke offset per step (0: the CPG's largest stroke offset,
    # half the range) [m]; >= 0
    max_offset_change_m: 0.0
    # growth per step, on each side, of a hole carried in the map [m]; >= 0
    carry_uncertainty_m: 0.0005
    # ground every foot keeps for offsets that can photograph to be preferred [m]; >= 0
    preferred_margin_m: 0.006
    # grid of the step-length search [m]; > 0
    step_resolution_m: 0.0025
    # clearance every foot phase keeps at the goal phase [m]; >= 0
    phase_margin_m: 0.01
    # drift the goal phase must tolerate [m]; >= 0
    drift_m: 0.003
    # steps the search looks ahead; >= 1
    horizon_steps: 4
    # ground given up per metre of step change [m/m]; >= 0
    step_change_cost: 0.1
    # best search candidates checked exactly with the CPG twin; >= 1
    max_step_trials: 16
    # ground a leg's offset change aims for [m]; >= 0
    ample_margin_m: 0.016
    # largest stroke offset the search plans with [m]; >= 0
    search_offset_m: 0.045
    # photographs whose median map drift per step is added to the step (0: off); >= 0
    drift_window: 5
    # share of the measured odometry error (photographed against carried holes, per step) every
    # hole grows by per step since the photograph (0: off); >= 0
    error_margin_gain: 1.0
    # photographs the odometry error estimate is the largest of; >= 1
    error_window: 8
    # most odometry error a blind step may carry; beyond it every pause photographs [m]; >= 0
    blind_error_limit_m: 0.006
    # turn to keep the heading square to the hole rows
    heading_hold: true
    # turn the offset limits keep room for [rad]; >= 0
    turn_reserve_rad: 0.026
    # turn per step per rad of measured heading; >= 0
    heading_gain: 1.0
    # a blind step turns for the last measured heading (false: straight)
    turn_when_blind: true
    # share of a step's turn walked only in the next step; 0 .. 1
    turn_carry: 0.5
    # plan the next step from the predicted photograph while the robot takes the posture
    plan_ahead: true
    # shifts of the predicted photograph planned as alternatives ([0.0]: none) [m]; -0.02 ..
    # 0.02
    plan_ahead_shifts_m: [0.00125, -0.00125, 0.0025, -0.0025]
    # turn per step per rad of summed headings; >= 0
    heading_integral_gain: 0.1
    # plan in a child process, off the interpreter lock of this process's nodes
    planning_process: true
    # longest plan before the robot stops [s]; > 0
    planning_timeout_s: 120.0
    # > 0: the paper's open-loop baseline with this fixed step, no photographs [m]; >= 0
    open_loop_step_m: 0.0
    # CPG parameters of the touchdown prediction, as the CPG node's ('': config/cpg.yaml)
    cpg_params_file: ""
    # HEXA model of the prediction ('': config/hexa.yaml)
    hexa_model_file: ""
    # the robot's servo lag the touchdown prediction models, configured as the servo's rating
    # (0: the joints are the commands) [s]; >= 0
    twin_servo_time_constant_s: 0.04
    # the robot's servo slew limit the touchdown prediction models, configured (0: none)
    # [rad/s]; >= 0
    twin_servo_slew_rate_rad_s: 6.0
    # precomputed offset limits, used while their key matches ('': config/offset_limits.yaml)
    offset_limits_file: ""
