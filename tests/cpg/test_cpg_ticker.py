"""The tick sources (no rclpy): DeadlineTicker (rcl's timer rule on a fake clock, priority
request, stop) and ClockDeadlines (one tick per period of a clock read at any steps)."""

import threading

import numpy as np
import pytest

from hexfft_cpg.ticker import (
    ClockDeadlines,
    DeadlineTicker,
    catch_up_deadline,
    next_deadline,
    set_fifo_priority,
)

MS = 1_000_000  # ns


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
        self.deadlines = []
        self.ticker = None

    def clock(self):
        return self.now

    def wait(self, seconds):
        self.now += seconds + self.wake_late.get(len(self.ticks), 0.0)
        return False

    def tick(self):
        self.ticks.append(self.now)
        self.deadlines.append(self.ticker.deadline)
        self.now += self.tick_cost.get(len(self.ticks) - 1, 0.0005)
        if len(self.ticks) >= 12:
            self.ticker.stop()


def run_fake(fake, period=0.01, max_catch_up_s=0.0):
    fake.ticker = DeadlineTicker(period, fake.tick, clock=fake.clock, wait=fake.wait,
                                 max_catch_up_s=max_catch_up_s)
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


def test_catch_up_deadline_serves_missed_deadlines_up_to_the_bound():
    # on time: the next grid point
    assert catch_up_deadline(1.0, 1.004, 0.01, 0.1) == (pytest.approx(1.01), 0)
    # 25 ms late: 1.01 and 1.02 were missed; both are served, the oldest first
    assert catch_up_deadline(1.0, 1.035, 0.01, 0.1) == (pytest.approx(1.01), 0)
    # 1.01 is 0.125 s old: the deadlines older than 0.1 s (1.01, 1.02) are skipped
    nxt, skipped = catch_up_deadline(1.0, 1.135, 0.01, 0.1)
    assert skipped == 3 and nxt == pytest.approx(1.04)
    assert 1.135 - nxt <= 0.1 < 1.135 - (nxt - 0.01)
    # 0: rcl's rule
    assert catch_up_deadline(1.0, 1.025, 0.01, 0.0) == next_deadline(1.0, 1.025, 0.01)
    with pytest.raises(ValueError, match='max_catch_up'):
        catch_up_deadline(1.0, 1.0, 0.01, -0.1)
    with pytest.raises(ValueError, match='period'):
        catch_up_deadline(1.0, 1.0, 0.0, 0.1)


def test_with_catch_up_a_stall_ticks_every_missed_deadline_at_once_then_the_grid():
    fake = FakeTime()
    fake.tick_cost = {4: 0.0355}  # tick 4 (at 0.05) stalls 35.5 ms, ends at 0.0855
    ticker = run_fake(fake, max_catch_up_s=0.1)
    times = [round(t - 100.0, 6) for t in fake.ticks]
    deadlines = [round(d - 100.0, 6) for d in fake.deadlines]
    # every deadline of the grid served once, in order: none skipped, none merged
    assert deadlines == pytest.approx([0.01 * (k + 1) for k in range(12)])
    # 0.06, 0.07, 0.08 back to back right after the stall, then on the grid again
    assert times[5:8] == pytest.approx([0.0855, 0.086, 0.0865])
    assert times[8:] == pytest.approx([0.09, 0.10, 0.11, 0.12])
    assert ticker.skipped == 0 and ticker.late == 2  # 0.06 and 0.07 a period or more late


def test_catch_up_is_bounded_and_the_rest_is_skipped_and_counted():
    fake = FakeTime()
    fake.tick_cost = {1: 0.2005}  # tick 1 (at 0.02) stalls 200.5 ms, ends at 0.2205
    ticker = run_fake(fake, max_catch_up_s=0.05)
    deadlines = [round(d - 100.0, 6) for d in fake.deadlines]
    # 0.03 (fixed when tick 1 started) runs late; 0.04-0.16 are older than 50 ms: skipped
    assert deadlines[:3] == pytest.approx([0.01, 0.02, 0.03])
    assert deadlines[3] == pytest.approx(0.18)
    assert deadlines[3:] == pytest.approx([0.18 + 0.01 * k for k in range(9)])
    assert ticker.skipped == 14
    assert ticker.ticks == 12


def test_catch_up_must_not_be_negative():
    for bad in (-0.01, float('nan'), True):
        with pytest.raises(ValueError, match='max_catch_up_s'):
            DeadlineTicker(0.01, lambda: None, max_catch_up_s=bad)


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


# -- ClockDeadlines: the tick under use_sim_time -------------------------------------------------

def _readings(seed, start_ns, duration_ns, max_step_ns):
    """Increasing clock readings in random steps of 1 ns .. max_step_ns (seeded)."""
    rng = np.random.default_rng(seed)
    steps = rng.integers(1, max_step_ns + 1, size=2 * duration_ns // (max_step_ns // 2) + 10)
    readings = start_ns + np.cumsum(steps)
    return [start_ns] + [int(r) for r in readings[readings <= start_ns + duration_ns]]


def _rcl_timer_ticks(readings, period_ns):
    """What a timer on the ROS clock serves when it runs once per reading: rcl's rule (a
    deadline two or more periods behind the clock skips the missed ones)."""
    deadline = (readings[0] // period_ns + 1) * period_ns
    served = []
    for now in readings[1:]:
        while deadline <= now:
            served.append(deadline)
            deadline, _skipped = next_deadline(deadline, now, period_ns)
    return served


def test_clock_in_its_own_steps_ticks_once_per_reading_stamped_with_it():
    grid = ClockDeadlines(10 * MS, 1000 * MS)
    assert grid.update(5_000 * MS) == []  # the first reading only starts the grid
    served = [grid.update(5_000 * MS + k * 10 * MS) for k in range(1, 101)]
    assert served == [[5_000 * MS + k * 10 * MS] for k in range(1, 101)]
    assert (grid.served, grid.late, grid.skipped, grid.restarts) == (100, 0, 0, 0)
    assert grid.update(grid.last_ns) == []  # the same reading again: nothing new


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_readings_at_any_steps_give_every_deadline_once_in_order(seed):
    """Ten seconds of a clock read in steps of up to 45 ms (several periods, as when a busy
    process takes /clock late or best-effort delivery drops a message): exactly 100 deadlines
    per second, on the grid, increasing, none twice. A timer under rcl's rule loses some."""
    period = 10 * MS
    readings = _readings(seed, 100_003 * MS, 10_000 * MS, 45 * MS)
    grid = ClockDeadlines(period, 1000 * MS)
    served = [d for now in readings for d in grid.update(now)]
    expected = list(range((readings[0] // period + 1) * period, readings[-1] + 1, period))
    assert served == expected
    seconds = np.array(served) // 1_000_000_000
    whole = seconds[(seconds > seconds[0]) & (seconds < seconds[-1])]
    assert set(np.unique(whole, return_counts=True)[1]) == {100}
    assert grid.served == len(expected) and grid.skipped == 0 and grid.late > 0
    rcl = _rcl_timer_ticks(readings, period)
    assert len(rcl) < len(expected) - 50, (len(rcl), len(expected))


def test_late_counts_deadlines_a_period_or_more_behind_the_reading():
    grid = ClockDeadlines(10 * MS, 1000 * MS)
    grid.update(0)
    assert grid.update(35 * MS) == [10 * MS, 20 * MS, 30 * MS]
    assert grid.late == 2  # 10 and 20 ms were 25 and 15 ms old; 30 ms only 5 ms
    assert grid.update(40 * MS) == [40 * MS] and grid.late == 2


def test_a_jump_beyond_the_catch_up_ticks_once_and_counts_the_rest():
    grid = ClockDeadlines(10 * MS, 100 * MS)
    grid.update(0)
    assert grid.update(90 * MS) == [10 * MS * k for k in range(1, 10)]  # 80 ms behind: all
    assert grid.update(600 * MS) == [600 * MS]  # 500 ms behind: the last only
    assert grid.skipped == 50 and grid.served == 10
    assert grid.update(610 * MS) == [610 * MS]  # on the same grid after it


def test_a_clock_that_goes_back_starts_the_grid_again():
    grid = ClockDeadlines(10 * MS, 1000 * MS)
    grid.update(0)
    grid.update(50 * MS)
    assert grid.update(3 * MS) == [] and grid.restarts == 1
    assert grid.update(10 * MS) == [10 * MS]
    assert grid.update(25 * MS) == [20 * MS]


@pytest.mark.parametrize('kwargs, match', [
    (dict(period_ns=0, max_catch_up_ns=MS), 'period_ns'),
    (dict(period_ns=0.01, max_catch_up_ns=MS), 'period_ns'),
    (dict(period_ns=10 * MS, max_catch_up_ns=MS), 'at least one period'),
])
def test_clock_deadlines_refuse_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ClockDeadlines(**kwargs)
    with pytest.raises(ValueError, match='now_ns'):
        ClockDeadlines(MS, MS).update(-1)
