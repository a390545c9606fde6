# Parameters of hexfft_cpg.cpg_node (cpg_node, ros__parameters form).
# Run: python -m hexfft_cpg.cpg_node --ros-args --params-file config/cpg.yaml
# SI units: m, rad, s.
# Generated from the schema: python -m hexfft_interfaces.parameters --write
# (reference: docs/parameters.md).
cpg_node:
  ros__parameters:
    # timer and integration rate; each tick integrates 1 / rate_hz [Hz]; > 0, <= 1000
    rate_hz: 100.0
    # leg coupling pattern (paper Eq. 14); tripod, wave, ripple
    gait: "tripod"
    # gait angular frequency; 2 pi is one gait cycle per second [rad/s]; > 0
    omega: 6.283185307179586
    # limit-cycle half-height (Eq. 15) [rad]; > 0
    b: 0.7071067811865476
    # superellipse exponent of the limit cycle (Eq. 11); > 0
    d: 2.0
    # convergence rate to the limit cycle (Eq. 12); > 0
    gamma: 1.0
    # oscillator coupling lambda (Eq. 13); >= 0
    coupling_strength: 0.3
    # scale omega per leg so end and middle legs share one period
    equalise_periods: true
    # common limit-cycle half-width of the six oscillators [rad]; > 0
    network_a: 0.25
    # femur lift per rad of y - c_y in swing [rad/rad]; > 0
    lift_gain: 1.0
    # initial step length: body advance per gait cycle (requests are clamped into the feasible
    # range) [m]; > 0
    step_length_m: 0.1
    # floor of the feasible step-length range [m]; > 0
    min_step_length_m: 0.06
    # smallest distance between neighbouring legs [m]; > 0
    min_leg_clearance_m: 0.02
    # largest stroke offset of a leg along its stance line (topic stroke_offsets) [m]; >= 0
    max_stroke_offset_m: 0.055
    # largest step_turn accepted: body yaw per gait cycle [rad]; >= 0
    max_turn_per_step_rad: 0.05235987755982988
    # each tripod's step into and out of the ready posture [s]; > 0
    start_time_s: 0.3
    # nose-down body pitch of the photograph posture [rad]
    photograph_pitch_rad: 0.13962634015954636
    # body height change in the photograph posture [m]
    photograph_dz_m: 0.005
    # body forward shift in the photograph posture [m]
    photograph_dx_m: -0.01
    # duration of each photograph transition [s]; > 0
    photograph_time_s: 0.18
    # walk starts the step in the photograph posture and levels the body during it (false: back
    # to the pause first)
    walk_from_photograph: true
    # body leftward shift in the photograph posture [m]
    photograph_dy_m: 0.0
    # body roll in the photograph posture [rad]
    photograph_roll_rad: 0.0
    # body yaw in the photograph posture [rad]
    photograph_yaw_rad: 0.0
    # the unidirectional approach to the photograph posture starts this much higher (feet
    # fixed), so every femur and tibia reaches its target from one side (backlash, deadband)
    # [m]; -0.02 .. 0.02
    photograph_approach_dz_m: 0.002
    # and turned this much beyond the posture, so every coxa does too [rad]; -0.2 .. 0.2
    photograph_approach_yaw_rad: -0.02
    # duration of the approach's last move back to the photograph posture (0: no approach,
    # straight to it) [s]; 0 .. 2
    photograph_approach_time_s: 0.12
    # least travel of every joint in the approach's last move: the servos' backlash plus
    # deadband, with a margin (a posture that moves a joint less is refused) [rad]; 0 .. 0.2
    photograph_approach_min_travel_rad: 0.015
    # HEXA model YAML ('': config/hexa.yaml)
    hexa_model_file: ""
    # period of cpg/status [s]; > 0; live
    status_period_s: 1.0
    # time between repeated warnings of one kind [s]; > 0
    warn_period_s: 5.0
    # SCHED_FIFO priority of the tick thread under system time (0: normal scheduling; needs
    # CAP_SYS_NICE or an rtprio limit); 0 .. 99
    tick_thread_priority: 10
    # the tick thread wakes this long before each deadline and spins to it (0: sleeps to the
    # deadline) [s]; >= 0
    tick_spin_s: 0.001
    # use_sim_time: longest /clock jump whose deadlines are all ticked, one by one (a longer
    # jump ticks once and skips the rest) [s]; > 0
    max_catch_up_s: 1.0
    # system time: missed tick deadlines up to this old are ticked one by one at once, each
    # command stamped with its own deadline, so a stall loses no command (0: skipped, as by an
    # rcl timer; see docs/cpg.md before turning it on for a real robot) [s]; 0 .. 1
    tick_catch_up_s: 0.0
