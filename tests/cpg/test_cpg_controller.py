"""Gait controller: joint mapping, step length accuracy, transitions, clamping, photograph."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import ControllerConfig
from hexfft_cpg.cpg import PAPER_A
from hexfft_cpg.kinematics import load_hexa_model


@pytest.fixture(scope='module')
def model():
    return load_hexa_model()


@pytest.fixture(scope='module')
def controller_factory(model):
    def make(**overrides):
        return GaitController(model, ControllerConfig(**overrides))
    return make


def run(controller, ticks):
    return np.array([controller.tick() for _ in range(ticks)])


def steady_walk(controller, cycles=3):
    controller.command('walk')
    run(controller, int(controller.config.start_time * 100) + 100)  # one settling cycle
    return run(controller, cycles * 100)


def one_cycle(controller, cycle, cycles=1):
    """Joints from the boundary that starts gait cycle ``cycle`` over ``cycles`` cycles.

    Boundaries fall between ticks, so a window of whole ticks is off by up to one tick of
    motion (about 1.6 mm at 0.16 m per step); averaging over several cycles shrinks that.
    """
    controller.command('walk')
    out, counts = [], []
    while controller.step_count <= cycle + cycles - 1:
        out.append(controller.tick())
        counts.append(controller.step_count)
    counts = np.array(counts)
    first = np.flatnonzero(counts == cycle)[0]
    last = np.flatnonzero(counts == cycle + cycles - 1)[-1]
    return np.array(out)[first - 1:last + 1]


def stance_mask(model, feet):
    return np.abs(feet[..., 2] - model.ground_z) < 1e-9


def test_stance_foot_path_is_a_straight_line_at_constant_height(model, controller_factory):
    controller = controller_factory(step_length=0.13)
    q = steady_walk(controller, cycles=2)
    feet = model.forward_kinematics(q)
    on_ground = stance_mask(model, feet)
    for leg in range(6):
        stance = feet[on_ground[:, leg], leg]
        assert len(stance) > 60
        lateral = stance[:, 1].max() - stance[:, 1].min()
        height = stance[:, 2].max() - stance[:, 2].min()
        assert lateral <= 1e-3 and height <= 1e-3, (leg, lateral, height)
        assert np.ptp(stance[:, 0]) > 0.05  # it does move along the heading
    # Swing lifts the foot clear of the ground.
    assert (feet[..., 2] - model.ground_z).max() > 0.02


def body_advance_per_cycle(model, q, dt=0.01):
    """Body advance from the commanded joints: mean backward speed of the stance feet."""
    feet = model.forward_kinematics(q)
    on_ground = stance_mask(model, feet)
    velocity = np.diff(feet[..., 0], axis=0) / dt
    both = on_ground[1:] & on_ground[:-1]
    # At a handover tick one tripod lands and the other lifts: no foot is down at both ends
    # (the axial velocity is zero there, so the body does not move).
    body_speed = -np.array([v[m].mean() if m.any() else 0.0
                            for v, m in zip(velocity, both, strict=True)])
    return body_speed.sum() * dt


def per_leg_step(model, q):
    """Each foot's touchdown-to-touchdown displacement if it does not slip, from one cycle.

    The body advances one stroke in each half cycle (one tripod strokes while the other swings;
    in the double-support dwells nothing moves), so the step is twice each foot's stroke.
    """
    feet = model.forward_kinematics(q)
    on_ground = stance_mask(model, feet)
    out = []
    for leg in range(6):
        x = feet[on_ground[:, leg], leg, 0]
        out.append(2.0 * (x.max() - x.min()))
    return np.array(out)


@pytest.mark.parametrize('fraction', [0.0, 0.35, 0.7, 1.0])
def test_body_advance_per_step_matches_request(model, controller_factory, fraction):
    probe = controller_factory()
    low, high = probe.step_range.minimum + 0.01, probe.step_range.maximum
    request = low + fraction * (high - low)
    controller = controller_factory(step_length=request)
    q = one_cycle(controller, cycle=3, cycles=4)
    # Issue target: 1 mm (the tripods are exactly in phase and a is in closed form).
    assert abs(body_advance_per_cycle(model, q) / 4 - request) <= 1e-3
    q = one_cycle(controller, cycle=controller.step_count + 1)
    # Touchdown-to-touchdown displacement of each foot if it does not slip.
    assert np.all(np.abs(per_leg_step(model, q) - request) <= 3e-3)


def test_paper_amplitudes_give_equal_steps_on_end_and_middle_legs(controller_factory):
    steps = controller_factory().kinematics.step_length_of(PAPER_A)
    assert np.ptp(steps) < 1e-3  # Eq. 15's a: the same distance for end and middle legs
    assert 0.15 < steps.mean() < 0.17


def test_walk_n_pauses_at_the_handover_and_stand_steps_back_to_identical_ready(model,
                                                                              controller_factory):
    controller = controller_factory()
    ready = controller.ready_q.copy()
    controller.command('walk', 3)
    states = []
    for _ in range(500):
        controller.tick()
        states.append(controller.state_name)
    assert controller.step_count == 3
    assert controller.state_name == 'standing' and controller.pose == 'paused'
    assert states.count('walking') >= 300
    # Paused at the handover: all six feet on the ground, tripod A at the front of its stroke.
    feet = model.forward_kinematics(controller.q)
    assert np.all(np.abs(feet[:, 2] - model.ground_z) < 1e-6)
    held = run(controller, 20)
    assert np.all(held == held[0])
    controller.command('stand')
    q = run(controller, 100)
    assert controller.state_name == 'standing' and controller.pose == 'ready'
    assert np.array_equal(controller.q, ready)
    # Stepping back: every foot is either fixed or off the ground (none slides on it).
    feet = model.forward_kinematics(np.concatenate([held[-1:], q]))
    down = stance_mask(model, feet[1:]) & stance_mask(model, feet[:-1])
    moved = np.linalg.norm(np.diff(feet, axis=0), axis=-1)
    assert moved[down].max(initial=0.0) < 1e-9


def test_step_length_change_while_walking_has_no_joint_jump(controller_factory):
    controller = controller_factory(step_length=0.08)
    steady = steady_walk(controller, cycles=1)
    applied, warning = controller.set_step_length(0.14)
    assert applied == 0.14 and warning is None
    during = run(controller, 300)
    after = one_cycle(controller, controller.step_count + 1, cycles=3)
    steady_long = steady_walk(controller_factory(step_length=0.14), cycles=1)
    bound = 1.25 * max(np.abs(np.diff(steady, axis=0)).max(),
                       np.abs(np.diff(steady_long, axis=0)).max())
    seam = np.concatenate([steady[-1:], during])
    assert np.abs(np.diff(seam, axis=0)).max() <= bound
    assert controller.step_length == 0.14
    assert_allclose(controller.a, controller.kinematics.amplitude_for(0.14))
    model = controller.model
    assert abs(body_advance_per_cycle(model, after) / 3 - 0.14) <= 2e-3


def test_invalid_and_infeasible_step_lengths(controller_factory):
    controller = controller_factory()
    for bad in (math.nan, -0.1, 0.0, math.inf):
        with pytest.raises(ValueError, match='keeping 0.1000 m'):
            controller.set_step_length(bad)
    assert controller.step_length == 0.10
    applied, warning = controller.set_step_length(1.0)
    assert applied == controller.step_range.maximum
    assert warning is not None and 'feasible range' in warning
    assert f'{controller.step_range.maximum:.3f}' in warning


def test_stop_holds_and_walk_resumes_without_jump(controller_factory):
    controller = controller_factory()
    before = steady_walk(controller, cycles=1)
    controller.command('stop')
    held = run(controller, 20)
    assert controller.state_name == 'stopped'
    assert np.all(held == before[-1])
    controller.command('walk')
    resumed = run(controller, 50)
    bound = 1.25 * np.abs(np.diff(before, axis=0)).max()
    assert np.abs(np.diff(np.concatenate([held[-1:], resumed]), axis=0)).max() <= bound


def test_photograph_keeps_feet_fixed_and_returns_to_ready(controller_factory):
    controller = controller_factory()
    posture = controller.photograph
    ready = controller.ready_q.copy()
    controller.command('photograph')
    q = run(controller, 110)
    assert controller.state_name == 'photograph'
    # Slippage of every foot at every tick of the transition and of the approach, judged at
    # the body pose the controller meant for that tick.
    from hexfft_cpg.posture import min_jerk
    cfg = controller.config
    entry = round(cfg.photograph_time / controller.dt)
    approach = round(cfg.photograph_approach_time / controller.dt)
    ticks = np.arange(1, entry + approach + 1) * controller.dt
    poses = [posture.entry_pose_at(min_jerk(t / cfg.photograph_time)) if k < entry else
             posture.approach_pose_at(min_jerk((t - cfg.photograph_time) /
                                               cfg.photograph_approach_time))
             for k, t in enumerate(ticks)]
    slip = np.array([posture.slippage(qk, pose=pose) for qk, pose in
                     zip(q[:entry + approach], poses, strict=True)])
    assert slip.max() <= 1e-3
    assert np.array_equal(q[entry + approach - 1], posture.joints_at(1.0))
    # Smooth: no jumps (the approach's start lies beyond the posture: 5.3 rad/s at most, the
    # servos follow 6.3).
    assert np.abs(np.diff(q, axis=0)).max() < 0.055
    controller.command('stand')
    back = run(controller, 110)
    assert controller.state_name == 'standing'
    assert np.array_equal(back[-1], ready)


def test_photograph_while_walking_settles_first(controller_factory):
    controller = controller_factory()
    steady_walk(controller, cycles=1)
    controller.command('photograph')
    seen = set()
    for _ in range(400):
        controller.tick()
        seen.add(controller.state_name)
    assert controller.state_name == 'photograph'
    assert {'walking', 'to_photograph'} <= seen


def test_outputs_are_clamped_and_counted(controller_factory):
    controller = controller_factory()
    controller.kinematics.lift_gain = 3.0  # lifts the femur past its limit in swing
    q = steady_walk(controller, cycles=1)
    assert controller.clamp_count > 0
    assert np.all(controller.model.within_limits(q))
    asked, applied = controller.last_clamp  # for the node's log line, naming the joints
    assert not np.all(controller.model.within_limits(asked))
    assert np.all(controller.model.within_limits(applied))


def test_unknown_command_raises(controller_factory):
    controller = controller_factory()
    with pytest.raises(ValueError, match='unknown gait command'):
        controller.command('dance')
    with pytest.raises(ValueError, match='walk N'):
        controller.command('stand', 3)


def test_config_validation():
    with pytest.raises(ValueError, match='omega'):
        ControllerConfig(omega=-1.0)
    with pytest.raises(ValueError, match='unknown gait'):
        ControllerConfig(gait='gallop')


def test_a_turn_makes_the_outer_legs_stride_further(controller_factory):
    controller = controller_factory()
    lines = controller.kinematics.line_y
    straight = controller.predict_walk(0.10, np.zeros(6), state='ready', steps=2)
    turn = math.radians(1.0)
    assert controller.set_turn(turn) == turn
    # Each leg's stride is step - turn * y of its stance line (left legs, y > 0, shorter),
    # along x on the line tilted for the turn.
    assert_allclose(controller.kinematics.step_length_of(controller.a, controller.slopes),
                    0.10 - turn * lines, atol=1e-9)
    turning = controller.predict_walk(0.10, np.zeros(6), state='ready', steps=2)
    # The prediction knows the turn (not a cached straight walk); the body, which it moves
    # by the mean of the stance feet, still advances one step.
    assert np.abs(turning.next_touchdowns - straight.next_touchdowns).max() > 1e-4
    assert abs(turning.body_advance - straight.body_advance) < 1e-3
    controller.set_turn(0.0)
    assert_allclose(controller.kinematics.step_length_of(controller.a), 0.10, atol=1e-9)


def rigid_fit_2d(before, after):
    """Rotation angle (rad) and largest residual (m) of the rigid motion taking the points
    ``before`` (N, 2) to ``after`` (N, 2), least squares (Kabsch)."""
    a, b = before - before.mean(axis=0), after - after.mean(axis=0)
    angle = math.atan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b))
    c, s = math.cos(angle), math.sin(angle)
    fitted = a @ np.array([[c, s], [-s, c]]) + after.mean(axis=0)
    return angle, float(np.abs(fitted - after).max())


@pytest.mark.parametrize('degrees', [1.0, -2.0])
def test_a_turn_moves_the_stance_feet_as_one_rigid_body(model, controller_factory, degrees):
    """The stance lines tilt with the turn: over each stance the three feet of a tripod move
    as one rigid motion of the body (so it can yaw without a foot scrubbing), half the turn
    per stance. On straight lines the feet would miss a rigid motion by 0.75 mm per stance at
    1 degree and the fit would yaw 0.59 of the turn."""
    controller = controller_factory(step_length=0.11)
    turn = math.radians(degrees)
    controller.set_turn(turn)
    # Cycles 2-3: every leg has taken up the turn in its swing of cycle 1.
    feet = model.forward_kinematics(one_cycle(controller, 2, cycles=2))
    on_ground = stance_mask(model, feet)
    stances, k = [], 0
    while k < len(feet):
        legs, end = on_ground[k], k
        while end + 1 < len(feet) and np.array_equal(on_ground[end + 1], legs):
            end += 1
        if legs.sum() == 3 and end - k > 20:
            # The feet stand still in the world: in the body frame they move by the inverse
            # of the body's motion.
            angle, residual = rigid_fit_2d(feet[k, legs, :2], feet[end, legs, :2])
            stances.append((-angle, residual))
        k = end + 1
    assert len(stances) >= 3
    for yaw, residual in stances:
        assert residual < 1e-4, residual
        assert yaw == pytest.approx(turn / 2, rel=0.03)


@pytest.mark.parametrize('bad', [math.nan, math.inf, math.radians(3.5), -math.radians(3.5)])
def test_bad_turns_are_refused_and_the_last_one_kept(controller_factory, bad):
    controller = controller_factory()
    controller.set_turn(0.01)
    with pytest.raises(ValueError, match='turn'):
        controller.set_turn(bad)
    assert controller.turn_per_step == 0.01


def test_stroke_request_merges_pieces_with_the_current_stroke_until_cleared(controller_factory):
    from hexfft_cpg.stroke import StrokeRequest

    controller = controller_factory()
    request = StrokeRequest()
    offsets = np.array([0.01, -0.01, 0.0, 0.0, 0.005, -0.005])
    length, merged, turn = request.combine(controller, 'stroke_offsets', offsets)
    assert length == controller.step_length and turn == controller.turn_per_step
    assert_allclose(merged, offsets)
    length, merged, turn = request.combine(controller, 'step_length', 0.11)
    assert length == 0.11
    assert_allclose(merged, offsets)  # the pending offsets, not the controller's
    assert request.pending == ['step_length', 'stroke_offsets']
    controller.set_stroke_request(length, merged, turn)
    request.clear()
    assert request.pending == []
    length, merged, turn = request.combine(controller, 'step_turn', 0.01)
    assert length == pytest.approx(0.11) and turn == 0.01
    assert_allclose(merged, controller.stroke_offsets)
    with pytest.raises(ValueError, match='stroke piece'):
        request.combine(controller, 'turn', 0.0)
