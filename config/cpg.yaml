# Parameters of hexfft_cpg's cpg_node (ros__parameters form).
# Run: python -m hexfft_cpg.cpg_node --ros-args --params-file config/cpg.yaml
# (or: cpg_node --ros-args --params-file config/cpg.yaml). SI units: m, rad, s.
cpg_node:
  ros__parameters:
    # Timer and integration rate (Hz); every tick integrates exactly 1 / rate_hz.
    rate_hz: 100.0
    # Gait coupling: tripod (paper Eq. 14), wave or ripple.
    gait: "tripod"
    # Gait angular frequency (rad/s): 2 pi = one gait cycle (one step) per second.
    omega: 6.283185307179586
    # Limit-cycle half-height b (rad, Eq. 15: 1/sqrt(2)); a comes from step_length_m.
    b: 0.7071067811865476
    # Eq. 11 superellipse exponent, Eq. 12 convergence rate and coupling lambda (Eq. 13).
    d: 2.0
    gamma: 1.0
    coupling_strength: 0.3
    # Scale omega per leg so end and middle legs share one period.
    equalise_periods: true
    # Common limit-cycle half-width of the six oscillators (rad); each leg's own a (from the
    # step length) scales its coxa output, so the tripods stay exactly in phase.
    network_a: 0.25
    # Femur lift (rad) per rad of y - c_y during swing.
    lift_gain: 1.0
    # Initial step length (m): body advance per gait cycle. Feasible on the default
    # geometry: 0.060-0.190 m (the node logs the range at start and clamps requests into it).
    step_length_m: 0.10
    min_step_length_m: 0.06
    min_leg_clearance_m: 0.02
    # Largest stroke offset of a leg along its stance line (m, topic stroke_offsets).
    max_stroke_offset_m: 0.035
    # Each tripod's step from the ready posture into the gait and back (s).
    start_time_s: 0.3
    # Photograph posture (paper 4.3): nose-down pitch (rad, 25 deg), body shifts (m), time of
    # each transition (s). From the paused handover pose the legs allow only about 9 deg with
    # stroke offsets, so at 25 deg the CPG steps back to the ready posture first; at 8 deg the
    # bird's-eye period comes out about 1 % long (blur grows with distance at shallow angles).
    photograph_pitch_rad: 0.4363323129985824
    photograph_dz_m: 0.0
    photograph_dx_m: -0.015
    photograph_time_s: 0.25
    # HEXA model YAML; empty: config/hexa.yaml.
    hexa_model_file: ""
    # Period of cpg/status (s) and of repeated warnings of one kind (s).
    status_period_s: 1.0
    warn_period_s: 5.0
