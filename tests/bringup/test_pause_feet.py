"""PauseFeet: the feet of a pause come from a measurement on the pause the CPG commanded."""

import numpy as np
import pytest

from hexfft_bringup.gait.pause_feet import PauseFeet

PAUSE = np.full((6, 3), 0.4)


def _commands(feet, t_report=1.0):
    """The end of a step (the left-rear coxa still moving each tick) then the pause, stamped
    10 ms apart; the pause's first command is stamped a tick after the report."""
    for k in range(5, 0, -1):
        q = PAUSE.copy()
        q[4, 0] += 0.02 * k
        feet.on_command(t_report - 0.01 * k, q.ravel(), lambda q=q: q)
    for k in range(1, 4):
        feet.on_command(t_report + 0.01 * k, PAUSE.ravel(), lambda: PAUSE)


def test_the_feet_come_from_the_first_measurement_on_the_pause():
    feet = PauseFeet(posture_tolerance_rad=0.01, settle_time_s=0.07)
    feet.on_standing(1.0)
    _commands(feet)
    in_swing = PAUSE.copy()
    in_swing[4, 0] += 0.05
    assert feet.on_measurement(in_swing, 1.05) is None        # still moving: not the pause
    assert feet.on_measurement(PAUSE + 0.002, 0.995) is None  # stamped before the pause
    settled = PAUSE + 0.002
    assert feet.on_measurement(settled, 1.06) is settled
    assert feet.on_measurement(PAUSE, 1.08) is None           # recorded once per pause
    assert feet.for_plan() is None
    assert feet.records == {'measured': 1}


def test_a_plan_ahead_uses_the_commanded_pause_and_the_measurement_still_counts():
    feet = PauseFeet(posture_tolerance_rad=0.01, settle_time_s=0.07)
    feet.on_standing(1.0)
    with pytest.raises(ValueError, match='no pause'):
        feet.commanded()  # nothing commanded yet
    _commands(feet)
    np.testing.assert_array_equal(feet.commanded(), PAUSE)
    assert feet.pending
    assert feet.on_measurement(PAUSE + 0.003, 1.1) is not None
    assert feet.records == {'measured': 1}


def test_without_a_measurement_the_plan_takes_the_commanded_pause_and_without_one_refuses():
    feet = PauseFeet(posture_tolerance_rad=0.01, settle_time_s=0.07)
    feet.on_standing(1.0)
    _commands(feet)
    np.testing.assert_array_equal(feet.for_plan(), PAUSE)
    assert feet.records == {'command': 1}
    lost = PauseFeet(posture_tolerance_rad=0.01, settle_time_s=0.07)
    lost.on_standing(1.0)
    for k in range(5):  # still walking: every command moves
        q = PAUSE + 0.01 * k
        lost.on_command(0.95 + 0.01 * k, q.ravel(), lambda q=q: q)
    with pytest.raises(ValueError, match='feet of the pause are not known'):
        lost.for_plan()
    assert lost.records == {'none': 1}


def test_with_no_tolerance_the_settle_time_decides():
    feet = PauseFeet(posture_tolerance_rad=0.0, settle_time_s=0.07)
    feet.on_standing(1.0)
    _commands(feet)
    far = PAUSE + 0.5
    assert feet.on_measurement(far, 1.05) is None
    assert feet.on_measurement(far, 1.09) is far
