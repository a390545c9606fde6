"""TwinPlanner.warm_up: the first step's entry forecasts made ahead (the shipped offset-limits
table carries them; without it the planning process makes them while the robot starts), so the
first photograph's plan waits for fewer simulated walks."""

import numpy as np
import numpy.testing as npt

from hexfft_bringup.gait.hole_map import HolesObservation
from hexfft_bringup.gait.step_planning import _last_touchdowns, build_planner, build_twin
from hexfft_bringup.gait.touchdown_predictor import ENTRY_GRID_M
from hexfft_bringup.tools.planning_loop import gait_manager_parameters
from hexfft_cpg.controller import GaitController

PERIOD, WIDTH = 0.095, 0.04


def _first_plan(warm, monkeypatch):
    params = gait_manager_parameters()
    twin = build_twin(params)
    planner = build_planner(params, twin)
    steps = twin.step_range  # the shipped table carries one forecast per ENTRY_GRID_M of step
    assert len(planner._entry_cache) == int(steps.maximum / ENTRY_GRID_M) - int(
        np.ceil(steps.minimum / ENTRY_GRID_M)) + 1 >= 5
    planner._entry_cache.clear()  # as without the table
    if warm:
        planner.warm_up()
    walks = []
    simulate = GaitController._simulate_walk

    def counted(self, steps):
        walks.append(steps)
        return simulate(self, steps)

    monkeypatch.setattr(GaitController, '_simulate_walk', counted)
    planner.set_joints(twin.ready_q)
    # The field's first hole 0.27 m ahead of base_footprint, as the photograph shows it.
    holes = HolesObservation(centres_x=0.27 + PERIOD * np.arange(4), stamp_s=0.0)
    plan = planner.plan(PERIOD, PERIOD - WIDTH, holes)
    monkeypatch.undo()
    return planner, twin, plan, len(walks)


def test_warm_up_makes_the_entry_forecasts_and_the_first_plan_uses_them(monkeypatch):
    warm, twin, warm_plan, warm_walks = _first_plan(True, monkeypatch)
    steps = twin.step_range
    lattice = [round(k * ENTRY_GRID_M, 6) for k in range(int(np.ceil(steps.minimum /
                                                                     ENTRY_GRID_M)),
                                                        int(steps.maximum / ENTRY_GRID_M) + 1)]
    assert sorted(warm._entry_cache) == lattice
    # Each is the walk from the ready posture with zero offsets and no turn.
    direct = twin.predict_walk(lattice[2], np.zeros(6), 'ready', steps=1)
    npt.assert_allclose(warm._entry_cache[lattice[2]], _last_touchdowns(direct)[0])
    cold, _, cold_plan, cold_walks = _first_plan(False, monkeypatch)
    # The same first plan; the cold planner simulated the entry walks it needed on the way.
    assert cold_plan.step_length_m == warm_plan.step_length_m
    npt.assert_array_equal(cold_plan.offsets_m, warm_plan.offsets_m)
    used = len(cold._entry_cache)
    assert used >= 4
    assert cold_walks - warm_walks == used


def test_a_pause_photograph_check_is_made_once_per_stroke(monkeypatch):
    # A search asks whether a trial's pause can photograph on the model, then again for the
    # trial it forecasts: the CPG's check runs once.
    params = gait_manager_parameters()
    twin = build_twin(params)
    planner = build_planner(params, twin)
    checks = []
    check = GaitController.check_photograph_from_pause

    def counted(self, step_length, offsets, **kwargs):
        checks.append(step_length)
        return check(self, step_length, offsets, **kwargs)

    monkeypatch.setattr(GaitController, 'check_photograph_from_pause', counted)
    offsets = np.array([0.01, -0.01, 0.0, 0.005, -0.005, 0.0])
    answers = [planner.can_photograph(0.1, offsets) for _ in range(3)]
    assert answers == [answers[0]] * 3 and len(checks) == 1
    twin.set_turn(0.01)  # another turn is another stroke
    planner.can_photograph(0.1, offsets)
    assert len(checks) == 2


def test_the_settle_time_waits_for_the_configured_servo_model():
    from hexfft_bringup.gait.step_planning import SERVO_SETTLE_TIME_CONSTANTS, manager_config

    params = gait_manager_parameters(overrides={'twin_servo_time_constant_s': 0.0})
    assert manager_config(params, build_twin(params)).settle_time_s == params['settle_time_s']
    params = gait_manager_parameters(overrides={'twin_servo_time_constant_s': 0.1,
                                                'twin_servo_slew_rate_rad_s': 4.0})
    config = manager_config(params, build_twin(params))
    npt.assert_allclose(config.settle_time_s,
                        params['settle_time_s'] + SERVO_SETTLE_TIME_CONSTANTS * 0.1)
