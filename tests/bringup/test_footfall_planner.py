"""Footfall planner: every next touchdown centred in a gap, refusal when impossible."""

import dataclasses

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.footfall_planner import (
    FootfallPlanner,
    HolesObservation,
    PlannerConfig,
    hole_margins,
)

PERIOD, WIDTH = 0.095, 0.04
# Feet at a tripod handover (lf, rm, lr just landed at the front of their stroke; rf, lm, rr
# at the back): x in base_footprint (m).
FEET = np.array([0.185, 0.135, -0.025, 0.025, -0.135, -0.185])


def ideal_predictor(step, offsets_from, offsets_to):
    """No-slip steady tripod: each foot lands one step ahead, shifted by its offset change."""
    return step + (np.asarray(offsets_to) - np.asarray(offsets_from)), step


def holes_from(first, count=4):
    return HolesObservation(centres_x=first + PERIOD * np.arange(count), stamp_s=0.0)


def test_hole_margins():
    npt.assert_allclose(hole_margins([0.0, 0.05, 0.1], [0.02], [0.06], 0.01),
                        [0.01, -0.02, 0.03])
    assert np.isinf(hole_margins([0.0], [], [], 0.01)).all()


def test_every_touchdown_is_centred_in_a_gap():
    planner = FootfallPlanner(PlannerConfig(), ideal_predictor)
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    gap_half = (PERIOD - WIDTH) / 2 - 0.01
    # Centred (or further from any hole, for feet still behind the field).
    assert np.all(plan.margins_m >= gap_half - 0.0006)
    npt.assert_allclose(plan.margins_m[:2], gap_half, atol=0.0006)
    assert plan.step_length_m == PERIOD
    # The mirrored front feet, half a step apart at the handover, now land in the same gap.
    assert abs(plan.touchdowns_x_m[0] - plan.touchdowns_x_m[1]) < 0.0015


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
    margins, steps = walk(FootfallPlanner(PlannerConfig(), ideal_predictor), 30,
                          lambda k: rng.normal(-0.002, 0.002, 6))
    assert margins.min() > 0.005
    # The shared part of the correction (the 2 mm backward slip bias) goes into the step.
    assert abs(np.mean(steps[5:]) - (PERIOD + 0.002)) < 0.001


def test_without_phase_correction_offsets_are_held_and_slip_accumulates():
    planner = FootfallPlanner(PlannerConfig(phase_correction=False), ideal_predictor)
    margins, steps = walk(planner, 20, lambda k: np.full(6, -0.002))
    assert np.all(steps == PERIOD)
    assert margins[0].min() > 0.014 and margins[-1].min() < 0


def test_refuses_when_the_offsets_cannot_reach_a_gap():
    planner = FootfallPlanner(PlannerConfig(max_offset_m=0.003, max_offset_change_m=0.003),
                              ideal_predictor)
    with pytest.raises(ValueError, match='no footfall with'):
        planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)


def test_bad_inputs_are_refused():
    planner = FootfallPlanner(PlannerConfig(), ideal_predictor)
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
    def limits(step):
        return np.full(6, -0.005), np.full(6, 0.005)

    def can_photograph(step, offsets):
        return bool(np.all(np.abs(offsets) <= 0.005 + 1e-9))

    planner = FootfallPlanner(PlannerConfig(max_blind_steps=2), ideal_predictor,
                              photograph_limits=limits, photograph_check=can_photograph)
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
    def limits(step):
        return np.full(6, -0.06), np.full(6, 0.06)

    planner = FootfallPlanner(PlannerConfig(), ideal_predictor, photograph_limits=limits,
                              photograph_check=lambda step, offsets: True)
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    assert plan.photograph_next
    assert plan.margins_m.min() > 0.01


def test_heading_is_held_and_rows_are_met_where_a_turned_robot_meets_them():
    turns = []
    config = PlannerConfig(max_turn_rad=np.radians(3.0))
    planner = FootfallPlanner(config, ideal_predictor, turn_hook=turns.append)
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
    square = FootfallPlanner(PlannerConfig(), ideal_predictor).plan(
        PERIOD, PERIOD - WIDTH, holes_from(first), FEET)
    npt.assert_allclose(plan.offsets_m, square.offsets_m, atol=1e-9)
    # Heading hold: turn back (clockwise), proportional plus the integral of one photograph.
    assert plan.turn_rad == pytest.approx(-(2.0 + 0.3) * heading)
    assert turns == [plan.turn_rad]
    big = HolesObservation(centres, 1.0, line_yaw_rad=np.pi / 2 - np.radians(5.0))
    assert planner.plan(PERIOD, PERIOD - WIDTH, big, FEET).turn_rad == pytest.approx(
        -np.radians(3.0))


def test_a_step_off_the_period_re_phases_every_foot_when_offsets_cannot():
    # Every next touchdown would land 25 mm past a hole centre: 5 mm of the foot over the
    # hole, and 3 mm of offset room cannot fix it; a 10 mm longer step moves them all clear.
    config = PlannerConfig(max_offset_m=0.003, max_offset_change_m=0.003)
    feet = 0.2215 + PERIOD * np.array([1, 1, 2, 2, 3, 3]) + 0.025 - PERIOD
    plan = FootfallPlanner(config, ideal_predictor).plan(PERIOD, PERIOD - WIDTH,
                                                         holes_from(0.2215), feet)
    assert plan.step_length_m == pytest.approx(PERIOD + 0.005, abs=1e-9) or \
        plan.step_length_m == pytest.approx(PERIOD + 0.01, abs=1e-9)
    assert plan.margins_m.min() >= config.min_margin_m
    with pytest.raises(ValueError, match='solid ground'):
        FootfallPlanner(dataclasses.replace(config, rephase_step_m=0.0), ideal_predictor).plan(
            PERIOD, PERIOD - WIDTH, holes_from(0.2215), feet)


def test_a_photograph_moves_the_carried_map_by_the_drift_it_shows():
    planner = FootfallPlanner(PlannerConfig(), ideal_predictor)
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

    def limits(step):
        return np.full(6, -0.003), np.full(6, 0.003)

    def can_photograph(step, offsets):
        return bool(np.all(np.abs(offsets) <= 0.003 + 1e-9))

    planner = FootfallPlanner(PlannerConfig(), ideal_predictor, photograph_limits=limits,
                              photograph_check=can_photograph)
    first = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.185, 6), feet)
    gap_half = (PERIOD - WIDTH) / 2 - 0.01
    assert first.photograph_next
    assert 0.035 < abs(first.step_length_m - PERIOD) <= PERIOD / 2
    # Within phase_tolerance_m (2 mm) of the centred landing, and the resolution.
    assert first.margins_m.min() >= gap_half - 0.0025 - 1e-9
    second = planner.plan(PERIOD, PERIOD - WIDTH, None,
                          first.touchdowns_x_m - first.body_advance_m)
    assert second.photograph_next
    assert second.step_length_m == pytest.approx(PERIOD, abs=0.0035)
    assert second.margins_m.min() >= gap_half - 0.0025 - 1e-9

    # Without phase seeking the same start cannot both land and photograph.
    config = PlannerConfig(phase_tolerance_m=0.0, rephase_step_m=0.0, max_blind_steps=0)
    with pytest.raises(ValueError, match='photograph'):
        FootfallPlanner(config, ideal_predictor, photograph_limits=limits,
                        photograph_check=can_photograph).plan(
            PERIOD, PERIOD - WIDTH, holes_from(0.185, 6), feet)


def test_a_touchdown_before_a_legs_last_one_must_find_ground_too():
    # The walk from the ready posture steps each leg twice: here lf's first touchdown, which
    # no offset moves, lands in the hole at 0.3065.
    def entry_predictor(step, offsets_from, offsets_to):
        final, advance = ideal_predictor(step, offsets_from, offsets_to)
        return final, advance, [(0, 0.3065 - FEET[0])]

    planner = FootfallPlanner(PlannerConfig(rephase_step_m=0.0, phase_tolerance_m=0.0),
                              entry_predictor)
    with pytest.raises(ValueError, match='lf'):
        planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2115), FEET)
    plan = FootfallPlanner(PlannerConfig(), ideal_predictor).plan(
        PERIOD, PERIOD - WIDTH, holes_from(0.2115), FEET)
    assert plan.margins_m.min() > 0.01


def test_holes_continued_backwards_stop_where_a_foot_stands():
    # The photograph sees holes from 0.2215 m on; the pattern continued backwards would put
    # holes at 0.1265 and 0.0315 m, but rf stands at 0.135 (in the first) on solid ground:
    # the field starts after it, so neither is kept.
    planner = FootfallPlanner(PlannerConfig(), ideal_predictor)
    planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    centres = 0.5 * (planner._map_lo + planner._map_hi)
    npt.assert_allclose(centres[:2], [0.2215, 0.2215 + PERIOD])
    # With every foot in a gap of the continued pattern, the holes behind stay (conservative).
    feet = 0.2215 - PERIOD / 2 + PERIOD * np.array([0, 0, -2, -2, -3, -4])
    planner = FootfallPlanner(PlannerConfig(), ideal_predictor)
    planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), feet)
    centres = 0.5 * (planner._map_lo + planner._map_hi)
    assert np.any(np.isclose(centres, 0.2215 - PERIOD)) and \
        np.any(np.isclose(centres, 0.2215 - 3 * PERIOD))
