"""Period estimation: the paper's Eq. 4 image, the harmonic guard, sub-bin accuracy, errors."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_perception.period import (
    NoPeriodError,
    amplitude_spectrum,
    eq4_test_image,
    estimate_period,
    periodic_r2,
)

TRUE_EQ4_PERIOD = 2 * math.pi / 0.1


def test_eq4_argmax_reproduces_the_paper_63px():
    est = estimate_period(eq4_test_image(), axis=0, method='argmax')
    assert est.period_px == 63.0
    npt.assert_allclose(est.frequency, 0.01587, atol=1e-5)  # the paper's Eq. 5
    assert est.method == 'argmax'


def test_eq4_default_is_within_005px_of_truth():
    est = estimate_period(eq4_test_image())
    assert abs(est.period_px - TRUE_EQ4_PERIOD) <= 0.05
    assert est.method == 'fft'
    assert 0.9 <= est.confidence <= 1.0
    # First black bar: x in (0, pi) -> centre at pi/2 / 0.1 = 15.71 px.
    npt.assert_allclose(est.phase_px, math.pi / 2 / 0.1, atol=0.5)


def test_eq4_along_the_other_axis_sees_no_pattern():
    with pytest.raises(NoPeriodError):
        estimate_period(eq4_test_image(), axis=1)


def _pulse_train(n, period, duty, phase, noise, rng):
    idx = np.arange(n)
    pulses = (((idx - phase) % period) < duty * period).astype(float)
    return pulses + rng.normal(0.0, noise, n)


@pytest.mark.parametrize('seed', range(8))
def test_harmonic_guard_at_the_half_bin_worst_case(seed):
    rng = np.random.default_rng(seed)
    n = 400
    cycles = 3.5 + rng.integers(0, 3)  # fundamental exactly between two bins
    period = n / cycles
    profile = _pulse_train(n, period, duty=0.18, phase=rng.uniform(0, period), noise=0.08,
                           rng=rng)
    naive = estimate_period(profile, method='argmax')
    # The case is a real trap: the paper's estimator picks the 2nd harmonic here.
    assert abs(naive.period_px - period / 2) < 0.2 * period
    est = estimate_period(profile)
    assert est.harmonic_corrected
    assert abs(est.period_px - period) < 0.01 * period
    interp = estimate_period(profile, method='interp')
    assert abs(interp.period_px - period) < 0.05 * period


@pytest.mark.parametrize('period', [9.3, 37.7, 62.83, 101.1, 130.0])
def test_sub_bin_accuracy_on_sinusoids(period):
    rng = np.random.default_rng(int(period * 10))
    n = 512
    x = 0.5 + 0.5 * np.sin(2 * np.pi * np.arange(n) / period + 0.3) + rng.normal(0, 0.02, n)
    est = estimate_period(x)
    assert abs(est.period_px - period) < 2e-3 * period
    interp = estimate_period(x, method='interp')
    assert abs(interp.period_px - period) < 1e-2 * period
    assert est.confidence > 0.9


def test_two_dimensional_mean_and_axis_selection():
    rng = np.random.default_rng(4)
    row = _pulse_train(300, 47.3, 0.4, 5.0, 0.0, rng)
    image = np.tile(row, (40, 1))  # pattern along axis 1
    est = estimate_period(image, axis=1)
    npt.assert_allclose(est.period_px, 47.3, atol=0.05)
    assert est.n_samples == 300
    npt.assert_allclose(est.n_cycles, 300 / est.period_px)


def test_noise_only_has_low_confidence():
    x = np.random.default_rng(9).normal(size=400)
    assert estimate_period(x).confidence < 0.3


def test_amplitude_spectrum_scaling():
    n = 200
    x = 2.0 + 0.7 * np.cos(2 * np.pi * 10 * np.arange(n) / n)
    freq, amp = amplitude_spectrum(x)
    npt.assert_allclose(freq[10], 0.05)
    npt.assert_allclose(amp[0], 2.0)
    npt.assert_allclose(amp[10], 0.7)


def test_periodic_r2_is_high_at_the_true_period_only():
    x = _pulse_train(400, 80.0, 0.3, 0.0, 0.0, np.random.default_rng(0))
    assert periodic_r2(x, 80.0) > 0.95
    assert periodic_r2(x, 61.0) < 0.5


@pytest.mark.parametrize('bad, kwargs, error', [
    (np.zeros(100), {}, NoPeriodError),
    (np.arange(5.0), {}, NoPeriodError),
    (np.array([1.0, np.nan] * 20), {}, ValueError),
    (np.ones((0, 3)), {}, ValueError),
    (np.ones(50, dtype=complex), {}, ValueError),
    (np.arange(50.0), {'method': 'magic'}, ValueError),
    (np.arange(50.0), {'axis': 1}, ValueError),
    (np.arange(50.0), {'min_period_px': float('nan')}, ValueError),
    (np.arange(50.0), {'max_period_px': 2.0}, ValueError),
    (np.arange(50.0), {'max_harmonics': 0}, ValueError),
])
def test_bad_input_raises(bad, kwargs, error):
    with pytest.raises(error):
        estimate_period(bad, **kwargs)


def test_result_is_frozen():
    est = estimate_period(eq4_test_image())
    with pytest.raises(AttributeError):
        est.period_px = 1.0
