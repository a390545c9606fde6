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
    max_stroke_offset_m: 0.055
    # Largest step_turn (rad of body yaw per gait cycle, 3 deg): the gait manager holds the
    # heading square to the hole rows with it. The fake robot turns by about 0.14 of the
    # request (straight stance lines scrub: the feet cannot follow the arc).
    max_turn_per_step_rad: 0.05235987755982988
    # Each tripod's step from the ready posture into the gait and back (s).
    start_time_s: 0.3
    # Photograph posture (paper 4.3): the pose of base_link in base_footprint of the pose the robot
    # stands in (ready or paused at the handover), so the camera pose is the same for every
    # photograph and one calibration serves them all. Nose-down pitch (rad, 8 deg), body shifts
    # (m), time of each transition (s). A pause can pitch only while every leg still reaches its
    # foot. At an 11 cm step, 12 deg (dx -0.0175) allowed offsets lf <= +20.6 mm, rf >= -18.5,
    # lr <= +17.2, rr >= -12.9 (the CPG walks +27.9, -54.1, +54.1, -27.9): too little at 8 and
    # 11 cm (steps that could not photograph next, safe stops). 8 deg (dx -0.01) allows lf <=
    # +24.5, rf >= -40.8, lr <= +31.4, rr >= -15.9 (lm, rm any); the narrowest window is 59 mm
    # wide (45 at 12 deg), 49 mm at 13 cm (35), and every zero-offset pause at 8-14 cm can pitch.
    # The camera then looks 13 deg down (the mount's 5 deg in hexa.yaml) and sees whole rows
    # from 0.31 m (0.27 m at 12 deg). Where a pause still cannot pitch, the CPG steps to ready
    # first (photograph_fallbacks, cpg/status). Each transition takes 0.18 s: a joint moves at
    # most 0.48 rad (0.75 rad at 12 deg in 0.25 s), below the servos' 6 rad/s at its peak, and
    # the hole centres of the settled frames spread as much as with 0.25 s (0.44 mm at 11 cm).
    photograph_pitch_rad: 0.13962634015954636
    photograph_dz_m: 0.005
    photograph_dx_m: -0.01
    photograph_time_s: 0.18
    # walk in the photograph posture starts the step at once and brings the body back to level
    # over its first photograph_time_s (the feet take the same paths in the world as from the
    # pause, so the planner's touchdowns hold); false, or where the blend would leave the joint
    # limits (cpg/status blend_fallbacks), the body returns to the pause first.
    walk_from_photograph: true
    # Body shift left, roll and yaw of the photograph posture (m, rad). At 12 deg pitch, roll +5
    # deg, yaw -3 deg and 20 mm left widened the narrowest per-leg offset window that still
    # pitches from 34 to 41 mm at 11-13 cm, but moved the windows so that at 10 cm lr found no
    # ground: not used.
    photograph_dy_m: 0.0
    photograph_roll_rad: 0.0
    photograph_yaw_rad: 0.0
    # HEXA model YAML; empty: config/hexa.yaml.
    hexa_model_file: ""
    # Period of cpg/status (s) and of repeated warnings of one kind (s).
    status_period_s: 1.0
    warn_period_s: 5.0
    # SCHED_FIFO priority (1-99) of the 100 Hz tick thread under system time; 0: normal
    # scheduling. Needs root, CAP_SYS_NICE or an rtprio limit, else it runs normally (warning).
    tick_thread_priority: 10
    # Under system time the tick thread wakes this long before each deadline and spins to it
    # holding the GIL, so a CPU-bound thread of the same process (perception) cannot delay the
    # publish (up to this much CPU per tick; 0: sleep to the deadline).
    tick_spin_s: 0.001
