# gait_manager_node parameters (hexfft_bringup.gait.gait_manager_node; robot time in seconds, metres).
gait_manager:
  ros__parameters:
    # Gait cycles between photographs (the paper: 1) and steps before done (0: no limit).
    steps_per_photograph: 1
    total_steps: 0
    # Frames stamped less than this after the photograph posture is reached are ignored (the
    # servos are still catching up: 0.05 s gave 0.4 mm of period error, 0.1 s none; with 0.07
    # s the hole centres of the frames used were as close to the truth as with 0.1 s: spread
    # 0.52 mm, largest 1.10 mm, planning loop --perception camera at 11 cm, 20 steps).
    settle_time_s: 0.07
    # ... and only from the first joint measurement in which every joint is within this of its
    # command (rad): the CPG reports the posture it commands, and a lagging robot or link can
    # still be on its way (0: the settle time alone, for a robot without joint feedback).
    posture_tolerance_rad: 0.01
    # Estimates: how long to wait, how many (the median; 2 agreeing frames, not 3, save a
    # frame, 67 ms at 15 Hz, of every pause), how good, how close to each other.
    estimate_timeout_s: 1.5
    min_estimates: 2
    # Once a period is accepted, this many estimates suffice when each lies within
    # known_period_tolerance_m (m) of it (the accepted median is the other vote; one frame less
    # per pause); a farther one is collected to min_estimates, and a sudden change confirmed.
    known_period_estimates: 1
    known_period_tolerance_m: 0.001
    min_confidence: 0.5
    max_estimate_spread_m: 0.003
    # A period this far from the last accepted one is a sudden change, confirmed by a new batch.
    change_threshold_m: 0.004
    # Periods the robot can walk; outside, it stops before the holes. 0: the step lengths the
    # CPG's kinematics allow (0.060-0.190 m on the default geometry; the paper walked 9-13 cm).
    feasible_period_min_m: 0.0
    feasible_period_max_m: 0.0
    # Silence after which the camera or the robot counts as lost (the robot is stopped).
    camera_timeout_s: 0.5
    robot_timeout_s: 0.5
    transition_timeout_s: 5.0
    # walk goes out once the CPG reports (cpg/status) the planned step, offsets and turn in
    # effect; no report within this long stops the robot.
    stroke_timeout_s: 1.0
    update_rate_hz: 50.0
    # Footfall planning (hexfft_bringup.gait.footfall_planner).
    phase_correction: true
    foot_radius_m: 0.01
    # Least solid ground (m) a planned foot keeps beyond its radius, else the robot stops. 5 mm
    # stopped 2 of 9 planning-loop walks at 10.5-12 cm (camera perception, seeds 2-4) on plans
    # of 4.8-4.99 mm; with 4 mm all 9 walked 50 steps, least margin at touchdown 3.3 mm.
    min_margin_m: 0.004
    max_step_correction_m: 0.02
    # Offsets that leave a pause able to take the photograph posture are preferred while every
    # foot keeps preferred_margin_m of ground; otherwise the next step is planned blind (from
    # the carried hole map, no photograph), at most max_blind_steps in a row.
    max_blind_steps: 4
    # Largest change of one leg's stroke offset per step (m; 0: any). A long swing lands less
    # exactly (6-9 mm short for 20 mm changes were suspected), but a 25 mm limit left lr no
    # way into the window that can photograph at 10 cm: the robot stopped after 2 steps.
    max_offset_change_m: 0.0
    # A hole carried in the map (the camera does not see under the robot) grows by this much
    # on each side per step since it was seen: the body advance is predicted, foot slip is not.
    carry_uncertainty_m: 0.0005
    preferred_margin_m: 0.006
    # Step length: a search over the phase of the footfall pattern against the holes
    # (hexfft_bringup.gait.footfall_planner). Step changes on this grid (at most
    # max_step_correction_m; the first step, before the holes, up to half a period) are scored
    # by the least ground on the best way, horizon_steps ahead, to a phase where the period
    # keeps every foot phase_margin_m clear under a drift of drift_m, within offsets that can
    # photograph; step_change_cost (m of ground per m of change) favours the period; the
    # max_step_trials best are checked exactly with the CPG twin. A leg's offset takes the
    # smallest change that gives it ample_margin_m of ground (or as much as it can get).
    step_resolution_m: 0.0025
    phase_margin_m: 0.010
    drift_m: 0.003
    horizon_steps: 4
    step_change_cost: 0.1
    max_step_trials: 16
    ample_margin_m: 0.016
    # The search plans phases with offsets within +-search_offset_m (the CPG allows 55 mm):
    # phases that need lf -50 mm and lm +39 mm broke the lf/lm clearance (planning loop,
    # 10.5 cm: 2 of 3 seeds stopped after 2 steps; with 45 mm all 3 walked 30 steps, and 12 cm
    # too; 35 mm stopped 12 cm after 1 step).
    search_offset_m: 0.045
    # Foot slip shortens every step a little; the median map drift per step at the last
    # drift_window photographs is added to the step (0: off).
    drift_window: 5
    # Heading hold: turn per step (rad) = -(gain * heading + integral_gain * sum of headings),
    # the heading measured from the hole rows in each photograph, within the CPG's
    # max_turn_per_step_rad.
    heading_hold: true
    # Offset limits keep room for this much turn at least (rad, 1.5 deg; 3 deg at most).
    turn_reserve_rad: 0.026
    # The heading is measured at each photograph; the planner counts the turns it asked for
    # since (the CPG walks 97-98 % of a turn, half of it in the next step: python -m
    # hexfft_bringup.tools.turn_response), so a gain of 1 asks for what is left once, and 2 would
    # turn it as far past square as it was off.
    heading_gain: 1.0
    # A blind step (no photograph, so no new heading) turns for the heading the last
    # photograph measured, less the turns asked for since; false walks it straight.
    turn_when_blind: true
    # Share of a step's turn the robot walks only in the next step (the tripod standing at the
    # pause strides its old stroke first; measured 0.48 and 0.48 of a 1 degree turn): the hold
    # counts it as pending, so a turn is not asked for twice (0-1).
    turn_carry: 0.5
    # While the robot takes the photograph posture, plan the step from the photograph the
    # carried map predicts and send its stroke; once the estimate is in, that plan is checked
    # against the real photograph and kept while every foot keeps preferred_margin_m (else
    # the step is searched as before). This takes planning out of the pause.
    plan_ahead: true
    # The photograph's map scatters about the carried one by a step's foot slip (SD 1.3-1.4
    # mm), and at 11 cm, where plans keep only 6-7 mm, the plan made ahead then fails about
    # a third of the time. Between requests the planning process plans alternatives for the
    # predicted photograph shifted by each of these (m, in this order, until the next request
    # comes); when the plan made ahead fails, the photograph's plan takes the alternative that
    # holds with the most ground before it searches. Made only when the plan made ahead keeps
    # less than preferred_margin_m + twice the largest shift. Planning loop, 11 cm, seeds 1-6,
    # 50 steps: searched in the pause 86 of 263 photographs without, 41 of 255 with +-2.5 mm,
    # 24 of 259 with these four. [0.0]: none (and none without planning_process).
    plan_ahead_shifts_m: [0.00125, -0.00125, 0.0025, -0.0025]
    heading_integral_gain: 0.1
    # Plan in a child process (planning_process.py): a search of seconds then does not hold
    # the interpreter lock the CPG, the bridge and the executors need (in-process, the HEXA
    # held on its watchdog during first plans). A plan longer than planning_timeout_s (s), or
    # a child that died, stops the robot.
    planning_process: true
    planning_timeout_s: 120.0
    # > 0: the paper's open-loop baseline with this fixed step, no photographs.
    open_loop_step_m: 0.0
    # CPG parameters and HEXA model the touchdown prediction uses (empty: config/cpg.yaml and
    # config/hexa.yaml); they must match the CPG node's.
    cpg_params_file: ""
    hexa_model_file: ""
    # Precomputed offset limits for that CPG (python -m hexfft_bringup.gait.step_planning writes
    # them; used only while their key matches; empty: config/offset_limits.yaml).
    offset_limits_file: ""
