"""Footfall planner: every next touchdown centred in a gap, refusal when impossible."""

import dataclasses

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.gait.footfall_planner import FootfallPlanner
from hexfft_bringup.gait.hole_map import HolesObservation, hole_margins
from hexfft_bringup.gait.planner_config import PlannerConfig
from hexfft_bringup.gait.touchdown_predictor import (
    ENTRY_GRID_M,
    TouchdownPredictor,
    missing_methods,
)

PERIOD, WIDTH = 0.095, 0.04
# Feet at a tripod handover (lf, rm, lr just landed at the front of their stroke; rf, lm, rr
# at the back): x in base_footprint (m).
FEET = np.array([0.185, 0.135, -0.025, 0.025, -0.135, -0.185])


def ideal_touchdowns(step, offsets_from, offsets_to):
    """No-slip steady tripod: each foot lands one step ahead, shifted by its offset change."""
    return step + (np.asarray(offsets_to) - np.asarray(offsets_from)), step


class IdealWalk:
    """A :class:`TouchdownPredictor` of the no-slip steady tripod (:func:`ideal_touchdowns`),
    limited only as given.

    Parameters
    ----------
    photograph_window : float, optional
        A pause can photograph when every offset is within +-this (m); None: every pause can.
    offset_limits : (numpy.ndarray, numpy.ndarray), shapes (6,), optional
        The offsets the walk takes (None: any within the planner's ``max_offset_m``).
    shares : numpy.ndarray, shape (6,), optional
        The walk's shares of a step change (None: the planner measures them).
    step_range : (float, float), optional
    forecasts_entry : bool
        Answer ``entry_forecast`` (the walk with zero offsets) instead of None.
    """

    def __init__(self, photograph_window=None, offset_limits=None, shares=None,
                 step_range=None, forecasts_entry=False):
        self.photograph_window = photograph_window
        self.limits = offset_limits
        self.shares = shares
        self.range_m = step_range
        self.forecasts_entry = forecasts_entry
        self.turns = []

    def predict(self, step_length, offsets_from, offsets_to):
        return ideal_touchdowns(step_length, offsets_from, offsets_to)

    def set_turn(self, turn_rad):
        self.turns.append(turn_rad)

    def check_stroke(self, step_length, offsets):
        """Every stroke is walked."""

    def offset_limits(self, step_length):
        return self.limits

    def photograph_limits(self, step_length):
        if self.photograph_window is None:
            return None
        return np.full(6, -self.photograph_window), np.full(6, self.photograph_window)

    def can_photograph(self, step_length, offsets):
        return self.photograph_window is None or \
            bool(np.all(np.abs(offsets) <= self.photograph_window + 1e-9))

    def step_shares(self, period):
        return self.shares

    def entry_forecast(self, step_length):
        if not self.forecasts_entry:
            return None
        return self.predict(step_length, np.zeros(6), np.zeros(6))[0]

    def step_range(self):
        return self.range_m


def test_the_predictor_must_answer_every_question_of_the_protocol():
    assert missing_methods(IdealWalk()) == []
    # A bare function (the predictor before the protocol) is refused, naming what it lacks.
    with pytest.raises(TypeError, match="'can_photograph'"):
        FootfallPlanner(PlannerConfig(), ideal_touchdowns)
    assert 'predict' in missing_methods(object())
    assert set(missing_methods(object())) <= set(dir(TouchdownPredictor))


def holes_from(first, count=4):
    return HolesObservation(centres_x=first + PERIOD * np.arange(count), stamp_s=0.0)


def test_hole_margins():
    npt.assert_allclose(hole_margins([0.0, 0.05, 0.1], [0.02], [0.06], 0.01),
                        [0.01, -0.02, 0.03])
    assert np.isinf(hole_margins([0.0], [], [], 0.01)).all()


def test_every_touchdown_lands_with_ample_ground():
    config = PlannerConfig()
    planner = FootfallPlanner(config, IdealWalk())
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    # ample_margin_m (16 mm; a centred foot has 17.5 here), or more for feet behind the field.
    assert np.all(plan.margins_m >= config.ample_margin_m - 0.0006)
    npt.assert_allclose(plan.margins_m[:2], config.ample_margin_m, atol=0.0006)
    # Asked for the most ground, a foot is centred in its gap.
    centred = FootfallPlanner(dataclasses.replace(config, ample_margin_m=1.0),
                              IdealWalk()).plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215),
                                                    FEET)
    npt.assert_allclose(centred.margins_m[:2], (PERIOD - WIDTH) / 2 - 0.01, atol=0.0006)
    assert plan.step_length_m == PERIOD
    # The mirrored front feet, half a step apart at the handover, now land in the same gap.
    assert abs(plan.touchdowns_x_m[0] - plan.touchdowns_x_m[1]) < 0.005


# The field starts at the first hole ahead of the feet (a hole one period further back would lie
# under rf, which stands on solid ground).
WORLD_HOLES = 0.2215 + PERIOD * np.arange(0, 60)


def walk(planner, steps, slip):
    """Walk a world of fixed holes; returns the true margins of every touchdown and the steps."""
    body, feet_world, true_margins, step_lengths = 0.0, FEET.copy(), [], []
    for k in range(steps):
        rel = WORLD_HOLES - body
        seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], float(k))
        plan = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet_world - body)
        feet_world = body + plan.touchdowns_x_m + slip(k)
        true_margins.append(hole_margins(feet_world, WORLD_HOLES - WIDTH / 2,
                                         WORLD_HOLES + WIDTH / 2, 0.01))
        body += plan.body_advance_m
        step_lengths.append(plan.step_length_m)
    return np.array(true_margins), np.array(step_lengths)


def test_small_errors_are_corrected_step_after_step():
    rng = np.random.default_rng(4)
    margins, steps = walk(FootfallPlanner(PlannerConfig(), IdealWalk()), 30,
                          lambda k: rng.normal(-0.002, 0.002, 6))
    # Slip of 2 +- 2 mm per step and foot, against 16 mm planned: no foot near a hole.
    assert margins.min() > 0.002
    # The planned ground stays ample: the offsets and the step take the slip back each step.
    assert np.median(margins[5:, :4]) > 0.012


def test_without_phase_correction_offsets_are_held_and_slip_accumulates():
    planner = FootfallPlanner(PlannerConfig(phase_correction=False), IdealWalk())
    margins, steps = walk(planner, 20, lambda k: np.full(6, -0.002))
    assert np.all(steps == PERIOD)
    assert margins[0].min() > 0.012 and margins[-1].min() < 0


def test_refuses_when_the_offsets_cannot_reach_a_gap():
    planner = FootfallPlanner(PlannerConfig(max_offset_m=0.003, max_offset_change_m=0.003),
                              IdealWalk())
    with pytest.raises(ValueError, match='no footfall with'):
        planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)


def test_bad_inputs_are_refused():
    planner = FootfallPlanner(PlannerConfig(), IdealWalk())
    with pytest.raises(ValueError):
        planner.plan(float('nan'), 0.05, holes_from(0.22), FEET)
    with pytest.raises(ValueError):
        planner.plan(PERIOD, PERIOD + 0.01, holes_from(0.22), FEET)
    with pytest.raises(ValueError):
        planner.plan(PERIOD, 0.05, holes_from(0.22), FEET[:5])
    with pytest.raises(ValueError):
        PlannerConfig(min_margin_m=-1.0)


def test_photograph_restriction_is_preferred_and_blind_steps_are_bounded():
    # A pause can photograph only with every offset within +-5 mm: too little room for the
    # mirrored front feet, so the planner walks with more and plans the next steps blind.
    planner = FootfallPlanner(PlannerConfig(max_blind_steps=2),
                              IdealWalk(photograph_window=0.005))
    first = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    assert not first.photograph_next and not first.blind
    assert first.margins_m.min() > 0.01
    feet = first.touchdowns_x_m - first.body_advance_m
    second = planner.plan(PERIOD, PERIOD - WIDTH, None, feet, blind=True)
    assert second.blind and second.margins_m.min() > 0.01
    feet = second.touchdowns_x_m - second.body_advance_m
    # The second blind step in a row is the last the budget allows: it must photograph next,
    # which these holes do not allow.
    with pytest.raises(ValueError, match='photograph'):
        planner.plan(PERIOD, PERIOD - WIDTH, None, feet, blind=True)


def test_photograph_feasible_offsets_are_kept_when_they_leave_enough_ground():
    planner = FootfallPlanner(PlannerConfig(), IdealWalk(photograph_window=0.06))
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    assert plan.photograph_next
    assert plan.margins_m.min() > 0.01


def test_heading_is_held_and_rows_are_met_where_a_turned_robot_meets_them():
    walk = IdealWalk()
    turns = walk.turns
    config = PlannerConfig(max_turn_rad=np.radians(3.0))
    planner = FootfallPlanner(config, walk)
    heading = np.radians(0.5)  # turned 0.5 deg counter-clockwise from square to the rows
    feet_y = np.array([0.12, -0.12, 0.18, -0.18, 0.12, -0.12])
    # The rows (x = c + y tan(psi) in the robot's frame), seen at y = 0.05.
    first = 0.2215
    centres = first + PERIOD * np.arange(4) + 0.05 * np.tan(heading)
    holes = HolesObservation(centres, 0.0, centres_y=np.full(4, 0.05),
                             line_yaw_rad=np.pi / 2 - heading)
    assert holes.heading_rad == pytest.approx(heading)
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes, FEET + feet_y * np.tan(heading),
                        feet_y=feet_y)
    # The same footfalls as a square robot with the same feet in the rows' coordinate.
    square = FootfallPlanner(PlannerConfig(), IdealWalk()).plan(
        PERIOD, PERIOD - WIDTH, holes_from(first), FEET)
    npt.assert_allclose(plan.offsets_m, square.offsets_m, atol=1e-9)
    # Heading hold: turn back (clockwise), proportional plus the integral of one photograph.
    assert plan.turn_rad == pytest.approx(
        -(config.heading_gain + config.heading_integral_gain) * heading)
    assert turns == [plan.turn_rad]
    big = HolesObservation(centres, 1.0, line_yaw_rad=np.pi / 2 - np.radians(5.0))
    assert planner.plan(PERIOD, PERIOD - WIDTH, big, FEET).turn_rad == pytest.approx(
        -np.radians(3.0))


def test_a_step_off_the_period_re_phases_every_foot_when_offsets_cannot():
    # Every next touchdown would land 25 mm past a hole centre: 5 mm of the foot over the
    # hole, and 3 mm of offset room cannot fix it; a 10 mm longer step moves them all clear.
    config = PlannerConfig(max_offset_m=0.003, max_offset_change_m=0.003)
    feet = 0.2215 + PERIOD * np.array([1, 1, 2, 2, 3, 3]) + 0.025 - PERIOD
    plan = FootfallPlanner(config, IdealWalk()).plan(PERIOD, PERIOD - WIDTH,
                                                         holes_from(0.2215), feet)
    assert PERIOD < plan.step_length_m <= PERIOD + config.max_step_correction_m
    assert plan.margins_m.min() >= config.min_margin_m
    with pytest.raises(ValueError, match='solid ground'):
        FootfallPlanner(dataclasses.replace(config, max_step_correction_m=0.0),
                        IdealWalk()).plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), feet)


def test_the_default_step_correction_crosses_a_phase_more_than_20_mm_away():
    # After a first plan, every next touchdown at the period would land 8 mm behind a hole
    # centre and 3 mm of offset cannot help: 4 mm of ground is 26 mm back (42 mm on), a step
    # change beyond 20 mm (at 12 cm a band where rr has no ground walls the walk in so).
    config = PlannerConfig(max_offset_m=0.003, max_offset_change_m=0.003)
    assert config.max_step_correction_m >= 0.025

    def feet_landing(rel, past_centre):
        """Feet whose next touchdowns at the period land ``past_centre`` past a hole centre."""
        centres = rel[np.argmin(np.abs(rel[None, :] - (FEET + PERIOD)[:, None]), axis=1)]
        return centres + past_centre - PERIOD

    def second_plan(config):
        planner = FootfallPlanner(config, IdealWalk())
        rel = WORLD_HOLES
        first = planner.plan(PERIOD, PERIOD - WIDTH,
                             HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 0.0),
                             feet_landing(rel, PERIOD / 2))
        rel = WORLD_HOLES - first.body_advance_m
        return planner.plan(PERIOD, PERIOD - WIDTH,
                            HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 1.0),
                            feet_landing(rel, -0.008))

    plan = second_plan(config)
    assert PERIOD - config.max_step_correction_m - 1e-9 <= plan.step_length_m < PERIOD - 0.02
    assert plan.margins_m.min() >= config.min_margin_m
    with pytest.raises(ValueError, match='solid ground'):
        second_plan(dataclasses.replace(config, max_step_correction_m=0.02))


def test_a_photograph_moves_the_carried_map_by_the_drift_it_shows():
    planner = FootfallPlanner(PlannerConfig(), IdealWalk())
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.0315, 6), FEET)
    # The body really advanced 3 mm less than predicted: every hole is 3 mm further ahead.
    feet = plan.touchdowns_x_m - plan.body_advance_m
    seen = holes_from(0.0315 - plan.body_advance_m + 0.003 + 2 * PERIOD, 3)
    planner.plan(PERIOD, PERIOD - WIDTH, seen, feet)
    assert planner.map_drift_m == pytest.approx(0.003, abs=1e-9)
    # The holes behind the view (not seen again) moved with it.
    centres = 0.5 * (planner._map_lo + planner._map_hi)
    expected = 0.0315 - plan.body_advance_m + 0.003 + PERIOD * np.arange(6)
    for c in expected:
        assert np.min(np.abs(centres - c)) < 1e-9


def test_phase_seeking_moves_the_pattern_to_where_narrow_windows_fit():
    # Every foot one period from the next: all would land on hole centres, and offsets that
    # can photograph move a foot by 3 mm at most. Only moving the whole pattern by about half
    # a period (the first step's length) lands them all; later steps keep the period.
    feet = np.array([0.185, 0.185, 0.09, 0.09, -0.005, -0.005])

    planner = FootfallPlanner(PlannerConfig(), IdealWalk(photograph_window=0.003))
    first = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.185, 6), feet)
    goal = PlannerConfig().phase_margin_m
    assert first.photograph_next
    assert 0.035 < abs(first.step_length_m - PERIOD) <= PERIOD / 2
    # At a phase where every foot has the goal's ground (the first step's grid: 2.5 mm).
    assert first.margins_m.min() >= goal - 0.0025 - 1e-9
    second = planner.plan(PERIOD, PERIOD - WIDTH, None,
                          first.touchdowns_x_m - first.body_advance_m)
    assert second.photograph_next
    assert second.step_length_m == pytest.approx(PERIOD, abs=0.0035)
    assert second.margins_m.min() >= goal - 0.0025 - 1e-9

    # Without a step search the same start cannot both land and photograph.
    config = PlannerConfig(max_step_correction_m=0.0, max_blind_steps=0)
    with pytest.raises(ValueError, match='photograph'):
        FootfallPlanner(config, IdealWalk(photograph_window=0.003)).plan(
            PERIOD, PERIOD - WIDTH, holes_from(0.185, 6), feet)


def test_a_touchdown_before_a_legs_last_one_must_find_ground_too():
    # The walk from the ready posture steps each leg twice: here lf's first touchdown, which
    # no offset moves, lands in the hole at 0.3065.
    class EntryInHole(IdealWalk):
        def predict(self, step_length, offsets_from, offsets_to):
            final, advance = ideal_touchdowns(step_length, offsets_from, offsets_to)
            return final, advance, [(0, 0.3065 - FEET[0])]

    planner = FootfallPlanner(PlannerConfig(max_step_correction_m=0.0), EntryInHole())
    with pytest.raises(ValueError, match='lf'):
        planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2115), FEET)
    plan = FootfallPlanner(PlannerConfig(), IdealWalk()).plan(
        PERIOD, PERIOD - WIDTH, holes_from(0.2115), FEET)
    assert plan.margins_m.min() > 0.01


def test_holes_continued_backwards_stop_where_a_foot_stands():
    # The photograph sees holes from 0.2215 m on; the pattern continued backwards would put
    # holes at 0.1265 and 0.0315 m, but rf stands at 0.135 (in the first) on solid ground:
    # the field starts after it, so neither is kept.
    planner = FootfallPlanner(PlannerConfig(), IdealWalk())
    planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    centres = 0.5 * (planner._map_lo + planner._map_hi)
    npt.assert_allclose(centres[:2], [0.2215, 0.2215 + PERIOD])
    # With every foot in a gap of the continued pattern, the holes behind stay (conservative).
    feet = 0.2215 - PERIOD / 2 + PERIOD * np.array([0, 0, -2, -2, -3, -4])
    planner = FootfallPlanner(PlannerConfig(), IdealWalk())
    planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), feet)
    centres = 0.5 * (planner._map_lo + planner._map_hi)
    assert np.any(np.isclose(centres, 0.2215 - PERIOD)) and \
        np.any(np.isclose(centres, 0.2215 - 3 * PERIOD))


# The CPG's shares of a step change (hexfft_cpg, tripod): a leg lands k_i of the way between
# the last stroke and the new one (the stroke changes at its swing).
SHARES = np.array([0.82, 0.32, 0.25, 0.75, 0.68, 0.18])


class LatchedWalk(IdealWalk):
    """From a pause after a step ``L0``, a step ``L`` moves leg i by ``L0 + k_i (L - L0)``."""

    def __init__(self, **limits):
        super().__init__(**limits)
        self.previous = None

    def predict(self, step, offsets_from, offsets_to):
        last = step if self.previous is None else self.previous
        moved = last + SHARES * (step - last) + (np.asarray(offsets_to) - offsets_from)
        return moved, last + 0.5 * (step - last)


def test_narrow_windows_and_leg_shares_walk_on_with_every_pause_photographing():
    # Offsets that can photograph: +-30 mm for every leg (a foot needs about 64 mm to reach a
    # gap from any phase). The step search finds a phase where all six fit and keeps it against
    # 0.5 mm of slip per foot and step, though a step change moves each leg by only its share
    # at first.
    predictor = LatchedWalk(photograph_window=0.03, shares=SHARES)
    planner = FootfallPlanner(PlannerConfig(max_blind_steps=0), predictor)
    rng = np.random.default_rng(7)
    body, feet_world, lowest, steps = 0.0, FEET.copy(), np.inf, []
    for k in range(40):
        rel = WORLD_HOLES - body
        seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], float(k))
        plan = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet_world - body)
        assert plan.photograph_next
        predictor.previous = plan.step_length_m
        feet_world = body + plan.touchdowns_x_m + rng.normal(0.0, 0.0005, 6)
        lowest = min(lowest, hole_margins(feet_world, WORLD_HOLES - WIDTH / 2,
                                          WORLD_HOLES + WIDTH / 2, 0.01).min())
        body += plan.body_advance_m
        steps.append(plan.step_length_m)
    assert lowest > 0.004
    # After the first steps it walks the period, with small corrections.
    assert np.median(np.abs(np.array(steps[5:]) - PERIOD)) < 0.003


def test_held_offsets_that_do_not_fit_the_next_step_do_not_stop_the_planner():
    # The offsets of a short step are infeasible at the period (a leg cannot reach): the
    # touchdowns with them are taken from the forecast with zero offsets, moved by them.
    class ShortReach(IdealWalk):
        def predict(self, step_length, offsets_from, offsets_to):
            if offsets_to[4] > 0.02 + 1e-9:
                raise ValueError('lr cannot reach its stance line')
            return ideal_touchdowns(step_length, offsets_from, offsets_to)

    upper = np.full(6, 0.06)
    upper[4] = 0.02
    planner = FootfallPlanner(PlannerConfig(), ShortReach(offset_limits=(np.full(6, -0.06),
                                                                         upper)))
    planner._offsets = np.array([0.0, 0.0, 0.0, 0.0, 0.025, 0.0])
    planner._planned_once = True
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    assert plan.offsets_m[4] <= 0.02 + 1e-9
    assert plan.margins_m.min() >= PlannerConfig().min_margin_m


def test_a_steady_slip_goes_into_the_step_length():
    # Every step the body (and every foot) ends 2 mm short of the prediction: each
    # photograph shows the carried holes 2 mm further ahead. The step makes that up, so the
    # offsets stay put instead of creeping to their limits.
    def walk_short(config):
        planner = FootfallPlanner(config, IdealWalk())
        body, feet_world, steps, offsets = 0.0, FEET.copy(), [], []
        for k in range(20):
            rel = WORLD_HOLES - body
            seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], float(k))
            plan = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet_world - body)
            feet_world = body + plan.touchdowns_x_m - 0.002
            body += plan.body_advance_m - 0.002
            steps.append(plan.step_length_m)
            offsets.append(plan.offsets_m)
        return np.array(steps), np.array(offsets)

    steps, offsets = walk_short(PlannerConfig())
    npt.assert_allclose(np.median(steps[5:]), PERIOD + 0.002, atol=0.0005)
    assert np.ptp(offsets[5:], axis=0).max() < 0.004
    # Without it the search makes up the slip in 2.5 mm steps once the offsets have crept.
    steps, offsets = walk_short(PlannerConfig(drift_window=0))
    assert np.ptp(offsets[5:], axis=0).max() > np.ptp(walk_short(PlannerConfig())[1][5:],
                                                      axis=0).max()


@pytest.mark.parametrize('turn_when_blind', [True, False])
def test_a_blind_step_turns_for_the_heading_the_last_turn_leaves_or_walks_straight(
        turn_when_blind):
    walk = IdealWalk(photograph_window=0.005)  # as above: the first plan cannot photograph
    turns = walk.turns
    config = PlannerConfig(max_turn_rad=np.radians(3.0), max_blind_steps=2,
                           turn_when_blind=turn_when_blind)
    planner = FootfallPlanner(config, walk)
    # 5 degrees off: the first step turns the most it may, 3 degrees.
    heading = np.radians(5.0)
    holes = dataclasses.replace(holes_from(0.2215), line_yaw_rad=np.pi / 2 - heading)
    first = planner.plan(PERIOD, PERIOD - WIDTH, holes, FEET)
    assert not first.photograph_next and first.turn_rad == pytest.approx(-np.radians(3.0))
    feet = first.touchdowns_x_m - first.body_advance_m
    blind = planner.plan(PERIOD, PERIOD - WIDTH, None, feet, blind=True)
    assert blind.blind
    # Once the first turn is walked (part in this step, the rest in the next) 2 degrees are
    # left, and the sum of the photographs' headings is still the one heading.
    left = heading + first.turn_rad
    expected = -(config.heading_gain * left + config.heading_integral_gain * heading)
    assert blind.turn_rad == pytest.approx(expected if turn_when_blind else 0.0)
    assert turns == [first.turn_rad, blind.turn_rad]


def _walked_planner(predictor=None, steps=2, slip=0.0, **config):
    """A planner ``steps`` photographed steps into the field (its map, offsets and drift
    set; ``config``: PlannerConfig fields); the body advances ``slip`` (m) a step short of the
    prediction, and the feet too."""
    planner = FootfallPlanner(PlannerConfig(**config),
                              IdealWalk() if predictor is None else predictor)
    body, feet = 0.0, FEET.copy()
    for k in range(steps):
        rel = WORLD_HOLES - body
        plan = planner.plan(PERIOD, PERIOD - WIDTH,
                            HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], float(k)),
                            feet - body)
        feet = body + plan.touchdowns_x_m - slip
        body += plan.body_advance_m - slip
    return planner, body, feet


def test_a_plan_made_between_snapshot_and_restore_leaves_no_trace():
    planner, body, feet = _walked_planner()
    twin, _, _ = _walked_planner()
    state = planner.snapshot()
    planner.plan(PERIOD, PERIOD - WIDTH, None, feet - body, blind=True)
    planner.restore(state)
    rel = WORLD_HOLES - body
    seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 2.0)
    after, untouched = (p.plan(PERIOD, PERIOD - WIDTH, seen, feet - body) for p in (planner, twin))
    assert after.step_length_m == untouched.step_length_m
    npt.assert_array_equal(after.offsets_m, untouched.offsets_m)
    npt.assert_array_equal(after.margins_m, untouched.margins_m)
    assert planner._blind_steps == twin._blind_steps == 0


def test_a_plan_made_ahead_is_taken_while_it_holds_and_searched_again_when_not():
    # The photographs below are shifted against the carried map to exercise the hint; the
    # margins for the odometry error they would show are off (test_odometry_error).
    planner, body, feet = _walked_planner(error_margin_gain=0.0)
    state = planner.snapshot()
    ahead = planner.plan(PERIOD, PERIOD - WIDTH, None, feet - body, blind=True)
    planner.restore(state)
    rel = WORLD_HOLES - body
    seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 2.0)
    taken = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet - body, hint=ahead)
    assert taken.step_length_m == ahead.step_length_m
    npt.assert_array_equal(taken.offsets_m, ahead.offsets_m)
    assert not taken.blind and taken.margins_m.min() >= PlannerConfig().preferred_margin_m
    # The photograph shows the field 15 mm nearer than the carried map had it: the hint would
    # put feet near the holes, so the step is searched again and lands them well.
    planner.restore(state)
    shifted = HolesObservation(seen.centres_x - 0.015, 2.0)
    hint_margins = hole_margins(ahead.touchdowns_x_m, shifted.centres_x - WIDTH / 2,
                                shifted.centres_x + WIDTH / 2, 0.01)
    assert hint_margins.min() < PlannerConfig().preferred_margin_m
    searched = planner.plan(PERIOD, PERIOD - WIDTH, shifted, feet - body, hint=ahead)
    assert not np.array_equal(searched.offsets_m, ahead.offsets_m)
    assert searched.margins_m.min() >= PlannerConfig().preferred_margin_m



def test_an_alternative_made_ahead_is_taken_when_the_plan_made_ahead_fails():
    planner, body, feet = _walked_planner(error_margin_gain=0.0)  # shifted views, as above
    state = planner.snapshot()
    rel = WORLD_HOLES - body
    seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 2.0)
    shifted = HolesObservation(seen.centres_x - 0.015, 2.0)
    # Made ahead: one plan for the map as carried, one for the map 15 mm nearer.
    ahead = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet - body)
    planner.restore(state)
    alternative = planner.plan(PERIOD, PERIOD - WIDTH, shifted, feet - body)
    planner.restore(state)
    assert not np.array_equal(alternative.offsets_m, ahead.offsets_m)
    # The photograph agrees with the carried map: the plan made ahead holds, first.
    taken = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet - body, hint=[ahead, alternative])
    npt.assert_array_equal(taken.offsets_m, ahead.offsets_m)
    assert taken.from_hint == 0
    # The photograph shows the field 15 mm nearer: the alternative holds and is taken as made.
    planner.restore(state)
    taken = planner.plan(PERIOD, PERIOD - WIDTH, shifted, feet - body, hint=[ahead, alternative])
    assert taken.from_hint == 1
    assert taken.step_length_m == alternative.step_length_m
    npt.assert_array_equal(taken.offsets_m, alternative.offsets_m)
    assert taken.margins_m.min() >= PlannerConfig().preferred_margin_m
    # An alternative with another turn than the plan made ahead (the stroke the robot has) is
    # not checked: the step is searched.
    planner.restore(state)
    turned = dataclasses.replace(alternative, turn_rad=alternative.turn_rad + 0.01)
    searched = planner.plan(PERIOD, PERIOD - WIDTH, shifted, feet - body, hint=[ahead, turned])
    assert searched.from_hint is None
    assert searched.margins_m.min() >= PlannerConfig().preferred_margin_m


class CurvedWalk(IdealWalk):
    """The ideal walk, a little nonlinear in the step (as the CPG's is); ``calls`` records
    each forecast's (step, offsets_to)."""

    def __init__(self, **limits):
        super().__init__(**limits)
        self.calls = []

    def predict(self, step, offsets_from, offsets_to):
        self.calls.append((step, tuple(np.round(offsets_to, 9))))
        moved, advance = ideal_touchdowns(step, offsets_from, offsets_to)
        return moved + 2.0 * (step - PERIOD) ** 2, advance


def test_trial_steps_come_from_the_phase_model_and_the_plan_is_forecast_exactly():
    curved = CurvedWalk()
    calls = curved.calls

    # Offsets that change by 3 mm a step at most: the step itself must move the feet.
    planner, body, feet = _walked_planner(curved, error_margin_gain=0.0)  # a shifted view
    planner.config = dataclasses.replace(planner.config, max_offset_change_m=0.003)
    held = tuple(np.round(planner.offsets, 9))
    # The photograph shows the field 12 mm on: the search tries other steps than the period.
    rel = WORLD_HOLES - body + 0.012
    seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 2.0)
    calls.clear()
    plan = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet - body)
    trials = {step for step, _ in calls
              if min(abs(step - PERIOD), abs(step - PERIOD - 0.005)) > 1e-9}
    assert trials, 'the search tried no step but the period'
    # The held stroke is forecast at the period (and for the shares, 5 mm on), never at a
    # trial step: there the model stands in; each trial's chosen offsets are forecast.
    held_at = [step for step, offsets in calls if offsets == held]
    assert all(abs(step - PERIOD) < 1e-9 or abs(step - PERIOD - 0.005) < 1e-9
               for step in held_at), held_at
    # The plan's touchdowns and margins are those of the exact forecast of its stroke.
    moved, _ = curved.predict(plan.step_length_m, np.array(held), plan.offsets_m)
    npt.assert_allclose(plan.touchdowns_x_m, feet - body + moved, atol=1e-12)
    lo, hi = planner._holes()
    npt.assert_allclose(plan.margins_m, hole_margins(plan.touchdowns_x_m, lo, hi, 0.01),
                        atol=1e-12)


def test_the_expected_view_is_the_next_photograph_of_a_walk_without_slip():
    planner, body, feet = _walked_planner()
    assert FootfallPlanner(PlannerConfig(), IdealWalk()).expected_view(PERIOD) is None
    expected = planner.expected_view(PERIOD)
    rel = WORLD_HOLES - body
    photograph = rel[(rel >= 0.2) & (rel <= 0.57)]
    # The carried map and the field continued at the period, across the last view.
    npt.assert_allclose(expected.centres_x, photograph, atol=1e-9)
    assert expected.heading_rad is None


def test_a_search_forecasts_only_the_trials_the_model_makes_best():
    curved = CurvedWalk()
    calls = curved.calls

    planner, body, feet = _walked_planner(curved, error_margin_gain=0.0)  # a shifted view
    # Asking more ground than any gap has: no trial passes, so every trial is tried.
    planner.config = dataclasses.replace(planner.config, preferred_margin_m=0.05,
                                         max_offset_change_m=0.003)
    held = tuple(np.round(planner.offsets, 9))
    rel = WORLD_HOLES - body + 0.012
    seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 2.0)
    calls.clear()
    plan = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet - body)
    forecast_trials = {step for step, offsets in calls if offsets != held}
    # Before, every trial's chosen offsets were forecast (max_step_trials of them); now only
    # those the model ranks best so far.
    assert 1 <= len(forecast_trials) < planner.config.max_step_trials / 2, forecast_trials
    moved, _ = curved.predict(plan.step_length_m, np.array(held), plan.offsets_m)
    npt.assert_allclose(plan.touchdowns_x_m, feet - body + moved, atol=1e-12)


def test_a_hole_between_the_carried_map_and_a_later_view_is_inferred():
    # Blind steps carry the map on; the next photograph's view begins two periods past the
    # last hole carried, so the hole between was seen by no photograph. It is continued from
    # the view at the period, and no foot is planned onto it.
    planner = FootfallPlanner(PlannerConfig(), IdealWalk())
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.0315, 3), FEET)
    feet = plan.touchdowns_x_m - plan.body_advance_m
    last = 0.0315 + 2 * PERIOD - plan.body_advance_m   # the farthest hole carried
    missing = last + PERIOD
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(missing + PERIOD, 3), feet)
    centres = 0.5 * (planner._map_lo + planner._map_hi)
    assert np.min(np.abs(centres - missing)) < 1e-9
    assert np.min(np.abs(np.diff(np.sort(centres)) - PERIOD)) < 1e-9
    assert hole_margins(plan.touchdowns_x_m, [missing - WIDTH / 2], [missing + WIDTH / 2],
                        0.01).min() > 0


def test_a_search_works_from_the_held_stroke_at_the_nearest_half_millimetre():
    # The plan made ahead and the plan after the photograph differ in period by the
    # estimate's noise; both work from the held stroke forecast at the same grid step (which
    # the CPG twin keeps between plans), moved by the phase model. The plan is exact.
    curved = CurvedWalk()
    calls = curved.calls

    planner, body, feet = _walked_planner(curved)
    held = tuple(np.round(planner.offsets, 9))
    rel = WORLD_HOLES - body + 0.004
    seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 2.0)
    calls.clear()
    plan = planner.plan(PERIOD + 0.0001, PERIOD + 0.0001 - WIDTH, seen, feet - body)
    held_at = {round(step, 9) for step, offsets in calls if offsets == held}
    assert round(PERIOD + 0.0001, 9) not in held_at
    assert round(PERIOD, 9) in held_at
    moved, _ = curved.predict(plan.step_length_m, np.array(held), plan.offsets_m)
    npt.assert_allclose(plan.touchdowns_x_m, feet - body + moved, atol=1e-12)


class EntryWalk(IdealWalk):
    """The walk from the ready posture: each leg steps twice, an offset moves both touchdowns
    (as the CPG's entry does), a little nonlinear in the step; ``calls`` records each
    forecast's (step, offsets_to)."""

    def __init__(self, **limits):
        super().__init__(**limits)
        self.calls = []

    def predict(self, step, offsets_from, offsets_to):
        self.calls.append((step, tuple(np.round(offsets_to, 9))))
        final, advance = ideal_touchdowns(step, offsets_from, offsets_to)
        final = final + 2.0 * (step - PERIOD) ** 2
        return final, advance, [(leg, final[leg] - step) for leg in range(6)]

    def forecast_margins(self, planner, plan):
        """The margins of the exact forecast of ``plan``'s stroke, both touchdowns of a leg."""
        final, _, earlier = self.predict(plan.step_length_m, np.zeros(6), plan.offsets_m)
        lo, hi = planner._holes()
        margins = hole_margins(FEET + final, lo, hi, 0.01)
        for leg, x in earlier:
            margins[leg] = min(margins[leg],
                               hole_margins(np.array([FEET[leg] + x]), lo, hi, 0.01)[0])
        return margins


def test_a_first_plan_forecasts_only_the_trials_the_model_makes_best():
    # The held stroke is forecast at each trial step, the chosen offsets only where the model
    # makes a trial the best so far; the plan's margins are exact.
    entry = EntryWalk()
    config = PlannerConfig(preferred_margin_m=0.05)  # no trial passes: all are tried
    planner = FootfallPlanner(config, entry)
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2315), FEET)
    held = {step for step, offsets in entry.calls if not any(offsets)}
    chosen = {step for step, offsets in entry.calls if any(offsets)}
    assert len(held) >= config.max_step_trials
    assert 1 <= len(chosen) < config.max_step_trials / 2, chosen
    npt.assert_allclose(plan.margins_m, entry.forecast_margins(planner, plan), atol=1e-12)


def test_a_first_plan_within_the_step_range_forecasts_the_held_stroke_on_the_grid_only():
    # With the CPG's step range known, the held stroke at a trial step is interpolated between
    # its forecasts at the neighbouring multiples of ENTRY_GRID_M: a few walks, not one per
    # trial. The plan returned is still the exact forecast of its own stroke.
    # The scores' grid forecast as the twin planner keeps it.
    entry = EntryWalk(step_range=(0.06, 0.19), forecasts_entry=True)
    config = PlannerConfig(preferred_margin_m=0.05)  # no trial passes: all are tried
    planner = FootfallPlanner(config, entry)
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2315), FEET)
    held = {round(step, 9) for step, offsets in entry.calls if not any(offsets)}
    # The period itself (the search's reference), and grid steps (the scores' and the
    # model's), never a trial step between them.
    on_grid = {round(k * ENTRY_GRID_M, 9) for k in range(11)} | {round(PERIOD, 9)}
    assert held <= on_grid, held - on_grid
    npt.assert_allclose(plan.margins_m, entry.forecast_margins(planner, plan), atol=1e-12)
    # Without the step range every trial's held stroke is forecast (these trials are off the
    # grid), and the plan is the same: the model ranks the trials alike.
    entry.calls.clear()
    entry.range_m = None
    exact = FootfallPlanner(config, entry).plan(
        PERIOD, PERIOD - WIDTH, holes_from(0.2315), FEET)
    forecast_held = {round(step, 9) for step, offsets in entry.calls if not any(offsets)}
    assert len(forecast_held - on_grid) > config.max_step_trials / 2
    assert exact.step_length_m == plan.step_length_m
    npt.assert_array_equal(exact.offsets_m, plan.offsets_m)


def test_blind_steps_carry_the_map_with_the_slip_the_photographs_showed():
    # The body advances 2 mm a step short of the prediction. Photographs show it (the map
    # drift); over blind steps the carried holes must move by that much less, or every blind
    # step puts the feet 2 mm further from where their plans had them.
    slip = 0.002
    planner, body, feet = _walked_planner(steps=8, slip=slip)
    assert planner.slip_bias_m == pytest.approx(slip, abs=2e-4)
    for _ in range(2):
        plan = planner.plan(PERIOD, PERIOD - WIDTH, None, feet - body, blind=True)
        feet, body = body + plan.touchdowns_x_m - slip, body + plan.body_advance_m - slip
    planner.advance_map(plan.body_advance_m, planner.slip_bias_m)  # carried to where it stands
    carried = 0.5 * (planner._map_lo + planner._map_hi)
    true = WORLD_HOLES - body
    nearest = true[np.argmin(np.abs(true[None, :] - carried[:, None]), axis=1)]
    npt.assert_allclose(carried, nearest, atol=3e-4)
    # The slip measured after blind steps is the slip, not what is left of it.
    rel = WORLD_HOLES - body
    planner.last_plan = None
    planner.plan(PERIOD, PERIOD - WIDTH,
                 HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], 20.0), feet - body)
    assert planner.slip_bias_m == pytest.approx(slip, abs=2e-4)


def _change_world(first, second):
    """Hole centres (m): 5 holes at ``first``, then 25 at ``second``, one of its own periods
    after the last (as the fake robot's world segments)."""
    near = 0.2215 + first * np.arange(5)
    return np.concatenate([near, near[-1] + second * np.arange(1, 26)])


def walk_change(planner, holes, steps):
    """Walk a world with a change of spacing, the period reported as perception reports it:
    the run of holes the feet meet next. Returns the true margins and the step lengths."""
    from hexfft_perception.fields import split_runs

    body, feet_world, true_margins, step_lengths = 0.0, FEET.copy(), [], []
    for k in range(steps):
        rel = holes - body
        seen = rel[(rel >= 0.2) & (rel <= 0.57)]
        period = split_runs(seen)[0].period_m
        plan = planner.plan(period, period - WIDTH, HolesObservation(seen, float(k)),
                            feet_world - body)
        feet_world = body + plan.touchdowns_x_m
        true_margins.append(hole_margins(feet_world, holes - WIDTH / 2, holes + WIDTH / 2,
                                         0.01))
        body += plan.body_advance_m
        step_lengths.append(plan.step_length_m)
    return np.array(true_margins), np.array(step_lengths)


def test_a_change_of_spacing_in_the_map_is_found_run_by_run():
    from hexfft_bringup.gait.hole_map import field_changes

    holes = _change_world(0.095, 0.12)
    assert field_changes(holes[:5]) is None
    assert field_changes(holes[5:] + np.array([0.0, 0.001, -0.001, 0.0, 0.001] * 5)) is None
    assert [round(run.period_m, 4) for run in field_changes(holes[2:9])] == [0.095, 0.12]


@pytest.mark.parametrize('first, second', [(0.095, 0.12), (0.12, 0.095)])
def test_a_change_of_spacing_is_crossed_on_a_search_along_the_landings(first, second):
    holes = _change_world(first, second)
    # Offsets of +-30 mm, +-20 mm where the pause can photograph.
    walk_kwargs = dict(photograph_window=0.02, offset_limits=(np.full(6, -0.03),
                                                              np.full(6, 0.03)),
                       step_range=(0.06, 0.153))
    # A step correction short of the periods' difference: the search along the landings
    # must take the steps between them.
    config = PlannerConfig(max_offset_m=0.03, max_step_correction_m=0.02)
    planner = FootfallPlanner(config, IdealWalk(**walk_kwargs))
    margins, steps = walk_change(planner, holes, 12)
    assert margins.min() >= config.preferred_margin_m - 1e-9
    # Steps between the two periods, beyond period +- max_step_correction_m of either.
    assert np.any(np.abs(steps - first) > config.max_step_correction_m + 1e-9) or \
        np.any(np.abs(steps - second) > config.max_step_correction_m + 1e-9)
    # The whole robot is on the second field at the end, walking its period.
    npt.assert_allclose(steps[-3:], second, atol=0.0025)


def test_across_a_change_the_expected_view_goes_on_at_the_far_period_and_is_searched_again():
    holes = _change_world(0.095, 0.12)
    planner = FootfallPlanner(PlannerConfig(), IdealWalk())
    seen = holes[(holes >= 0.2) & (holes <= 0.85)]
    plan = planner.plan(0.095, 0.055, HolesObservation(seen, 0.0), FEET)
    expected = planner.expected_view(0.095)
    centres = np.sort(expected.centres_x)
    # Beyond the last hole the map carries, the next photograph shows the 12 cm field.
    assert np.diff(centres)[-1] == pytest.approx(0.12, abs=1e-6)
    # A plan made ahead is not taken as it is across the change: the step is searched.
    feet = plan.touchdowns_x_m - plan.body_advance_m
    ahead = planner.snapshot()
    hint = planner.plan(0.095, 0.055, expected, feet)
    planner.restore(ahead)
    again = planner.plan(0.095, 0.055, expected, feet, hint=hint)
    assert again.from_hint is None


class ShrinkingReach(LatchedWalk):
    """As :class:`LatchedWalk`, with forward offset limits that shrink as the step lengthens
    (as the CPG's: a longer stroke leaves a leg less reach), 30 mm at 9.5 cm, 18.75 mm at 12
    cm."""

    def offset_limits(self, step_length):
        upper = np.full(6, 0.03) - 0.5 * (step_length - 0.095)
        return np.full(6, -0.03), np.maximum(upper, 0.0)


def test_a_step_that_lands_but_leaves_a_leg_no_ground_for_the_next_is_not_taken():
    # 12 cm holes. From this start the step search used to take a first step (0.1025 m) on
    # which every foot landed, but rf and rm then stood where no offset within their limits,
    # at any step length, reached solid ground: the robot stopped after the second step.
    # Each step now looks one step ahead, with the offset limits of that step's length.
    period = 0.12
    holes = 0.21 + period * np.arange(40)
    predictor = ShrinkingReach(shares=SHARES, step_range=(0.06, 0.15))
    config = PlannerConfig(max_offset_m=0.03)
    planner = FootfallPlanner(config, predictor)
    body, feet_world, lowest = 0.0, FEET.copy(), np.inf
    for k in range(6):
        rel = holes - body
        seen = HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], float(k))
        plan = planner.plan(period, period - WIDTH, seen, feet_world - body)
        predictor.previous = plan.step_length_m
        feet_world = body + plan.touchdowns_x_m
        lowest = min(lowest, hole_margins(feet_world, holes - WIDTH / 2, holes + WIDTH / 2,
                                          0.01).min())
        body += plan.body_advance_m
    assert lowest >= config.min_margin_m - 1e-9
