"""The twin's servo model identified from commands and read-back (hexfft_cpg.servo_identification),
with the fake robot's servo bank as the robot."""

import math

import numpy as np
import pytest

from hexfft_bringup.sim.servo import ServoBank
from hexfft_cpg.servo_identification import identify_servo, simulate_servo


def _gait_like_commands(seconds=4.0, rate_hz=100.0):
    """Joint commands as a walking CPG gives them: a smooth swing and a faster return."""
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    phase = 2 * math.pi * 1.2 * t[:, None] + np.linspace(0, math.pi, 18)[None, :]
    q = 0.35 * np.sin(phase) + 0.12 * np.sin(3 * phase) + np.linspace(-0.5, 0.5, 18)[None, :]
    # Posture changes: a step of 0.3 rad every 0.8 s, which a slew limit shapes.
    q += 0.15 * np.sign(np.sin(2 * math.pi * t / 1.6))[:, None]
    return t, q


def _robot(t, q, tau, slew, noise_rad=0.002, seed=3, physics_dt=0.002, **servo):
    """The plant's servos driven by the commands; read-back at the command rate with noise."""
    bank = ServoBank(tau, slew, q[0].reshape(6, 3), **servo)
    rng = np.random.default_rng(seed)
    measured = []
    for i in range(t.size):
        measured.append(bank.position_rad.ravel() + rng.normal(0, noise_rad, 18))
        bank.set_command(q[i].reshape(6, 3))
        for _ in range(round(0.01 / physics_dt)):
            bank.step(physics_dt)
    # Each report is the angle at a command's stamp, before that command acts.
    return t, np.array(measured)


@pytest.mark.parametrize('tau, slew', [(0.06, 5.0), (0.03, 8.0)])
def test_a_lagging_slew_limited_servo_is_identified(tau, slew):
    t, q = _gait_like_commands()
    mt, mq = _robot(t, q, tau, slew)
    fit = identify_servo(t, q, mt, mq)
    assert not fit.echo
    assert fit.time_constant_s == pytest.approx(tau, rel=0.15)
    assert fit.slew_rate_rad_s == pytest.approx(slew, rel=0.15)
    # The model explains the read-back down to its noise; the commands alone do not.
    assert fit.rms_rad < 0.004 < fit.rms_ideal_rad
    assert 'time constant' in fit.describe()


def test_a_servo_that_never_reaches_its_slew_limit_reports_none():
    t, q = _gait_like_commands()
    mt, mq = _robot(t, q, 0.04, 40.0)
    fit = identify_servo(t, q, mt, mq)
    assert fit.time_constant_s == pytest.approx(0.04, rel=0.15)
    assert math.isinf(fit.slew_rate_rad_s)
    assert 'no slew limit reached' in fit.describe()


def test_an_echo_of_the_commands_identifies_nothing():
    t, q = _gait_like_commands()
    fit = identify_servo(t, q, t + 0.001, q.copy())
    assert fit.echo and math.isnan(fit.time_constant_s)
    # Echoed as the plant takes each command, 23 ms after its stamp.
    late = identify_servo(t, q, t + 0.023, q.copy())
    assert late.echo and late.delay_s == pytest.approx(0.023, abs=1e-9)
    # Reported every 10 ms, each the last command the plant took: a transport delay of 2-25
    # ms that varies from message to message.
    rng = np.random.default_rng(4)
    taken = t + rng.uniform(0.002, 0.025, t.size)
    report_t = t[5:] + 0.005
    last_taken = [int(np.flatnonzero(taken <= r).max()) for r in report_t]
    jittered = identify_servo(t, q, report_t, q[last_taken])
    assert jittered.echo and 0.005 < jittered.delay_s < 0.03
    assert 'echoes them' in fit.describe()


def test_the_simulation_is_the_twins_model():
    from hexfft_cpg.touchdown_prediction import servo_response

    t, q = _gait_like_commands(seconds=0.5)
    sim = simulate_servo(t, q, q[0], 1e-6, math.inf)
    # An instant servo reaches each command by the next stamp.
    np.testing.assert_allclose(sim[1:], q[:-1], atol=1e-9)
    # Step for step the twin's servo_response, also with one candidate per column.
    sim = simulate_servo(t, q, q[0], 0.04, 5.0)
    twin = q[0].reshape(6, 3)
    for i in range(1, 6):
        twin = servo_response(twin, q[i - 1].reshape(6, 3), t[i] - t[i - 1], 0.04, 5.0)
        np.testing.assert_allclose(sim[i], twin.ravel(), atol=1e-12)
    both = simulate_servo(t, np.hstack([q, q]), np.hstack([q[0], q[0]]),
                          np.repeat([0.04, 0.1], 18), np.repeat([5.0, math.inf], 18))
    np.testing.assert_allclose(both[:, :18], sim, atol=1e-12)
    np.testing.assert_allclose(both[:, 18:], simulate_servo(t, q, q[0], 0.1, math.inf),
                               atol=1e-12)


def test_a_delay_between_the_stamp_and_the_servo_is_found_and_kept_out_of_the_lag():
    t, q = _gait_like_commands()
    mt, mq = _robot(t, q, 0.03, 6.0)
    # The robot takes each command 20 ms after its stamp (transport and its update period).
    fit = identify_servo(t - 0.02, q, mt, mq)
    assert fit.delay_s == pytest.approx(0.02, abs=0.003)
    assert fit.time_constant_s == pytest.approx(0.03, rel=0.15)
    assert f'delay {fit.delay_s * 1e3:.1f} ms' in fit.describe()


def test_bad_input_is_refused_with_a_reason():
    t, q = _gait_like_commands(seconds=0.5)
    with pytest.raises(ValueError, match='10 samples'):
        identify_servo(t[:5], q[:5], t, q)
    with pytest.raises(ValueError, match='overlap'):
        identify_servo(t, q, t + 10.0, q)
    with pytest.raises(ValueError, match='reported'):
        identify_servo(t, q, t, q[:, :6])
