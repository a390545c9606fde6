"""cpg_node's parameters (pure: no rclpy); shipped as ``config/cpg.yaml``.

See :mod:`hexfft_interfaces.parameters` for what a schema gives (declarations, checks, the
YAML file, ``docs/parameters.md``). :data:`CONTROLLER_FIELDS` maps the parameters that
configure :class:`hexfft_cpg.controller.ControllerConfig` to its field names.
"""

import math

from hexfft_interfaces.parameters import NodeSchema, ParameterSpec

_POSITIVE = (0.0, None)


def _spec(name, type_, default, description, unit='', positive=False, **kwargs):
    if positive:
        kwargs.update(range=_POSITIVE, min_exclusive=True)
    return ParameterSpec(name, type_, default, description, unit=unit, **kwargs)


SCHEMA = NodeSchema(
    node='cpg_node',
    package='hexfft_cpg.cpg_node',
    yaml_file='cpg.yaml',
    summary='Run: python -m hexfft_cpg.cpg_node --ros-args --params-file config/cpg.yaml\n'
            'SI units: m, rad, s.',
    specs=(
        _spec('rate_hz', 'float', 100.0, 'timer and integration rate; each tick integrates '
              '1 / rate_hz', 'Hz', range=(0.0, 1000.0), min_exclusive=True),
        _spec('gait', 'str', 'tripod', 'leg coupling pattern (paper Eq. 14)',
              choices=('tripod', 'wave', 'ripple')),
        _spec('omega', 'float', 2.0 * math.pi, 'gait angular frequency; 2 pi is one gait '
              'cycle per second', 'rad/s', positive=True),
        _spec('b', 'float', 0.7071067811865476, 'limit-cycle half-height (Eq. 15)', 'rad',
              positive=True),
        _spec('d', 'float', 2.0, 'superellipse exponent of the limit cycle (Eq. 11)',
              positive=True),
        _spec('gamma', 'float', 1.0, 'convergence rate to the limit cycle (Eq. 12)',
              positive=True),
        _spec('coupling_strength', 'float', 0.3, 'oscillator coupling lambda (Eq. 13)',
              range=(0.0, None)),
        _spec('equalise_periods', 'bool', True, 'scale omega per leg so end and middle legs '
              'share one period'),
        _spec('network_a', 'float', 0.25, 'common limit-cycle half-width of the six '
              'oscillators', 'rad', positive=True),
        _spec('lift_gain', 'float', 1.0, 'femur lift per rad of y - c_y in swing', 'rad/rad',
              positive=True),
        _spec('step_length_m', 'float', 0.10, 'initial step length: body advance per gait '
              'cycle (requests are clamped into the feasible range)', 'm', positive=True),
        _spec('min_step_length_m', 'float', 0.06, 'floor of the feasible step-length range',
              'm', positive=True),
        _spec('min_leg_clearance_m', 'float', 0.02, 'smallest distance between neighbouring '
              'legs', 'm', positive=True),
        _spec('max_stroke_offset_m', 'float', 0.055, 'largest stroke offset of a leg along '
              'its stance line (topic stroke_offsets)', 'm', range=(0.0, None)),
        _spec('max_turn_per_step_rad', 'float', 0.05235987755982988, 'largest step_turn '
              'accepted: body yaw per gait cycle', 'rad', range=(0.0, None)),
        _spec('start_time_s', 'float', 0.3, "each tripod's step into and out of the ready "
              'posture', 's', positive=True),
        _spec('photograph_pitch_rad', 'float', math.radians(8.0), 'nose-down body pitch of '
              'the photograph posture', 'rad'),
        _spec('photograph_dz_m', 'float', 0.005, 'body height change in the photograph '
              'posture', 'm'),
        _spec('photograph_dx_m', 'float', -0.01, 'body forward shift in the photograph '
              'posture', 'm'),
        _spec('photograph_time_s', 'float', 0.18, 'duration of each photograph transition',
              's', positive=True),
        _spec('walk_from_photograph', 'bool', True, 'walk starts the step in the photograph '
              'posture and levels the body during it (false: back to the pause first)'),
        _spec('photograph_dy_m', 'float', 0.0, 'body leftward shift in the photograph '
              'posture', 'm'),
        _spec('photograph_roll_rad', 'float', 0.0, 'body roll in the photograph posture',
              'rad'),
        _spec('photograph_yaw_rad', 'float', 0.0, 'body yaw in the photograph posture',
              'rad'),
        _spec('photograph_approach_dz_m', 'float', 0.002, 'the unidirectional approach to '
              'the photograph posture starts this much higher (feet fixed), so every femur '
              'and tibia reaches its target from one side (backlash, deadband)', 'm',
              range=(-0.02, 0.02)),
        _spec('photograph_approach_yaw_rad', 'float', -0.02, 'and turned this much beyond the '
              'posture, so every coxa does too', 'rad', range=(-0.2, 0.2)),
        _spec('photograph_approach_time_s', 'float', 0.12, "duration of the approach's last "
              'move back to the photograph posture (0: no approach, straight to it)', 's',
              range=(0.0, 2.0)),
        _spec('photograph_approach_min_travel_rad', 'float', 0.015, 'least travel of every '
              "joint in the approach's last move: the servos' backlash plus deadband, with a "
              'margin (a posture that moves a joint less is refused)', 'rad',
              range=(0.0, 0.2)),
        _spec('hexa_model_file', 'str', '', "HEXA model YAML ('': config/hexa.yaml)"),
        _spec('status_period_s', 'float', 1.0, 'period of cpg/status', 's', positive=True,
              read_only=False),
        _spec('warn_period_s', 'float', 5.0, 'time between repeated warnings of one kind',
              's', positive=True),
        _spec('tick_thread_priority', 'int', 10, 'SCHED_FIFO priority of the tick thread '
              'under system time (0: normal scheduling; needs CAP_SYS_NICE or an rtprio '
              'limit)', range=(0, 99)),
        _spec('tick_spin_s', 'float', 0.001, 'the tick thread wakes this long before each '
              'deadline and spins to it (0: sleeps to the deadline)', 's',
              range=(0.0, None)),
        _spec('max_catch_up_s', 'float', 1.0, 'use_sim_time: longest /clock jump whose '
              'deadlines are all ticked, one by one (a longer jump ticks once and skips the '
              'rest)', 's', positive=True),
        _spec('tick_catch_up_s', 'float', 0.0, 'system time: missed tick deadlines up to this '
              'old are ticked one by one at once, each command stamped with its own deadline, '
              'so a stall loses no command (0: skipped, as by an rcl timer; see docs/cpg.md '
              'before turning it on for a real robot)', 's',
              range=(0.0, 1.0)),
    ),
)

CONTROLLER_FIELDS = {
    'rate_hz': 'rate_hz', 'gait': 'gait', 'omega': 'omega', 'b': 'b', 'd': 'd',
    'gamma': 'gamma', 'coupling_strength': 'coupling_strength',
    'equalise_periods': 'equalise_periods', 'network_a': 'network_a',
    'lift_gain': 'lift_gain', 'step_length_m': 'step_length',
    'min_step_length_m': 'min_step_length', 'min_leg_clearance_m': 'min_leg_clearance',
    'max_stroke_offset_m': 'max_stroke_offset', 'max_turn_per_step_rad': 'max_turn_per_step',
    'start_time_s': 'start_time', 'photograph_pitch_rad': 'photograph_pitch',
    'photograph_dz_m': 'photograph_dz', 'photograph_dx_m': 'photograph_dx',
    'photograph_dy_m': 'photograph_dy', 'photograph_roll_rad': 'photograph_roll',
    'photograph_yaw_rad': 'photograph_yaw', 'photograph_time_s': 'photograph_time',
    'walk_from_photograph': 'walk_from_photograph',
    'photograph_approach_dz_m': 'photograph_approach_dz',
    'photograph_approach_yaw_rad': 'photograph_approach_yaw',
    'photograph_approach_time_s': 'photograph_approach_time',
    'photograph_approach_min_travel_rad': 'photograph_approach_min_travel',
}
"""cpg_node parameter -> :class:`~hexfft_cpg.controller.ControllerConfig` field."""
