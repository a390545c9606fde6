"""Double support at the tripod handover: the phase dwell and the commanded feet."""

import math

import numpy as np
import pytest

from hexfft_cpg.controller import GaitController
from hexfft_cpg.controller_config import ControllerConfig
from hexfft_cpg.gait import TRIPOD_SUPPORT_DWELL, support_dwell_for, support_phase
from hexfft_cpg.kinematics import load_hexa_model


def test_support_phase_dwells_at_lift_off_and_touchdown_and_keeps_antiphase():
    dwell = 0.25
    theta = np.linspace(-2 * math.pi, 4 * math.pi, 2001)
    phi = support_phase(theta, dwell)
    assert np.all((phi >= 0) & (phi < 2 * math.pi))
    wrapped = np.mod(theta, 2 * math.pi)
    near_zero = np.minimum(wrapped, 2 * math.pi - wrapped) < dwell - 1e-9
    near_pi = np.abs(wrapped - math.pi) < dwell - 1e-9
    np.testing.assert_array_equal(phi[near_zero], 0.0)
    np.testing.assert_array_equal(phi[near_pi], math.pi)
    # Tripods half a cycle apart stay half a cycle apart.
    shifted = support_phase(theta + math.pi, dwell)
    np.testing.assert_allclose(np.mod(shifted - phi, 2 * math.pi), math.pi, atol=1e-9)
    # Monotone, and the quarter points are kept (mid-swing, mid-stance).
    one = support_phase(np.linspace(0, 2 * math.pi - dwell, 1001, endpoint=False), dwell)
    assert np.all(np.diff(one) >= 0) and one[-1] > 2 * math.pi - 1e-2
    np.testing.assert_allclose(support_phase([0.5 * math.pi, 1.5 * math.pi], dwell),
                               [0.5 * math.pi, 1.5 * math.pi])
    np.testing.assert_allclose(support_phase(theta, 0.0), wrapped)


@pytest.mark.parametrize('dwell', [-0.1, 0.5 * math.pi, float('nan')])
def test_support_phase_refuses_a_bad_dwell(dwell):
    with pytest.raises(ValueError, match='dwell'):
        support_phase(1.0, dwell)


def test_only_the_tripod_dwells():
    assert support_dwell_for('tripod') == TRIPOD_SUPPORT_DWELL > 0
    assert support_dwell_for('wave') == support_dwell_for('ripple') == 0.0


def test_all_six_feet_stand_still_on_the_ground_around_each_handover():
    model = load_hexa_model()
    controller = GaitController(model, ControllerConfig(step_length=0.095))
    controller.command('walk', 4)
    q = []
    for _ in range(700):
        q.append(controller.tick())
        if controller.step_count >= 3:
            break
    feet = model.forward_kinematics(np.array(q[-250:]))  # the last two and a half half-cycles
    down = np.all(feet[..., 2] < model.ground_z + 1e-6, axis=1)
    # Runs of ticks with all six feet down: one per handover, 2 dwell / omega long.
    edges = np.flatnonzero(np.diff(down.astype(int)))
    runs = np.diff(edges)[::2] if down[edges[0] + 1] else np.diff(edges)[1::2]
    expected = 2 * TRIPOD_SUPPORT_DWELL / controller.config.omega / controller.dt
    assert len(runs) >= 2
    assert np.all(np.abs(runs - expected) <= 1.5), (runs, expected)
    # Nothing moves while all six are down, so no stance foot is dragged.
    both = down[1:] & down[:-1]
    step = np.abs(np.diff(feet, axis=0)).max(axis=(1, 2))
    assert step[both].max() < 1e-9
