"""The robot's own odometry error estimate (photographed against carried holes) and the margins,
blind steps and refusals that follow from it."""

import dataclasses

import numpy as np
import pytest
from test_footfall_planner import FEET, PERIOD, WIDTH, WORLD_HOLES, IdealWalk

from hexfft_bringup.gait.error_estimate import OdometryError
from hexfft_bringup.gait.footfall_planner import FootfallPlanner
from hexfft_bringup.gait.hole_map import (
    SCALE_MISMATCH_M,
    HolesObservation,
    hole_margins,
    scale_mismatch,
)
from hexfft_bringup.gait.planner_config import PlannerConfig


def test_the_estimate_is_the_largest_recent_discrepancy_per_step():
    error = OdometryError(window=3)
    assert error.per_step_m() == 0.0 and error.count == 0
    error = error.observed(0.002, 1).observed(-0.006, 2).observed(0.001, 1)
    # -6 mm over two steps is 3 mm a step, the largest of the three.
    assert error.per_step_m() == pytest.approx(0.003)
    assert error.last_m == pytest.approx(0.001)
    assert error.uncertainty_m(2) == pytest.approx(0.006)
    # About a correction of 1 mm a step: the largest deviation from it is 4 mm a step.
    assert error.per_step_m(0.001) == pytest.approx(0.004)
    # The window forgets the oldest: the 3 mm/step photograph goes after three more.
    for _ in range(3):
        error = error.observed(0.0005, 1)
    assert error.per_step_m() == pytest.approx(0.0005) and error.count == 3
    # A photograph repeated in the same pause counts as one step (perception's own error).
    assert OdometryError().observed(0.001, 0).per_step_m() == pytest.approx(0.001)
    # A lower quantile ignores a single outlier.
    spread = OdometryError(window=10, quantile=0.5)
    for value in (0.001,) * 9 + (0.02,):
        spread = spread.observed(value, 1)
    assert spread.per_step_m() == pytest.approx(0.001)


def test_bad_values_are_refused():
    with pytest.raises(ValueError, match='window'):
        OdometryError(window=0)
    with pytest.raises(ValueError, match='quantile'):
        OdometryError(quantile=0.0)
    with pytest.raises(ValueError, match='finite'):
        OdometryError().observed(float('nan'), 1)
    with pytest.raises(ValueError, match='steps'):
        OdometryError().observed(0.0, -1)
    with pytest.raises(ValueError, match='error_window'):
        PlannerConfig(error_window=0)
    with pytest.raises(ValueError, match='blind_error_limit_m'):
        PlannerConfig(blind_error_limit_m=-0.001)


def walk(config, steps, advance_error, photograph_window=None, scatter=None):
    """Walk a world of fixed holes whose body advances ``advance_error(k)`` (m) less than the
    twin predicts (the feet too). The planner sees only its photographs (the true holes in
    the view, relative to the true body) and its own predictions. Returns the planner, the
    true margins of every touchdown (steps, 6) and the plans."""
    planner = FootfallPlanner(config, IdealWalk(photograph_window=photograph_window))
    body, feet, margins, plans = 0.0, FEET.copy(), [], []
    blind = False
    for k in range(steps):
        rel = WORLD_HOLES - body
        seen = None if blind else HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], float(k))
        plan = planner.plan(PERIOD, PERIOD - WIDTH, seen, feet - body, blind=blind)
        short = advance_error(k)
        feet = body + plan.touchdowns_x_m - short
        body += plan.body_advance_m - short
        margins.append(hole_margins(feet, WORLD_HOLES - WIDTH / 2, WORLD_HOLES + WIDTH / 2,
                                    config.foot_radius_m))
        plans.append(plan)
        blind = not plan.photograph_next
    return planner, np.array(margins), plans


def alternating(size):
    """A body advance error the slip bias cannot take out: +size, -size, ... (m)."""
    return lambda k: size if k % 2 else -size


def test_a_photograph_measures_what_odometry_got_wrong_and_the_margins_grow_by_it():
    planner, _, plans = walk(PlannerConfig(), 10, alternating(0.0015))
    # Alternating +-1.5 mm, which the slip bias (the median) cannot follow: the photographs
    # find the holes up to 3 mm from where the carried map put them.
    error = planner.odometry_error.per_step_m(planner.slip_bias_m)
    assert planner.odometry_error.count == 8  # the window
    assert 0.0015 <= error <= 0.0031
    assert planner.error_per_step_m == pytest.approx(error)
    # Each plan after the first photograph carries that uncertainty into its margins.
    assert plans[0].uncertainty_m == 0.0
    assert plans[-1].uncertainty_m == pytest.approx(error)
    # Gain 0: measured the same, the margins ignore it.
    unaware, _, plans = walk(PlannerConfig(error_margin_gain=0.0), 10, alternating(0.0015))
    assert unaware.odometry_error.per_step_m(unaware.slip_bias_m) == pytest.approx(error)
    assert plans[-1].uncertainty_m == 0.0


def test_a_steady_shortfall_the_slip_correction_takes_out_does_not_count():
    # The body advances 3 mm a step short, every step: the photographs show it, the slip
    # correction takes it out, and what is left to fear is what the correction misses.
    planner, margins, plans = walk(PlannerConfig(), 10, lambda k: 0.003)
    assert planner.slip_bias_m == pytest.approx(0.003, abs=1e-4)
    assert planner.odometry_error.per_step_m() == pytest.approx(0.003, abs=1e-4)
    assert planner.error_per_step_m < 3e-4
    assert margins.min() > 0.004


def test_the_planned_margins_are_reduced_by_the_measured_error():
    # The same map and feet, planned with and without the estimate: the holes are grown by
    # it, so the predicted margins of a leg that lands near a hole edge shrink by that much.
    planner, _, _ = walk(PlannerConfig(), 6, alternating(0.0015))
    feet = FEET.copy()
    grown = planner.error_per_step_m
    assert grown > 0
    state = planner.snapshot()
    aware = planner._evaluate(PERIOD, np.zeros(6), feet + PERIOD, PERIOD)
    planner.restore(state)
    planner.config = dataclasses.replace(planner.config, error_margin_gain=0.0)
    plain = planner._evaluate(PERIOD, np.zeros(6), feet + PERIOD, PERIOD)
    finite = np.isfinite(plain.margins_m)
    assert finite.any()
    np.testing.assert_allclose(plain.margins_m[finite] - aware.margins_m[finite],
                               grown, atol=1e-9)


def test_a_large_error_photographs_at_every_pause_instead_of_walking_blind():
    # Narrow photograph windows need a blind step after the first (test_footfall_planner);
    # with an odometry error of 4 mm a step measured, a blind step's touchdowns would carry
    # 8 mm, more than blind_error_limit_m: the planner says so instead of walking blind.
    config = PlannerConfig(max_blind_steps=2)
    first = FootfallPlanner(config, IdealWalk(photograph_window=0.005)).plan(
        PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    assert not first.photograph_next
    planner = FootfallPlanner(config, IdealWalk(photograph_window=0.005))
    planner._odometry_error = OdometryError().observed(0.004, 1)
    with pytest.raises(ValueError, match=r'odometry error would carry 8\.0 mm into a blind step'):
        planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET)
    # Within the limit the same error still allows it.
    planner = FootfallPlanner(dataclasses.replace(config, blind_error_limit_m=0.01),
                              IdealWalk(photograph_window=0.005))
    planner._odometry_error = OdometryError().observed(0.004, 1)
    assert not planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.2215), FEET).photograph_next


def holes_from(first, count=4):
    return HolesObservation(centres_x=first + PERIOD * np.arange(count), stamp_s=0.0)


def test_an_error_beyond_the_margins_stops_before_a_foot_lands_in_a_hole():
    # Advance errors of +-20 mm a step: the margins (16 mm aimed for, 4 mm least) cannot take
    # them. Unaware of its error the planner walks on and a foot lands in a hole; with the
    # estimate it refuses first, saying how large the error it measured is.
    _, margins, _ = walk(PlannerConfig(error_margin_gain=0.0), 12, alternating(0.02))
    assert margins.min() < 0
    with pytest.raises(ValueError, match='measured odometry error, [0-9.]+ mm per step'):
        walk(PlannerConfig(), 12, alternating(0.02))


def test_the_walk_stops_safely_where_the_unaware_planner_steps_in_a_hole():
    # Walk step by step and record the true margins of the steps actually taken before the
    # refusal. The first step's error comes before any photograph could show it (it lands
    # 4 mm in); once a photograph has measured it the planner stops, where the unaware one
    # walks on into the holes.
    _, unaware, _ = walk(PlannerConfig(error_margin_gain=0.0), 12, alternating(0.02))
    assert unaware[1:].min() < 0
    config = PlannerConfig()
    planner = FootfallPlanner(config, IdealWalk())
    body, feet, landed = 0.0, FEET.copy(), []
    error = alternating(0.02)
    with pytest.raises(ValueError):
        for k in range(12):
            rel = WORLD_HOLES - body
            plan = planner.plan(PERIOD, PERIOD - WIDTH,
                                HolesObservation(rel[(rel >= 0.2) & (rel <= 0.57)], float(k)),
                                feet - body)
            feet = body + plan.touchdowns_x_m - error(k)
            body += plan.body_advance_m - error(k)
            landed.append(hole_margins(feet, WORLD_HOLES - WIDTH / 2, WORLD_HOLES + WIDTH / 2,
                                       config.foot_radius_m).min())
    # Aware, it refuses at the first plan after the photograph that measured the error.
    assert len(landed) == 1


def test_the_plan_log_line_says_how_far_the_holes_were_grown():
    from hexfft_bringup.gait.step_planning import describe_plan

    _, _, plans = walk(PlannerConfig(), 3, alternating(0.0015))
    assert 'measured odometry error' not in describe_plan(plans[0], 0.0)
    line = describe_plan(dataclasses.replace(plans[-1], uncertainty_m=0.003), 0.0)
    assert 'holes grown 3.0 mm by the measured odometry error' in line


def test_scale_mismatch_is_the_shift_difference_across_the_matched_holes():
    carried = 0.4 + PERIOD * np.arange(3)
    # A common shift (the body walked short) is no mismatch.
    assert scale_mismatch(carried, carried + 0.003) == pytest.approx(0.0, abs=1e-12)
    # Seen 3 % nearer with the distance from 0.2 m: the far hole 5.7 mm more than the near.
    seen = 0.2 + 0.97 * (carried - 0.2)
    assert scale_mismatch(carried, seen) == pytest.approx(-0.03 * 2 * PERIOD)
    assert scale_mismatch(carried[:1], seen[:1]) == 0.0
    assert scale_mismatch([0.4, 0.4], [0.41, 0.42]) == 0.0


def test_a_photograph_scaled_against_the_map_is_not_an_odometry_error():
    def second(scale):
        planner = FootfallPlanner(PlannerConfig(), IdealWalk())
        plan = planner.plan(PERIOD, PERIOD - WIDTH, holes_from(0.0315, 6), FEET)
        feet = plan.touchdowns_x_m - plan.body_advance_m
        # The body walked as predicted; the camera reads the holes nearer with the distance
        # from 0.2 m (tilted off its calibration, as a body on four feet of six does).
        true = 0.0315 - plan.body_advance_m + PERIOD * np.arange(6)
        view = true[(true > 0.3) & (true < 0.6)]
        seen = HolesObservation(centres_x=0.2 + scale * (view - 0.2), stamp_s=1.0)
        planner.plan(PERIOD, PERIOD - WIDTH, seen, feet)
        return planner, true

    # 3 %: 5.7 mm across two periods, the holes 3-12 mm nearer. The median shift would move
    # the carried map by 6 mm and count it as the robot's own error.
    planner, true = second(0.97)
    assert planner.scale_mismatches == 1
    assert planner.map_drift_m == 0.0
    assert planner.odometry_error.count == 0
    centres = 0.5 * (planner._map_lo + planner._map_hi)
    behind = true[true < 0.3]
    assert behind.size and all(np.min(np.abs(centres - c)) < 1e-9 for c in behind)
    # Within the centres' noise it is odometry as before: the map moves by the median shift.
    planner, _ = second(1.0 + 0.5 * SCALE_MISMATCH_M / (2 * PERIOD))
    assert planner.scale_mismatches == 0
    assert planner.odometry_error.count == 1
    assert planner.map_drift_m != 0.0
