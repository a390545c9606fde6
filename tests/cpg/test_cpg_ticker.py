"""DeadlineTicker (no rclpy): rcl's timer rule on a fake clock, priority request, stop."""

import threading

import pytest

from hexfft_cpg.ticker import DeadlineTicker, next_deadline, set_fifo_priority


def test_next_deadline_keeps_the_grid_and_skips_whole_missed_periods():
    assert next_deadline(1.0, 1.004, 0.01) == (pytest.approx(1.01), 0)
    # Late, but the next deadline is still ahead: no skip, the grid's phase is kept.
    assert next_deadline(1.0, 1.009, 0.01) == (pytest.approx(1.01), 0)
    # The tick started 25 ms after its deadline: 1.01 and 1.02 passed, next on the grid 1.03.
    nxt, skipped = next_deadline(1.0, 1.025, 0.01)
    assert nxt == pytest.approx(1.03) and skipped == 2
    with pytest.raises(ValueError, match='period'):
        next_deadline(1.0, 1.0, 0.0)


class FakeTime:
    """A clock that only moves when the ticker waits or a tick takes time."""

    def __init__(self):
        self.now = 100.0
        self.tick_cost = {}   # tick index -> seconds the tick takes
        self.wake_late = {}   # tick index -> seconds the wake-up comes late
        self.ticks = []
        self.ticker = None

    def clock(self):
        return self.now

    def wait(self, seconds):
        self.now += seconds + self.wake_late.get(len(self.ticks), 0.0)
        return False

    def tick(self):
        self.ticks.append(self.now)
        self.now += self.tick_cost.get(len(self.ticks) - 1, 0.0005)
        if len(self.ticks) >= 12:
            self.ticker.stop()


def run_fake(fake, period=0.01):
    fake.ticker = DeadlineTicker(period, fake.tick, clock=fake.clock, wait=fake.wait)
    fake.ticker.run()  # in this thread: deterministic
    return fake.ticker


def test_ticks_on_absolute_deadlines_without_drift():
    fake = FakeTime()
    fake.wake_late = {3: 0.004}  # one late wake-up does not shift the later ones
    ticker = run_fake(fake)
    times = [t - 100.0 for t in fake.ticks]
    assert times[3] == pytest.approx(0.044)
    for k, t in enumerate(times):
        if k != 3:
            assert t == pytest.approx(0.01 * (k + 1)), k
    assert ticker.ticks == 12 and ticker.skipped == 0


def test_a_stall_longer_than_a_period_skips_missed_deadlines_and_no_burst_follows():
    fake = FakeTime()
    fake.tick_cost = {4: 0.0355}  # tick 4 (at 0.05) stalls 35.5 ms, ends at 0.0855
    ticker = run_fake(fake)
    times = [round(t - 100.0, 6) for t in fake.ticks]
    # rcl_timer_call's rule: the deadline after 0.05 (0.06) was fixed when tick 4 started, so
    # tick 5 runs at once when 4 ends (late); it then skips 0.07 and 0.08 and keeps the grid.
    assert times[:5] == pytest.approx([0.01, 0.02, 0.03, 0.04, 0.05])
    assert times[5] == pytest.approx(0.0855)
    assert times[6:] == pytest.approx([0.09, 0.10, 0.11, 0.12, 0.13, 0.14])
    assert ticker.skipped == 2


def test_a_raising_tick_stops_the_ticker_and_keeps_the_error():
    def tick():
        raise RuntimeError('boom')

    ticker = DeadlineTicker(0.01, tick, clock=lambda: 0.0, wait=lambda s: False)
    with pytest.raises(RuntimeError, match='boom'):
        ticker.run()
    assert isinstance(ticker.error, RuntimeError) and ticker.ticks == 0


def test_real_thread_ticks_and_stops_promptly():
    ticked = threading.Event()
    count = []

    def tick():
        count.append(1)
        if len(count) >= 3:
            ticked.set()

    refused = []
    ticker = DeadlineTicker(0.005, tick, priority=1, on_priority_refused=refused.append,
                            name='test_ticker').start()
    try:
        assert ticked.wait(10.0)
    finally:
        assert ticker.stop(timeout_s=5.0)
    assert not ticker.is_alive()
    # Either the priority was granted (root, CAP_SYS_NICE, rtprio limit) or refused with a
    # reason that was reported: never silently dropped.
    assert (ticker.priority == 1 and not refused) or (ticker.priority == 0 and refused)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match='period_s'):
        DeadlineTicker(0.0, lambda: None)
    with pytest.raises(ValueError, match='priority'):
        DeadlineTicker(0.01, lambda: None, priority=100)
    with pytest.raises(ValueError, match='priority'):
        set_fifo_priority(True)
    assert set_fifo_priority(0) == (0, '')


class SpinningFakeTime(FakeTime):
    """Every clock read takes 10 us, so a spin on it ends."""

    def __init__(self):
        super().__init__()
        self.waits = []
        self.reads = 0

    def clock(self):
        self.reads += 1
        self.now += 1e-5
        return self.now

    def wait(self, seconds):
        self.waits.append(seconds)
        return super().wait(seconds)


def test_spin_wakes_early_and_ticks_at_the_deadline_not_before():
    fake = SpinningFakeTime()
    fake.ticker = DeadlineTicker(0.01, fake.tick, clock=fake.clock, wait=fake.wait,
                                 spin_s=0.002)
    fake.ticker.run()
    times = [t - 100.0 for t in fake.ticks]
    for k, t in enumerate(times):
        # at the deadline (plus a few clock reads), never before it
        assert 0.0 <= t - 0.01 * (k + 1) <= 1e-4, (k, t)
    # each sleep ends 2 ms before its deadline (after a 0.5 ms tick: 7.5 ms); then the spin
    assert all(0.0074 <= w <= 0.0076 for w in fake.waits[1:]), fake.waits
    assert fake.reads > 12 * 150  # ~200 reads of 10 us per 2 ms spin


def test_spin_must_be_below_the_period():
    for bad in (-0.001, 0.01, 0.02, float('nan'), True):
        with pytest.raises(ValueError, match='spin_s'):
            DeadlineTicker(0.01, lambda: None, spin_s=bad)
