"""gait_manager's parameters (pure: no rclpy); shipped as ``config/gait_manager.yaml``.

See :mod:`hexfft_interfaces.parameters`. ``update_rate_hz`` changes live; the others apply at
start. Robot time in seconds, lengths in metres. The footfall planner's parameters are those of
:class:`hexfft_bringup.gait.footfall_planner.PlannerConfig`, the sequencing ones those of
:class:`hexfft_bringup.gait.gait_manager.ManagerConfig`.
"""

from hexfft_interfaces.parameters import NodeSchema, ParameterSpec

_POSITIVE = {'range': (0.0, None), 'min_exclusive': True}
_ZERO_OR_MORE = {'range': (0.0, None)}


def _float(name, default, description, unit='', bounds=_ZERO_OR_MORE, **kwargs):
    return ParameterSpec(name, 'float', default, description, unit, **bounds, **kwargs)


def _int(name, default, description, low, **kwargs):
    return ParameterSpec(name, 'int', default, description, range=(low, None), **kwargs)


SCHEMA = NodeSchema(
    node='gait_manager',
    package='hexfft_bringup.gait.gait_manager_node',
    yaml_file='gait_manager.yaml',
    summary='Run: python -m hexfft_bringup.gait.gait_manager_node --ros-args --params-file '
            'config/gait_manager.yaml\nRobot time in seconds, lengths in metres.',
    specs=(
        _int('steps_per_photograph', 1, 'gait cycles between photographs (the paper: 1)', 1),
        _int('total_steps', 0, 'steps before done (0: no limit)', 0),
        _float('settle_time_s', 0.07, 'frames stamped less than this (plus 3 time constants of '
               'the twin servo model) after the photograph posture is reached are ignored', 's',
               _POSITIVE),
        _float('posture_tolerance_rad', 0.01, 'frames count only once every measured joint is '
               'this close to its command (0: the settle time alone)', 'rad'),
        _float('estimate_timeout_s', 1.5, 'longest wait for the estimates of one photograph',
               's', _POSITIVE),
        _int('min_estimates', 2, 'estimates whose median is taken', 1),
        _int('known_period_estimates', 1, 'estimates that suffice when each lies within '
             'known_period_tolerance_m of the accepted period (at most min_estimates)', 1),
        _float('known_period_tolerance_m', 0.001, 'see known_period_estimates', 'm',
               _POSITIVE),
        _float('min_confidence', 0.5, 'least confidence of an estimate',
               bounds={'range': (0.0, 1.0)}),
        _float('max_estimate_spread_m', 0.003, 'largest spread of the estimates of one '
               'photograph', 'm', _POSITIVE),
        _float('change_threshold_m', 0.004, 'a period this far from the accepted one is a '
               'sudden change, confirmed by a new batch', 'm', _POSITIVE),
        _float('feasible_period_min_m', 0.0, 'shortest walkable hole period (0: the CPG '
               "twin's shortest step)", 'm'),
        _float('feasible_period_max_m', 0.0, 'longest walkable hole period (0: the CPG '
               "twin's longest step)", 'm'),
        _float('camera_timeout_s', 0.5, 'camera silence after which the robot stops', 's',
               _POSITIVE),
        _float('robot_timeout_s', 0.5, 'robot silence after which the robot stops', 's',
               _POSITIVE),
        _float('transition_timeout_s', 5.0, 'longest wait for a posture change', 's',
               _POSITIVE),
        _float('stroke_timeout_s', 1.0, 'longest wait for the CPG to report the planned '
               'stroke in effect (cpg/status)', 's', _POSITIVE),
        _float('update_rate_hz', 50.0, 'rate of the state-machine update', 'Hz', _POSITIVE,
               read_only=False),
        ParameterSpec('phase_correction', 'bool', True, 'plan step lengths and offsets from '
                      'the holes (false: the period alone)'),
        _float('foot_radius_m', 0.01, 'foot radius the planner keeps off hole edges', 'm',
               _POSITIVE),
        _float('min_margin_m', 0.004, 'least solid ground a planned foot keeps beyond its '
               'radius, else the robot stops', 'm'),
        _float('max_step_correction_m', 0.03, 'largest step-length change per step', 'm'),
        _int('max_blind_steps', 4, 'most steps in a row planned from the carried hole map '
             'without a photograph', 0),
        _float('max_offset_change_m', 0.0, "largest change of one leg's stroke offset per "
               "step (0: the CPG's largest stroke offset, half the range)", 'm'),
        _float('carry_uncertainty_m', 0.0005, 'growth per step, on each side, of a hole '
               'carried in the map', 'm'),
        _float('preferred_margin_m', 0.006, 'ground every foot keeps for offsets that can '
               'photograph to be preferred', 'm'),
        _float('step_resolution_m', 0.0025, 'grid of the step-length search', 'm', _POSITIVE),
        _float('phase_margin_m', 0.010, 'clearance every foot phase keeps at the goal phase',
               'm'),
        _float('drift_m', 0.003, 'drift the goal phase must tolerate', 'm'),
        _int('horizon_steps', 4, 'steps the search looks ahead', 1),
        _float('step_change_cost', 0.1, 'ground given up per metre of step change', 'm/m'),
        _int('max_step_trials', 16, 'best search candidates checked exactly with the CPG '
             'twin', 1),
        _float('ample_margin_m', 0.016, "ground a leg's offset change aims for", 'm'),
        _float('search_offset_m', 0.045, 'largest stroke offset the search plans with', 'm'),
        _int('drift_window', 5, 'photographs whose median map drift per step is added to the '
             'step (0: off)', 0),
        _float('error_margin_gain', 1.0, 'share of the measured odometry error (photographed '
               'against carried holes, per step) every hole grows by per step since the '
               'photograph (0: off)'),
        _int('error_window', 8, 'photographs the odometry error estimate is the largest of',
             1),
        _float('blind_error_limit_m', 0.006, 'most odometry error a blind step may carry; '
               'beyond it every pause photographs', 'm'),
        ParameterSpec('heading_hold', 'bool', True, 'turn to keep the heading square to the '
                      'hole rows'),
        _float('turn_reserve_rad', 0.026, 'turn the offset limits keep room for', 'rad'),
        _float('heading_gain', 1.0, 'turn per step per rad of measured heading'),
        ParameterSpec('turn_when_blind', 'bool', True, 'a blind step turns for the last '
                      'measured heading (false: straight)'),
        _float('turn_carry', 0.5, "share of a step's turn walked only in the next step",
               bounds={'range': (0.0, 1.0)}),
        ParameterSpec('plan_ahead', 'bool', True, 'plan the next step from the predicted '
                      'photograph while the robot takes the posture'),
        ParameterSpec('plan_ahead_shifts_m', 'float[]', [0.00125, -0.00125, 0.0025, -0.0025],
                      'shifts of the predicted photograph planned as alternatives ([0.0]: '
                      'none)', 'm', range=(-0.02, 0.02)),
        _float('heading_integral_gain', 0.1, 'turn per step per rad of summed headings'),
        ParameterSpec('planning_process', 'bool', True, 'plan in a child process, off the '
                      "interpreter lock of this process's nodes"),
        _float('planning_timeout_s', 120.0, 'longest plan before the robot stops', 's',
               _POSITIVE),
        _float('open_loop_step_m', 0.0, "> 0: the paper's open-loop baseline with this fixed "
               'step, no photographs', 'm'),
        ParameterSpec('cpg_params_file', 'str', '', "CPG parameters of the touchdown "
                      "prediction, as the CPG node's ('': config/cpg.yaml)"),
        ParameterSpec('hexa_model_file', 'str', '', "HEXA model of the prediction ('': "
                      'config/hexa.yaml)'),
        _float('twin_servo_time_constant_s', 0.04, "the robot's servo lag the touchdown "
               'prediction models, configured as the servo\'s rating (0: the joints are the '
               'commands)', 's'),
        _float('twin_servo_slew_rate_rad_s', 6.0, "the robot's servo slew limit the touchdown "
               'prediction models, configured (0: none)', 'rad/s'),
        ParameterSpec('offset_limits_file', 'str', '', 'precomputed offset limits, used while '
                      "their key matches ('': config/offset_limits.yaml)"),
    ),
)
