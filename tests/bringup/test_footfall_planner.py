"""Footfall planner: phase of the feet against the hole lattice, bounded step correction."""

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.footfall_planner import (
    FootfallPlanner,
    HolesObservation,
    PlannerConfig,
    phase_errors,
    wrap_phase,
)


def test_wrap_phase_range():
    npt.assert_allclose(wrap_phase([0.0, 0.05, 0.094, -0.06], 0.1), [0.0, -0.05, -0.006, 0.04])


def test_phase_error_is_zero_in_gap_centres_whatever_holes_are_seen():
    period = 0.095
    holes = 0.30 + period * np.arange(4)
    feet = holes[:3] + period / 2 + np.array([0.0, 0.003, -0.002])
    npt.assert_allclose(phase_errors(feet, holes, period), [0.0, 0.003, -0.002], atol=1e-12)
    # Noisy hole centres: the fitted lattice averages the noise.
    noisy = holes + np.random.default_rng(0).normal(0, 0.0005, holes.size)
    npt.assert_allclose(phase_errors(feet, noisy, period), [0.0, 0.003, -0.002], atol=0.0006)
    with pytest.raises(ValueError):
        phase_errors(feet, [], period)


def _planner(feet_x, **config):
    feet = np.zeros((6, 3))
    feet[:, 0] = feet_x
    planner = FootfallPlanner(PlannerConfig(**config), forward_kinematics=lambda q: feet)
    planner.observe_joints(np.zeros((6, 3)))
    return planner


def test_step_is_shortened_when_feet_are_ahead_and_bounded():
    period = 0.1
    holes = HolesObservation(centres_x=np.array([0.2, 0.3, 0.4]), stamp_s=0.0)
    ahead = _planner(0.25 + np.full(6, 0.004))
    assert ahead.plan(period, 0.06, holes) == pytest.approx(period - 0.004)
    far = _planner(0.25 + np.full(6, 0.03), max_phase_correction_m=0.01)
    assert far.plan(period, 0.06, holes) == pytest.approx(period - 0.01)


def test_without_correction_or_holes_the_step_is_the_period():
    holes = HolesObservation(centres_x=np.array([0.2, 0.3]), stamp_s=0.0)
    assert _planner(np.full(6, 0.27), phase_correction=False).plan(0.1, 0.06, holes) == 0.1
    assert _planner(np.full(6, 0.27)).plan(0.1, 0.06, None) == 0.1
    with pytest.raises(ValueError):
        _planner(np.zeros(6)).plan(float('nan'), 0.06, holes)
