"""Settings of the gait controller (:class:`ControllerConfig`) and their reading from a
``cpg_node`` parameter file (:func:`controller_config_from_file`; pure, no rclpy)."""

import dataclasses
import math
import pathlib

from hexfft_interfaces.config import config_path, node_parameters

from .cpg import coupling_matrix


@dataclasses.dataclass(frozen=True)
class ControllerConfig:
    """Settings of :class:`GaitController` (SI units; ``cpg_node`` reads them from YAML).

    Attributes
    ----------
    rate_hz : float
        Tick rate (Hz).
    gait : str
        ``tripod``, ``wave`` or ``ripple``.
    omega : float
        Angular frequency of the gait (rad/s).
    b : float
        Limit-cycle half-height (rad, Eq. 15).
    d, gamma, coupling_strength : float
        Eq. 12 parameters.
    equalise_periods : bool
        See :mod:`hexfft_cpg.cpg`.
    network_a : float
        Common limit-cycle half-width of the six oscillators (rad); the legs' own ``a`` scale
        the outputs (module docstring).
    lift_gain : float
        Femur lift per radian of ``y - c_y`` in swing.
    step_length : float
        Initial step length (m).
    min_step_length : float
        Floor of the feasible range (m).
    min_leg_clearance : float
        Smallest allowed distance between neighbouring legs (m).
    max_stroke_offset : float
        Largest accepted ``|o_i|`` (m).
    start_time : float
        Duration of each tripod's step in the entry from, and the exit to, the ready
        posture (s).
    photograph_pitch : float
        Nose-down body pitch of the photograph posture (rad).
    photograph_dz, photograph_dx, photograph_dy : float
        Body height change, forward and leftward shift in the photograph posture (m).
    photograph_roll, photograph_yaw : float
        Body roll and yaw in the photograph posture (rad).
    photograph_time : float
        Duration of each photograph transition (s).
    photograph_approach_dz, photograph_approach_yaw : float
        Where the unidirectional approach to the photograph posture starts: this much higher
        (m) and turned this much (rad) beyond the posture, feet fixed; the last move comes
        back from there, so every joint reaches its target from one side and the settled
        camera pose does not depend on the gait before (backlash and deadband;
        :mod:`hexfft_cpg.posture`).
    photograph_approach_time : float
        Duration of that last move (s); 0: no approach, straight to the posture.
    photograph_approach_min_travel : float
        Least travel of every joint in the last move (rad): the servos' backlash plus
        deadband, with a margin. A posture whose approach moves a joint less is refused.
    walk_from_photograph : bool
        ``walk`` in the photograph posture taken from a pause starts the step at once and
        brings the body back to level over its first ``photograph_time`` (the feet follow the
        same paths in the world as from the pause, so touchdowns do not change); when that
        blend would leave the joint limits, or with False, the body returns first.
    max_turn_per_step : float
        Largest accepted ``|turn|`` of :meth:`GaitController.set_turn` (rad of body yaw per
        gait cycle).
    """

    rate_hz: float = 100.0
    gait: str = 'tripod'
    omega: float = 2.0 * math.pi
    b: float = 1.0 / math.sqrt(2.0)
    d: float = 2.0
    gamma: float = 1.0
    coupling_strength: float = 0.3
    equalise_periods: bool = True
    network_a: float = 0.25
    lift_gain: float = 1.0
    step_length: float = 0.10
    min_step_length: float = 0.06
    min_leg_clearance: float = 0.02
    max_stroke_offset: float = 0.055
    start_time: float = 0.3
    photograph_pitch: float = math.radians(8.0)
    photograph_dz: float = 0.005
    photograph_dx: float = -0.01
    photograph_time: float = 0.18
    photograph_dy: float = 0.0
    photograph_roll: float = 0.0
    photograph_yaw: float = 0.0
    photograph_approach_dz: float = 0.002
    photograph_approach_yaw: float = -0.02
    photograph_approach_time: float = 0.12
    photograph_approach_min_travel: float = 0.015
    walk_from_photograph: bool = True
    max_turn_per_step: float = math.radians(3.0)

    def __post_init__(self):
        positive = ('rate_hz', 'omega', 'b', 'network_a', 'lift_gain', 'step_length',
                    'min_step_length', 'min_leg_clearance', 'start_time', 'photograph_time')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a positive number, got {value!r}')
        for name in ('photograph_pitch', 'photograph_dz', 'photograph_dx', 'photograph_dy',
                     'photograph_roll', 'photograph_yaw', 'photograph_approach_dz',
                     'photograph_approach_yaw', 'gamma',
                     'coupling_strength', 'd', 'max_stroke_offset', 'max_turn_per_step'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f'{name} must be a finite number, got {value!r}')
        if self.max_stroke_offset < 0:
            raise ValueError(f'max_stroke_offset must be >= 0 m, got {self.max_stroke_offset}')
        for name in ('photograph_approach_time', 'photograph_approach_min_travel'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a number >= 0, got {value!r}')
        if self.max_turn_per_step < 0:
            raise ValueError(f'max_turn_per_step must be >= 0 rad, got {self.max_turn_per_step}')
        coupling_matrix(self.gait)  # raises on an unknown gait


def controller_config_from_file(cpg_file=None):
    """The CPG controller's configuration from a ``cpg_node`` parameter file.

    The offline tools, the planner's twin and the fake robot's calibration use it so that they
    run the controller with the parameters the CPG node would run with.

    Parameters
    ----------
    cpg_file : path, optional
        Default ``config/cpg.yaml`` (:func:`hexfft_interfaces.config.config_path`).

    Returns
    -------
    ControllerConfig

    Raises
    ------
    hexfft_interfaces.config.ConfigError
        If the file is missing or holds no ``cpg_node: ros__parameters:`` mapping.
    """
    from .cpg_parameters import CONTROLLER_FIELDS

    path = pathlib.Path(cpg_file) if cpg_file else config_path('cpg.yaml')
    values = node_parameters(path, 'cpg_node')
    return ControllerConfig(**{field: values[name] for name, field in CONTROLLER_FIELDS.items()
                               if name in values})
