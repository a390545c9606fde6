"""Footfall semantics for the planner: stroke offsets, pauses at the handover, prediction."""

import contextlib
import math

import numpy as np
import pytest

from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import ControllerConfig
from hexfft_cpg.kinematics import load_hexa_model
from hexfft_cpg.touchdown_prediction import PausedState

PERIOD = 0.095


@pytest.fixture(scope='module')
def model():
    return load_hexa_model()


@pytest.fixture(scope='module')
def controller(model):
    return GaitController(model, ControllerConfig(step_length=PERIOD))


def walk_until_paused(controller, steps):
    controller.command('walk', steps)
    out = []
    for _ in range(int((steps + 2) * 1.5 / controller.dt)):
        out.append(controller.tick())
        if controller.state_name == 'standing' and controller.pose == 'paused':
            return np.array(out)
    raise AssertionError('did not pause')


def fake_robot_walk(model, controller, steps):
    """Walk the fake robot (no noise, near-ideal servos); its footfalls are judged in world."""
    from hexfft_bringup.sim.fake_robot import FakeRobotConfig
    from hexfft_bringup.sim.simulation import build_simulation

    sim = build_simulation(noise=False, initial_q=controller.q, period_override_m=PERIOD,
                           robot_config=FakeRobotConfig(servo_time_constant_s=1e-4,
                                                        servo_slew_rate_rad_s=1e3))
    robot = sim.robot
    start_feet = robot.feet_world.copy()
    start_body = robot.body_position.copy()
    controller.command('walk', steps)
    for _ in range(int((steps + 2) * 1.5 / controller.dt)):
        robot.set_command(controller.tick())
        robot.advance(controller.dt)
        if controller.state_name == 'standing' and controller.pose == 'paused':
            break
    robot.advance(0.05)
    return robot, start_feet, start_body


def test_prediction_matches_the_fake_robot_walk(model):
    controller = GaitController(model, ControllerConfig(step_length=PERIOD))
    walk_until_paused(controller, 1)
    offsets = np.array([0.012, -0.01, 0.0, 0.02, -0.005, 0.0])
    controller.set_step_length(0.11)
    controller.set_stroke_offsets(offsets)
    prediction = controller.predict_walk()
    robot, start_feet, start_body = fake_robot_walk(model, controller, 1)
    footfalls = robot.footfalls
    measured = np.full(6, np.nan)
    for row in footfalls:
        leg = int(row[1])
        if np.isnan(measured[leg]):
            measured[leg] = row[2] - start_feet[leg, 0]
    np.testing.assert_allclose(measured, prediction.next_touchdowns, atol=5e-4)
    advance = robot.body_position[0] - start_body[0]
    assert abs(advance - prediction.body_advance) <= 5e-4
    # And the controller's own copy, ticked, agrees with itself exactly (determinism).
    again = controller.predict_walk(0.11, offsets)
    assert abs(again.body_advance - controller.predict_walk(0.11, offsets).body_advance) == 0


def test_constant_step_touchdowns_are_one_step_apart(controller):
    displacement, advance = controller.predict_next_touchdowns(
        PERIOD, np.zeros(6), state=PausedState(PERIOD))
    np.testing.assert_allclose(displacement, PERIOD, atol=1e-3)
    assert abs(advance - PERIOD) <= 1e-3
    # Successive steps of one walk: every leg's touchdowns are PERIOD apart.
    walk = controller.predict_walk(PERIOD, np.zeros(6), state=PausedState(PERIOD), steps=3)
    for leg in range(6):
        xs = [t.displacement[0] for t in walk.touchdowns if t.leg == leg]
        assert len(xs) == 3
        np.testing.assert_allclose(np.diff(xs), PERIOD, atol=1e-3)


@pytest.mark.parametrize('leg', range(6))
def test_an_offset_shifts_only_that_legs_touchdown(controller, leg):
    base, base_advance = controller.predict_next_touchdowns(
        PERIOD, np.zeros(6), state=PausedState(PERIOD))
    offsets = np.zeros(6)
    offsets[leg] = 0.02 if leg % 2 else -0.02
    moved, advance = controller.predict_next_touchdowns(PERIOD, offsets,
                                                        state=PausedState(PERIOD))
    expected = base.copy()
    expected[leg] += offsets[leg]
    np.testing.assert_allclose(moved, expected, atol=1e-3)
    assert abs(advance - base_advance) <= 1e-3


def test_walk_from_ready_is_predictable_and_enters_the_handover(model):
    controller = GaitController(model, ControllerConfig(step_length=PERIOD))
    offsets = np.array([0.01, -0.01, 0.0, 0.0, 0.0, 0.0])
    controller.set_stroke_offsets(offsets)
    prediction = controller.predict_walk(state='ready')
    # The controller is ready, so predicting from its own state gives the same walk.
    np.testing.assert_array_equal(prediction.next_touchdowns,
                                  controller.predict_walk().next_touchdowns)
    legs = [t.leg for t in prediction.touchdowns]
    # Entry: tripod A steps, then B, then the step: B lands, A lands.
    assert legs[:3] == [0, 3, 4] and sorted(legs[3:6]) == [1, 2, 5]
    assert sorted(legs[6:9]) == [1, 2, 5] and sorted(legs[9:]) == [0, 3, 4]
    # The entry does not move the body: the advance is one step.
    assert abs(prediction.body_advance - PERIOD) <= 1e-3
    # Mirrored legs lf/rf with opposite offsets: their first touchdowns differ accordingly.
    q = walk_until_paused(controller, 1)
    feet = model.forward_kinematics(q[-1])
    assert np.all(np.abs(feet[:, 2] - model.ground_z) < 1e-6)
    assert controller.status()['stance_offsets_m'] == pytest.approx(offsets.tolist())


def test_resume_from_pause_has_no_jump_and_feet_stay_put(model):
    controller = GaitController(model, ControllerConfig(step_length=PERIOD))
    first = walk_until_paused(controller, 2)
    paused = controller.q.copy()
    held = np.array([controller.tick() for _ in range(30)])
    assert np.all(held == paused)
    controller.set_stroke_offsets([0.02, -0.02, 0.01, -0.01, 0.0, 0.03])
    second = walk_until_paused(controller, 1)
    seam = np.concatenate([first[-5:], held, second])
    steady = np.abs(np.diff(first[-100:], axis=0)).max()
    assert np.abs(np.diff(seam, axis=0)).max() <= 1.25 * steady
    # Stance feet do not move on the ground when the offsets change: during the step, a foot
    # on the ground at both ends of a tick moves only as the body does (the same x velocity
    # for all stance feet of a tripod up to the geometry's non-rigidity, no jump).
    feet = model.forward_kinematics(second)
    assert np.abs(np.diff(feet[..., 0], axis=0)).max() < 0.01


def test_photograph_from_the_pause_keeps_feet_and_returns_exactly(model):
    # A pitch the handover pose can take, over a slow 1 s transition (100 ticks); the body
    # returns to the pause before it walks.
    controller = GaitController(model, ControllerConfig(step_length=PERIOD,
                                                        photograph_pitch=math.radians(8.0),
                                                        photograph_time=1.0,
                                                        walk_from_photograph=False))
    walk_until_paused(controller, 1)
    paused = controller.q.copy()
    controller.command('photograph')
    q = np.array([controller.tick() for _ in range(125)])  # 1 s, and the 0.12 s approach
    assert controller.state_name == 'photograph'
    posture = controller.photograph
    slip = max(posture.slippage(qk, pose=posture.entry_pose_at(s)).max() for qk, s in
               zip(q[:100], [posture.fraction((k + 1) * controller.dt, 1.0) for k in range(100)],
                   strict=True))
    assert slip <= 1e-3
    controller.command('walk', 1)
    back = []
    while controller.state_name != 'walking':
        back.append(controller.tick())
    assert np.array_equal(back[-1], paused)
    walk_until_paused(controller, 1)
    assert controller.step_count == 2


@contextlib.contextmanager
def _unreachable_poses(model, monkeypatch):
    """Within the block every inverse-kinematics solution reports its feet unreachable;
    yields the list of calls made."""
    original = type(model).inverse_kinematics
    calls = []

    def failing(self, feet):
        calls.append(1)
        solution = original(self, feet)
        return type(solution)(q=solution.q, reachable=np.zeros_like(solution.reachable),
                              within_limits=solution.within_limits)

    with monkeypatch.context() as patch:
        patch.setattr(type(model), 'inverse_kinematics', failing)
        yield calls


def _world_feet(controller, q, fraction):
    """Feet (6, 3) in the pause's footprint for joints ``q`` with the body ``fraction`` of
    the way to the photograph posture."""
    posture = controller.photograph
    return posture.pose_at(fraction).to_footprint(controller.model.forward_kinematics(q))


def test_walk_from_the_photograph_posture_keeps_the_feet_paths_of_a_walk_from_the_pause(model):
    config = ControllerConfig(step_length=PERIOD, photograph_pitch=math.radians(8.0),
                              photograph_time=0.25)
    level = GaitController(model, config)
    walk_until_paused(level, 1)
    pitched = GaitController(model, config)
    walk_until_paused(pitched, 1)
    pitched.command('photograph')
    while pitched.state_name != 'photograph':
        pitched.tick()
    in_posture = pitched.tick()
    level.command('walk', 1)
    pitched.command('walk', 1)
    assert pitched.state_name == 'walking'  # no return to the pause first
    ticks = int(round(config.photograph_time / pitched.dt))
    for k in range(ticks + 5):
        cuts = level.rate_limit_count, pitched.rate_limit_count
        q_level, q_pitched = level.tick(), pitched.tick()
        if k == 0:  # the first command is a small move from the posture, not a jump
            assert np.abs(q_pitched - in_posture).max() < 0.05
        elapsed = min((k + 1) * pitched.dt, config.photograph_time)
        fraction = 1.0 - pitched.photograph.fraction(elapsed, config.photograph_time)
        # Exact, but where the servo speed cut a command of either (a swing foot's lift,
        # rounded off within millimetres).
        # Exact where the servo speed cut no command of either; where it did, exact for the
        # feet on the ground, and a swing foot stays off the ground (the pitched start lifts
        # faster than the servos follow, so the cut lowers its lift more than the level's).
        limited = (level.rate_limit_count, pitched.rate_limit_count) != cuts
        feet_pitched = _world_feet(pitched, q_pitched, fraction)
        feet_level = _world_feet(level, q_level, 0.0)
        on_ground = np.abs(feet_level[:, 2]) < 1e-9
        np.testing.assert_allclose(feet_pitched[on_ground], feet_level[on_ground], atol=1e-9)
        if limited:
            assert np.all(feet_pitched[~on_ground, 2] > 0.0)
        else:
            np.testing.assert_allclose(feet_pitched, feet_level, atol=1e-9)
    # Level again: the walk goes on exactly as the one from the pause.
    np.testing.assert_array_equal(q_pitched, q_level)
    assert pitched.status()['blend_fallbacks'] == 0
    walk_until_paused(pitched, 1)
    walk_until_paused(level, 1)
    np.testing.assert_array_equal(pitched.q, level.q)


def test_walk_from_the_photograph_posture_returns_first_where_the_blend_leaves_the_limits(
        model, monkeypatch):
    controller = GaitController(model, ControllerConfig(step_length=PERIOD,
                                                        photograph_pitch=math.radians(8.0)))
    walk_until_paused(controller, 1)
    controller.command('photograph')
    while controller.state_name != 'photograph':
        controller.tick()
    # Make every blended pose look infeasible: the check on the copy must refuse the blend.
    with _unreachable_poses(model, monkeypatch) as calls:
        controller.command('walk', 1)
    assert calls and controller.state_name == 'from_photograph'
    assert controller.status()['blend_fallbacks'] == 1
    walk_until_paused(controller, 1)
    assert controller.step_count == 2
    # One refused blend does not refuse the next: this photograph's walk blends again.
    controller.command('photograph')
    while controller.state_name != 'photograph':
        controller.tick()
    controller.command('walk', 1)
    assert controller.state_name == 'walking', controller.state_name
    assert controller.status()['blend_fallbacks'] == 1
    walk_until_paused(controller, 1)
    assert controller.step_count == 3


def test_photograph_fallback_steps_to_ready_when_the_pause_cannot_pitch(model):
    # 25 degrees nose-down, body 15 mm back: in reach from the ready posture, out of reach of a
    # rear leg at the back of its stroke. (So steep, the approach moves a middle femur too
    # little to take up the play: without one here, it is the fallback under test.)
    controller = GaitController(model, ControllerConfig(step_length=PERIOD,
                                                        photograph_pitch=math.radians(25.0),
                                                        photograph_dz=0.0, photograph_dx=-0.015,
                                                        photograph_approach_time=0.0))
    walk_until_paused(controller, 1)
    controller.command('photograph')
    for _ in range(200):
        controller.tick()
    assert controller.state_name == 'photograph'
    assert controller.status()['photograph_fallbacks'] == 1
    walk_until_paused(controller, 1)  # back down, entry into the handover, one step
    assert controller.step_count == 2


def test_bad_offsets_are_refused_naming_the_leg(controller):
    before = controller.stroke_offsets.copy()
    limit = controller.config.max_stroke_offset
    with pytest.raises(ValueError, match='lm'):
        controller.set_stroke_offsets([0, 0, limit + 0.005, 0, 0, 0])
    with pytest.raises(ValueError, match='rr'):
        controller.set_stroke_offsets([0, 0, 0, 0, 0, math.nan])
    with pytest.raises(ValueError, match='6 values'):
        controller.set_stroke_offsets([0.0, 0.0])
    with pytest.raises(ValueError, match='infeasible'):
        GaitController(controller.model, ControllerConfig(
            step_length=0.15, max_stroke_offset=0.1)).set_stroke_offsets([0.08] * 6)
    np.testing.assert_array_equal(controller.stroke_offsets, before)


def test_step_length_solve_is_closed_form(controller):
    for length in (0.06, 0.1, 0.18):
        a = controller.kinematics.amplitude_for(length)
        np.testing.assert_allclose(controller.kinematics.step_length_of(a), length, atol=1e-12)


@pytest.mark.parametrize('start', ['ready', PausedState(0.11, (0.01, -0.01, 0.0, 0.005, -0.005,
                                                                0.0), 0.004)])
def test_predictions_share_the_oscillator_memo_and_equal_a_ticked_walk(model, start):
    # Predictions memoise the autonomous network's steps; the answer is bit for bit that of a
    # copy ticked without the memo, and the live controller keeps none.
    live = GaitController(model, ControllerConfig(step_length=PERIOD))
    live.set_turn(0.004)
    offsets = np.array([0.004, -0.006, 0.002, 0.0, -0.003, 0.005])
    first = live.predict_walk(0.1, offsets, start)
    assert live._network_memo is None and len(live._twin_network_memo) > 50
    again = live.predict_walk(0.102, offsets, start)  # another stroke, the same oscillators
    live._twin_network_memo = None  # copies now tick without a memo
    for answer, step in ((first, 0.1), (again, 0.102)):
        live._prediction_cache.clear()
        plain = live.predict_walk(step, offsets, start)
        np.testing.assert_array_equal(answer.next_touchdowns, plain.next_touchdowns)
        assert answer.body_advance == plain.body_advance
        assert [(t.leg, t.time_s) for t in answer.touchdowns] == \
            [(t.leg, t.time_s) for t in plain.touchdowns]


def _infeasible_blend_answer(controller, model, monkeypatch):
    """Check ahead, with every blended pose made to look infeasible, and record the answer."""
    key, twin = controller.walk_from_photograph_check()
    with _unreachable_poses(model, monkeypatch):
        feasible = GaitController.blend_feasible(twin)
    controller.record_walk_from_photograph(key, feasible)
    return feasible


def test_walk_from_the_photograph_posture_uses_the_check_made_ahead_for_its_stroke(
        model, monkeypatch):
    controller = GaitController(model, ControllerConfig(step_length=PERIOD,
                                                        photograph_pitch=math.radians(8.0)))
    assert controller.walk_from_photograph_check() is None  # standing ready: no blend
    walk_until_paused(controller, 1)
    controller.command('photograph')
    while controller.state_name != 'photograph':
        assert controller.walk_from_photograph_check() is None  # not there yet
        controller.tick()
    # The answer made ahead decides (here a refusal the walk itself would not make).
    assert _infeasible_blend_answer(controller, model, monkeypatch) is False
    controller.command('walk', 1)
    assert controller.state_name == 'from_photograph'
    assert controller.status()['blend_fallbacks'] == 1
    walk_until_paused(controller, 1)
    # A stroke requested after the check makes it stale: the walk checks again, and blends.
    controller.command('photograph')
    while controller.state_name != 'photograph':
        controller.tick()
    assert _infeasible_blend_answer(controller, model, monkeypatch) is False
    controller.set_stroke_offsets(np.full(6, 0.002))
    controller.command('walk', 1)
    assert controller.state_name == 'walking'
    walk_until_paused(controller, 1)
    # An answer for an earlier photograph posture does not carry over to the next one.
    controller.command('photograph')
    while controller.state_name != 'photograph':
        controller.tick()
    key, twin = controller.walk_from_photograph_check()
    assert GaitController.blend_feasible(twin) is True
    controller.command('hold')
    while controller.state_name != 'standing':
        controller.tick()
    controller.command('photograph')
    while controller.state_name != 'photograph':
        controller.tick()
    controller.record_walk_from_photograph(key, False)
    controller.command('walk', 1)
    assert controller.state_name == 'walking'
    assert controller.status()['blend_fallbacks'] == 1
