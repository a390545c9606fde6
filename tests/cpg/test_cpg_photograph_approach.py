"""The unidirectional approach to the photograph posture (hexfft_cpg.posture): its last move
brings every joint to its target from one side, by more than the servos' play, from the ready
posture and from pauses alike."""

import dataclasses

import numpy as np
import pytest

from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import controller_config_from_file
from hexfft_cpg.kinematics import load_hexa_model
from hexfft_cpg.posture import BodyPose, PhotographPosture


@pytest.fixture(scope='module')
def shipped():
    return GaitController(load_hexa_model(), controller_config_from_file())


def _approach_commands(controller):
    """Commands (K, 6, 3) rad of the approach's last move, ticked into the posture."""
    cfg = controller.config
    controller.command('photograph')
    commands = []
    elapsed = 0.0
    while controller.state_name != 'photograph':
        q = controller.tick()
        elapsed += controller.dt
        if elapsed > cfg.photograph_time + 1e-9:
            commands.append(q)
    return np.array(commands)


@pytest.mark.parametrize('offsets', [None, (0.0,) * 6, (0.012, -0.015, 0.02, -0.02, 0.012, 0.0),
                                     (-0.02, 0.02, -0.02, 0.02, -0.02, 0.02)])
def test_every_joint_reaches_the_posture_from_one_fixed_side(shipped, offsets):
    twin = shipped._clone()
    if offsets is not None:
        twin._reset_to_pause(0.095, offsets)
    commands = _approach_commands(twin)
    cfg = twin.config
    assert len(commands) == round(cfg.photograph_approach_time / twin.dt)
    # The last command is the posture itself, and the first of the approach lies beyond it.
    np.testing.assert_array_equal(commands[-1], twin.photograph.joints_at(1.0))
    steps = np.diff(commands, axis=0)
    travel = commands[-1] - commands[0]
    side = np.sign(travel)
    # One way per joint, by more than backlash plus deadband (the shipped margin)...
    assert np.all(steps * side >= -1e-12)
    assert np.abs(travel).min() >= cfg.photograph_approach_min_travel - 0.002  # first tick
    # ...and from the same side whatever pose the posture is taken from: the body comes down
    # onto the posture (every femur and tibia from below) and turns back onto it (every coxa
    # from above).
    np.testing.assert_array_equal(side, np.sign(shipped.ready_photograph.approach_travel))
    assert np.all(side[:, 1:] > 0) and np.all(side[:, 0] < 0)


def test_without_an_approach_the_last_move_comes_from_where_the_pose_was(shipped):
    # The control for the test above: straight to the posture, joints arrive from sides that
    # depend on the pose the posture is taken from.
    config = dataclasses.replace(shipped.config, photograph_approach_time=0.0)
    controller = GaitController(shipped.model, config)
    sides = []
    for offsets in (None, (0.012, -0.015, 0.02, -0.02, 0.012, 0.0)):
        twin = controller._clone()
        if offsets is not None:
            twin._reset_to_pause(0.095, offsets)
        twin.command('photograph')
        q = [twin.tick() for _ in range(round(config.photograph_time / twin.dt))]
        sides.append(np.sign(q[-1] - q[-2]))
    assert not np.array_equal(sides[0], sides[1])


def test_an_approach_too_short_for_the_play_is_refused(shipped):
    model = shipped.model
    target = shipped.ready_photograph.target
    with pytest.raises(ValueError, match='backlash'):
        PhotographPosture(model, shipped.ready_q, target,
                          approach=BodyPose(pitch=0.0, height=0.0002), min_travel=0.015)
    config = dataclasses.replace(shipped.config, photograph_approach_dz=0.0001,
                                 photograph_approach_yaw=0.0)
    with pytest.raises(ValueError, match='raise the approach offsets'):
        GaitController(model, config)


def test_leaving_during_the_approach_finishes_it_then_returns_exactly(shipped):
    twin = shipped._clone()
    twin.command('photograph')
    ticks = round(twin.config.photograph_time / twin.dt) + 3  # into the approach
    for _ in range(ticks):
        twin.tick()
    assert twin.state_name == 'to_photograph'
    twin.command('stand')
    seen = []
    while twin.state_name != 'standing':
        twin.tick()
        seen.append(twin.state_name)
    assert 'photograph' in seen or 'from_photograph' in seen
    np.testing.assert_array_equal(twin.q, shipped.ready_q)
    # Reversed before the approach: back along the way in, to exactly the ready posture.
    twin.command('photograph')
    for _ in range(5):
        twin.tick()
    twin.command('stand')
    back = []
    while twin.state_name != 'standing':
        back.append(twin.tick())
    np.testing.assert_array_equal(back[-1], shipped.ready_q)
    assert np.abs(np.diff(np.array(back), axis=0)).max() < 0.06
