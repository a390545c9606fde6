"""Photograph posture from the paused handover: the shipped posture needs no step to ready.

Per-leg offsets (m) from which the shipped posture is feasible at step lengths 0.09-0.13 (each
leg's feasibility depends on its own foot only): lf and lr up to +0.0125, rf from -0.015, rr from
-0.005, lm and rm nearly the whole +-0.055; the other side of each is free (to the CPG's limits).
"""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import controller_config_from_file
from hexfft_cpg.kinematics import load_hexa_model
from hexfft_cpg.posture import BodyPose
from hexfft_cpg.touchdown_prediction import PausedState


@pytest.fixture(scope='module')
def shipped():
    model = load_hexa_model()
    return GaitController(model, controller_config_from_file())


@pytest.mark.parametrize('step_length', [0.09, 0.11, 0.13])
@pytest.mark.parametrize('offsets', [(0.0,) * 6, (0.012, -0.015, 0.02, -0.02, 0.012, 0.0),
                                     (-0.02, 0.02, -0.02, 0.02, -0.02, 0.02)])
def test_shipped_photograph_is_feasible_from_the_pause(shipped, step_length, offsets):
    twin = shipped._clone()
    twin._reset_to_pause(step_length, offsets)
    paused = twin.q.copy()
    twin.command('photograph')
    ticks = int(math.ceil(twin._entry_time() / twin.dt)) + 2  # with the approach
    q = np.array([twin.tick() for _ in range(ticks)])
    assert twin.state_name == 'photograph'
    assert twin.photograph_fallbacks == 0
    posture = twin.photograph
    # Same body (so camera) pose in base_footprint as the photograph from ready.
    assert posture.target == shipped.ready_photograph.target
    assert posture.slippage(q[-1], 1.0).max() <= 1e-9
    # The step starts in the posture (the body levels during it) within the joint limits.
    walking = twin._clone()
    walking.command('walk', 1)
    assert walking.state_name == 'walking' and walking.blend_fallbacks == 0
    # And hold returns to exactly the pause.
    twin.command('hold')
    back = []
    while twin.state_name != 'standing':
        back.append(twin.tick())
    assert np.array_equal(twin.q, paused)


def test_prediction_from_a_photographed_pause_is_unchanged(shipped):
    state = PausedState(0.11, (0.01, -0.01, 0.0, 0.0, 0.01, 0.02))
    twin = shipped._clone()
    twin._reset_to_pause(state.step_length, state.offsets)
    predicted = twin.predict_walk(state=state)
    twin.command('photograph')
    while twin.state_name != 'photograph':
        twin.tick()
    twin.command('walk', 1)
    assert twin.state_name == 'walking' and twin.blend_fallbacks == 0
    # Foot heights above the ground, with the body levelling from the posture during the step.
    posture, duration = twin.photograph, twin.config.photograph_time

    def heights(q, elapsed):
        fraction = 1.0 - posture.fraction(min(elapsed, duration), duration)
        return posture.pose_at(fraction).to_footprint(twin.model.forward_kinematics(q))[:, 2]

    touchdowns, ticks = [], 0
    feet = heights(twin.q, 0.0)
    while not (twin.state_name == 'standing' and twin.pose == 'paused'):
        ticks += 1
        new = heights(twin.tick(), ticks * twin.dt)
        for leg in np.flatnonzero((new < 1e-6) & (feet >= 1e-6)):
            touchdowns.append((int(leg), round(ticks * twin.dt, 6)))
        feet = new
    assert sorted(touchdowns) == sorted((t.leg, round(t.time_s, 6)) for t in predicted.touchdowns)
    assert len(touchdowns) == 6


def test_body_pose_with_roll_and_yaw_round_trips():
    pose = BodyPose(pitch=0.2, height=0.085, x=-0.02, y=0.01, roll=-0.08, yaw=-0.17)
    rotation = pose.rotation()
    npt.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    points = np.random.default_rng(0).normal(size=(6, 3))
    npt.assert_allclose(pose.to_body(pose.to_footprint(points)), points, atol=1e-12)
    level = BodyPose(pitch=0.0, height=0.08)
    assert level.blend(pose, 1.0) == pose
    assert level.blend(pose, 0.5).yaw == pytest.approx(-0.085)
    npt.assert_allclose(BodyPose(0.3, 0.08).rotation(),
                        BodyPose(0.3, 0.08, roll=1e-300).rotation(), atol=1e-12)


def test_hold_returns_from_the_photograph_to_the_pause_and_walks_on_from_there():
    from hexfft_cpg.controller import GaitController
    from hexfft_cpg.controller_config import ControllerConfig
    from hexfft_cpg.kinematics import load_hexa_model

    controller = GaitController(load_hexa_model(), ControllerConfig(
        photograph_pitch=np.radians(12.0), photograph_dx=-0.0175, photograph_dz=0.005,
        photograph_time=0.25))
    controller.command('walk', 1)
    while not (controller.state_name == 'standing' and controller.pose == 'paused'):
        controller.tick()
    paused = controller.q.copy()
    controller.command('photograph')
    for _ in range(40):
        controller.tick()
    assert controller.state_name == 'photograph'
    controller.command('hold')
    for _ in range(40):
        controller.tick()
    assert (controller.state_name, controller.pose) == ('standing', 'paused')
    np.testing.assert_allclose(controller.q, paused, atol=1e-12)
    steps = controller.step_count
    controller.command('walk', 1)
    for _ in range(150):
        controller.tick()
    assert controller.step_count == steps + 1


def test_a_pause_reached_with_a_turn_is_reset_with_it(shipped):
    # The pause's strokes were set with the turn the step walked: the legs outside the turn
    # stride further. A PausedState without the turn describes other leg poses.
    offsets, turn = (0.01, -0.01, 0.0, 0.0, 0.01, 0.02), np.radians(2.0)
    walker = shipped._clone()
    walker.set_stroke_request(0.11, offsets, turn)
    walker.command('walk', 1)
    for _ in range(1000):
        walker.tick()
        if walker.state_name == 'standing' and walker.pose == 'paused':
            break
    assert walker.pose == 'paused'
    with_turn, without = shipped._clone(), shipped._clone()
    with_turn._reset_to_pause(0.11, offsets, turn)
    without._reset_to_pause(0.11, offsets)
    npt.assert_allclose(with_turn.q, walker.q, atol=1e-9)
    assert np.abs(without.q - walker.q).max() > 1e-3
    # Predictions from the pause keep the walk's own turn.
    assert with_turn.turn_per_step == shipped.turn_per_step


def test_an_infeasible_posture_explains_itself_only_when_asked(monkeypatch):
    # The largest feasible pitch (a bisection) is for the message; a planner that only needs
    # to know whether asks without it, and gets the same answer.
    from hexfft_cpg import posture

    model = load_hexa_model()
    controller = GaitController(model, controller_config_from_file())
    steep = BodyPose(pitch=math.radians(60.0), height=model.standing_height)
    searches = []
    search = posture.max_feasible_pitch
    monkeypatch.setattr(posture, 'max_feasible_pitch',
                        lambda *a, **k: searches.append(1) or search(*a, **k))
    with pytest.raises(ValueError, match='infeasible') as quiet:
        posture.PhotographPosture(model, controller.ready_q, steep, explain=False)
    assert not searches and 'largest feasible pitch' not in str(quiet.value)
    with pytest.raises(ValueError, match='the largest feasible pitch at this height is'):
        posture.PhotographPosture(model, controller.ready_q, steep)
    assert searches == [1]
