"""Servo model (first-order lag + slew limit) and rigid-body helpers of the fake robot."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.sim import rigid
from hexfft_bringup.sim.servo import ServoBank
from hexfft_interfaces import transforms


def test_small_step_follows_the_first_order_lag_exactly():
    tau = 0.03
    bank = ServoBank(tau, 100.0, np.zeros((6, 3)))
    bank.set_command(np.full((6, 3), 0.1))
    t = 0.0
    for _ in range(50):
        bank.step(0.002)
        t += 0.002
        npt.assert_allclose(bank.position_rad, 0.1 * (1 - math.exp(-t / tau)), rtol=1e-12)


def test_lag_response_does_not_depend_on_the_step_size():
    fine = ServoBank(0.02, 50.0, np.zeros((6, 3)))
    coarse = ServoBank(0.02, 50.0, np.zeros((6, 3)))
    for bank in (fine, coarse):
        bank.set_command(np.full((6, 3), 0.05))
    for _ in range(100):
        fine.step(0.001)
    for _ in range(10):
        coarse.step(0.01)
    npt.assert_allclose(fine.position_rad, coarse.position_rad, rtol=1e-12)


def test_large_step_ramps_at_the_slew_rate():
    slew = 2.0
    bank = ServoBank(0.01, slew, np.zeros((6, 3)))
    bank.set_command(np.ones((6, 3)))
    for _ in range(100):  # 0.2 s: the ramp covers 0.4 rad of the 1 rad step
        bank.step(0.002)
    npt.assert_allclose(bank.position_rad, 0.4, rtol=1e-9)
    npt.assert_allclose(bank.velocity_rad_s, slew, rtol=1e-9)
    for _ in range(1000):
        bank.step(0.002)
    npt.assert_allclose(bank.position_rad, 1.0, atol=1e-9)


def test_per_joint_parameters_and_limits():
    tau = np.full((6, 3), 0.02)
    tau[0, 0] = 0.2
    lower, upper = np.full((6, 3), -1.0), np.full((6, 3), 1.0)
    bank = ServoBank(tau, np.inf, np.zeros((6, 3)), lower, upper)
    assert bank.set_command(np.full((6, 3), 2.0))
    assert bank.clipped_commands == 1
    bank.step(0.02)
    assert bank.position_rad[0, 0] < bank.position_rad[0, 1]
    npt.assert_allclose(bank.position_rad[0, 1], 1 - math.exp(-1.0))


@pytest.mark.parametrize('kwargs', [
    {'time_constant_s': 0.0}, {'time_constant_s': -1.0}, {'slew_rate_rad_s': 0.0},
    {'initial_rad': np.zeros(18)}, {'initial_rad': np.full((6, 3), np.nan)},
    {'lower_rad': np.ones((6, 3)), 'upper_rad': np.zeros((6, 3))},
])
def test_bad_servo_parameters(kwargs):
    args = {'time_constant_s': 0.02, 'slew_rate_rad_s': 5.0, 'initial_rad': np.zeros((6, 3))}
    args.update(kwargs)
    with pytest.raises(ValueError):
        ServoBank(**args)


def test_bad_commands_keep_the_previous_one():
    bank = ServoBank(0.02, 5.0, np.zeros((6, 3)))
    bank.set_command(np.full((6, 3), 0.2))
    bad = np.full((6, 3), 0.3)
    bad[2, 1] = np.inf
    with pytest.raises(ValueError):
        bank.set_command(bad)
    with pytest.raises(ValueError):
        bank.set_command(np.zeros((3, 6)))
    npt.assert_allclose(bank.command_rad, 0.2)
    with pytest.raises(ValueError):
        bank.step(0.0)


def test_rigid_fit_recovers_a_transform():
    rng = np.random.default_rng(5)
    R = transforms.rotation_from_rpy(0.1, -0.3, 2.0)
    t = np.array([0.4, -0.2, 0.08])
    body = rng.normal(size=(5, 3)) * 0.1
    R_fit, t_fit = rigid.fit_rigid(body, body @ R.T + t)
    npt.assert_allclose(R_fit, R, atol=1e-12)
    npt.assert_allclose(t_fit, t, atol=1e-12)
    # Noisy points: the fit is the least-squares one (residual orthogonal to small changes).
    noisy = body @ R.T + t + rng.normal(size=(5, 3)) * 1e-3
    R_fit, t_fit = rigid.fit_rigid(body, noisy)
    base = np.sum((body @ R_fit.T + t_fit - noisy) ** 2)
    for delta in np.eye(3) * 1e-4:
        assert np.sum((body @ R_fit.T + t_fit + delta - noisy) ** 2) > base


def test_rigid_fit_rejects_collinear_points():
    line = np.outer(np.linspace(0, 1, 4), [1.0, 0.5, 0.0])
    with pytest.raises(ValueError, match='collinear'):
        rigid.fit_rigid(line, line)
    with pytest.raises(ValueError):
        rigid.fit_rigid(np.zeros((2, 3)), np.zeros((2, 3)))
    assert not rigid.is_well_spread(line)


def test_support_margin_of_a_square():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])
    assert rigid.support_margin(square, (0.5, 0.5)) == pytest.approx(0.5)
    assert rigid.support_margin(square, (0.9, 0.5)) == pytest.approx(0.1)
    assert rigid.support_margin(square, (1.5, 0.5)) == pytest.approx(-0.5)
    assert rigid.support_margin(square[:2], (0.5, 0.5)) == -math.inf


def test_tipping_edge_is_the_hull_edge_a_point_lies_beyond():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]])
    assert rigid.tipping_edge(square, (0.5, 0.5)) is None  # inside: nothing to tip over
    assert rigid.tipping_edge(square, (1.5, 0.5)) == (1, 2)  # beyond the right edge, CCW
    assert rigid.tipping_edge(square, (0.5, -0.2)) == (0, 1)
    # Beyond two edges: the one it lies furthest outside of.
    assert rigid.tipping_edge(square, (1.3, -0.1)) == (1, 2)
    assert rigid.tipping_edge(square[:2], (0.5, 5.0)) is None  # no polygon
