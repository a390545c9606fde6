"""hexa_clock: NTP-style offset from the least-delay sample, its error bound, the ping schedule."""

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.hexa.clock_sync import ClockOffsetEstimator, ClockSync, sample_from_times


def _exchange(t0, theta, d_out, d_in, service):
    """Times of one exchange: skill clock = bridge clock + theta."""
    t1 = t0 + d_out + theta
    t2 = t1 + service
    t3 = t2 - theta + d_in
    return t0, t1, t2, t3


def test_one_exchange_gives_offset_and_round_trip():
    sample = sample_from_times(*_exchange(10.0, 1234.5, 0.002, 0.002, 0.0005))
    npt.assert_allclose(sample.offset_s, 1234.5, atol=1e-9)
    npt.assert_allclose(sample.delay_s, 0.004, atol=1e-9)
    # Asymmetric delays: the error is half the asymmetry, never more than half the round trip.
    sample = sample_from_times(*_exchange(10.0, -3.0, 0.009, 0.001, 0.0))
    npt.assert_allclose(sample.offset_s, -3.0 + 0.004, atol=1e-9)
    assert abs(sample.offset_s + 3.0) <= sample.delay_s / 2


@pytest.mark.parametrize('times', [(1.0, 5.0, 5.1, 0.9),          # reply before ping
                                   (1.0, 5.1, 5.0, 1.2),          # sent before received
                                   (1.0, 5.0, 5.5, 1.2),          # skill took longer than all
                                   (1.0, float('nan'), 5.0, 1.2)])
def test_impossible_exchanges_are_refused(times):
    with pytest.raises(ValueError):
        sample_from_times(*times)
    estimator = ClockOffsetEstimator()
    assert not estimator.add(*times)
    assert estimator.rejected == 1 and not estimator.ready and estimator.to_local(3.0) is None


def test_least_delay_sample_wins_and_its_bound_holds():
    rng = np.random.default_rng(6)
    theta = 987.654321
    estimator = ClockOffsetEstimator(window=32)
    t0 = 100.0
    delays = []
    for _ in range(32):
        # One-way delays: a floor plus queueing (exponential); the robot -> bridge way queues
        # more (camera frames share it), so the offsets are biased on average.
        d_out = 0.0003 + rng.exponential(0.002)
        d_in = 0.0003 + rng.exponential(0.008)
        service = rng.uniform(0.0, 0.001)
        assert estimator.add(*_exchange(t0, theta, d_out, d_in, service))
        delays.append(d_out + d_in)
        t0 += 0.1
    npt.assert_allclose(estimator.delay_s, min(delays), atol=1e-12)
    npt.assert_allclose(estimator.error_bound_s, min(delays) / 2, atol=1e-12)
    error = estimator.offset_s - theta
    assert abs(error) <= estimator.error_bound_s
    # Far better than a plain mean of the offsets, which carries the mean asymmetry (-3 ms).
    mean = np.mean([s.offset_s for s in estimator.samples])
    assert abs(error) < 0.2 * abs(mean - theta)
    npt.assert_allclose(estimator.to_local(theta + 5.0), 5.0, atol=estimator.error_bound_s)


def test_window_follows_a_clock_that_moved():
    estimator = ClockOffsetEstimator(window=4)
    for i in range(4):
        estimator.add(*_exchange(float(i), 10.0, 0.001, 0.001, 0.0))
    npt.assert_allclose(estimator.offset_s, 10.0, atol=1e-9)
    # The skill's clock stepped by 2 ms; slower samples at first, then as good as before.
    for i in range(4):
        estimator.add(*_exchange(4.0 + i, 10.002, 0.002, 0.002, 0.0))
    npt.assert_allclose(estimator.offset_s, 10.002, atol=1e-9)
    assert len(estimator.samples) == 4


def test_too_slow_exchanges_are_not_used():
    estimator = ClockOffsetEstimator(max_delay_s=0.05)
    assert not estimator.add(*_exchange(0.0, 1.0, 0.04, 0.04, 0.0))
    assert estimator.rejected == 1 and not estimator.ready
    assert estimator.add(*_exchange(1.0, 1.0, 0.01, 0.01, 0.0))
    estimator.reset()
    assert not estimator.ready and estimator.samples == [] and estimator.rejected == 0


@pytest.mark.parametrize('kwargs', [dict(window=0), dict(max_delay_s=0.0),
                                    dict(max_delay_s=float('inf'))])
def test_bad_estimator_settings_fail_loudly(kwargs):
    with pytest.raises(ValueError):
        ClockOffsetEstimator(**kwargs)


def test_sync_pings_fast_until_the_window_is_full_then_slowly():
    sync = ClockSync(period_s=1.0, initial_period_s=0.1, window=3)
    assert sync.due(0.0)
    t, seq = 0.0, 0
    for _ in range(3):
        seq += 1
        sync.requested(t)
        sync.sent(seq, t)
        assert not sync.due(t + 0.05) and sync.due(t + 0.1)
        assert sync.on_reply(seq, t, t + 5.001, t + 5.0015, t + 0.003)
        t += 0.1
    assert not sync.due(t - 0.1 + 0.5) and sync.due(t - 0.1 + 1.0)
    npt.assert_allclose(sync.estimator.offset_s, 5.0, atol=1.5e-3)
    assert sync.counters['pings'] == 3 and sync.counters['replies'] == 3


def test_sync_ignores_replies_to_no_outstanding_ping():
    sync = ClockSync(window=4, max_delay_s=0.5)
    sync.sent(7, 1.0)
    assert not sync.on_reply(8, 1.0, 2.0, 2.0, 1.01)    # unknown seq
    assert not sync.on_reply(7, 1.5, 2.0, 2.0, 1.51)    # t0 not the ping's
    assert not sync.on_reply(7, 1.0, 2.0, 2.0, 1.01)    # already consumed by the line above
    assert sync.counters['unmatched'] == 3 and not sync.estimator.ready
    # Pings unanswered for longer than max_delay_s are forgotten.
    sync.sent(9, 2.0)
    sync.sent(10, 3.0)
    assert not sync.on_reply(9, 2.0, 3.0, 3.0, 3.01)
    assert sync.on_reply(10, 3.0, 4.001, 4.001, 3.002)
    sync.reset()
    assert not sync.estimator.ready and sync.due(0.0)
