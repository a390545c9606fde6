"""Settings of the footfall planner (:class:`PlannerConfig`; metres, pure)."""

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class PlannerConfig:
    """Parameters of :class:`FootfallPlanner` (metres).

    Attributes
    ----------
    phase_correction : bool
        Re-plan the offsets before every step (off: plan them once, then hold them).
    foot_radius_m : float
        Radius of a foot.
    min_margin_m : float
        Least solid ground between the foot's edge and a hole edge; below it the planner
        refuses to step.
    max_offset_m : float
        Largest stroke offset of a leg (the CPG's limit).
    max_offset_change_m : float
        Largest change of one leg's offset in one step (not for the first step, whose entry
        from the ready posture places every leg anyway).
    max_step_correction_m : float
        Largest difference between the step length and the period in one step (the first
        step, before the holes, may differ by up to half a period). The step length moves the
        whole footfall pattern against the holes; see :meth:`FootfallPlanner._step_scores`.
        0 keeps every step at the period. At 12 cm the walk can settle at a phase where
        ``rf`` stands at its forward offset limit, walled from the phases with more ground by
        a band where ``rr`` has none; one step must cross it, and 20 mm did not.
    step_resolution_m : float
        Grid of the step lengths searched around the period.
    phase_margin_m : float
        Phase search goal: a phase at which the period itself keeps every foot this much
        ground (within offsets that can photograph), for drifts up to ``drift_m``; more
        counts for nothing.
    drift_m : float
        Drift of the whole pattern (foot slip, estimate error) the goal must tolerate.
    horizon_steps : int
        Steps the phase search looks ahead.
    step_change_cost : float
        Score (m of ground) given up per metre of step change: among equally good steps the
        one nearest the period wins.
    max_step_trials : int
        Step lengths checked exactly (with the predictor), best-scored first.
    ample_margin_m : float
        Ground beyond this is no better when choosing a leg's offset: the smallest offset
        change that gives it wins (offsets far off strain the legs and bring them close).
    drift_window : int
        Photographs whose map drift per step (the body's advance short of the prediction,
        foot slip) the step length makes up for (median); 0 disables it.
    resolution_m : float
        Search step of the offsets.
    max_blind_steps : int
        Most consecutive steps planned without a new photograph (see the module text); 0 makes
        every step end in a pause that can take the photograph posture.
    preferred_margin_m : float
        A plan whose next pause can photograph is preferred when each foot keeps at least this
        much solid ground (or as much as without the photograph restriction).
    heading_gain : float
        Turn per step (rad) per rad of heading error.
    heading_integral_gain : float
        Turn per step (rad) per rad of heading error summed over the photographs (removes a
        steady drift, e.g. from unequal strokes).
    turn_when_blind : bool
        A blind step turns for the heading the last photograph measured, carried on by the
        turns planned since (the CPG walks nearly all of a turn); False walks it straight (the
        node's default is ``config/gait_manager.yaml``'s, true as here).
    max_turn_rad : float
        Largest turn per step (rad; the CPG's ``max_turn_per_step``); 0 disables heading hold.
    turn_carry : float
        Share of a step's turn the robot walks only in the next step (the tripod standing at
        the pause strides its old stroke first: 0.5, measured 0.48 and 0.48 of a 1 degree
        turn in the two steps); the heading hold counts it as pending, so that a turn is not
        asked for twice.
    carry_uncertainty_m : float
        A carried hole grows by this much on each side per step since it was last seen (the
        predicted body advance drifts from the real one by foot slip; the camera never sees
        the holes under the robot again).
    turn_room_m : float
        Offset limits are narrowed by up to this much on each side (for a turn of
        ``max_turn_rad``), so a stroke keeps room for the heading hold's turn.
    turn_reserve_rad : float
        The offset limits keep room for the step's own turn, and at least this much.
    search_offset_m : float
        The phase search plans with offsets within +-this (the exact plans may use the
        CPG's whole range); 0: the whole range.
    error_margin_gain : float
        Share of the robot's own odometry error estimate (:mod:`.error_estimate`: where the
        photographs find the holes against where the carried map put them, per step walked)
        by which every hole grows per step a touchdown lies after its photograph; 0: the
        margins ignore it.
    error_window : int
        Photographs the odometry error estimate is taken over (the largest of them).
    blind_error_limit_m : float
        A step may be followed by a blind one only while the odometry error that blind step's
        touchdowns carry (``error_margin_gain`` times the estimate times the steps since the
        photograph) stays within this; larger errors photograph at every pause.
    """

    phase_correction: bool = True
    foot_radius_m: float = 0.01
    min_margin_m: float = 0.004
    max_offset_m: float = 0.055
    max_offset_change_m: float = 0.055
    max_step_correction_m: float = 0.03
    resolution_m: float = 0.0005
    max_blind_steps: int = 4
    preferred_margin_m: float = 0.006
    heading_gain: float = 1.0
    turn_when_blind: bool = True
    heading_integral_gain: float = 0.1
    max_turn_rad: float = 0.0
    turn_carry: float = 0.5
    turn_room_m: float = 0.0
    carry_uncertainty_m: float = 0.0005
    step_resolution_m: float = 0.0025
    phase_margin_m: float = 0.010
    drift_m: float = 0.003
    horizon_steps: int = 4
    step_change_cost: float = 0.1
    max_step_trials: int = 16
    ample_margin_m: float = 0.016
    drift_window: int = 5
    turn_reserve_rad: float = 0.026
    search_offset_m: float = 0.045
    error_margin_gain: float = 1.0
    error_window: int = 8
    blind_error_limit_m: float = 0.006

    def __post_init__(self):
        for name in ('horizon_steps', 'max_step_trials'):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f'{name} must be an integer >= 1, got {value!r}')
        if int(self.error_window) != self.error_window or self.error_window < 1:
            raise ValueError(f'error_window must be an integer >= 1, got {self.error_window!r}')
        if int(self.drift_window) != self.drift_window or self.drift_window < 0:
            raise ValueError(f'drift_window must be an integer >= 0, got {self.drift_window!r}')
        if int(self.max_blind_steps) != self.max_blind_steps or self.max_blind_steps < 0:
            raise ValueError(f'max_blind_steps must be an integer >= 0, got '
                             f'{self.max_blind_steps!r}')
        for name in ('foot_radius_m', 'min_margin_m', 'max_offset_m', 'max_offset_change_m',
                     'max_step_correction_m', 'resolution_m', 'preferred_margin_m',
                     'heading_gain', 'heading_integral_gain', 'max_turn_rad',
                     'step_resolution_m', 'turn_room_m', 'carry_uncertainty_m',
                     'phase_margin_m', 'drift_m', 'step_change_cost', 'ample_margin_m',
                     'turn_reserve_rad', 'search_offset_m', 'error_margin_gain',
                     'blind_error_limit_m'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be a non-negative length in metres, got '
                                 f'{value!r}')
        if not (isinstance(self.turn_carry, (int, float)) and 0.0 <= self.turn_carry <= 1.0):
            raise ValueError(f'turn_carry must be within [0, 1], got {self.turn_carry!r}')
        for name in ('resolution_m', 'step_resolution_m'):
            if getattr(self, name) <= 0:
                raise ValueError(f'{name} must be positive')
