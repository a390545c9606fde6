"""The CPG's tick sources, without rclpy: a deadline thread (system time) and the deadlines a
clock crossed (simulated time).

:class:`DeadlineTicker` calls a function on a fixed grid of absolute deadlines, in a thread of
its own; it drives cpg_node's 100 Hz tick under system time. Why not an
rclpy timer there: a timer's wake-up returns from the executor's wait set into several hundred
lines of executor Python per tick (wait-set rebuild, task, callback dispatch), and every one of
those stretches can lose the GIL to a CPU-bound thread of the same process (a perception
node) for up to ``sys.getswitchinterval()``. This thread sleeps on a monotonic-clock semaphore
(GIL released), wakes, takes the GIL once and runs the tick.

Deadlines lie on a grid of one period from the start and a late tick runs at once. What
happens to deadlines missed altogether (a stall of a period or more) is ``max_catch_up_s``:

- 0: rcl's timer rule (``rcl_timer_call``): every missed deadline is skipped (and counted),
  so a process that holds the thread back publishes fewer than ``1 / period`` ticks a second;
- above 0 (cpg_node's ``tick_catch_up_s``): as :class:`ClockDeadlines` under simulated
  time, each missed deadline is ticked, one after the other at once (counted in ``late``),
  so the ticks per second stay ``1 / period`` through short stalls; only deadlines more than
  ``max_catch_up_s`` old when the thread wakes are skipped (a long stall must not release a
  long burst). The tick reads the deadline it serves from :attr:`DeadlineTicker.deadline`.

Optionally the thread asks for SCHED_FIFO (:func:`set_fifo_priority`): on a loaded machine a
woken thread can otherwise wait several milliseconds for a core before it even queues for the
GIL.

Optionally (``spin_s``) it wakes that much before each deadline and spins on the clock up to
it. The spin holds the GIL, and another thread can take it only after waiting
``sys.getswitchinterval()`` (5 ms), longer than the spin: so the queue for the GIL, which a
CPU-bound thread of the same process (perception's worker) makes 0.1-1 ms long at a wake-up,
is passed before the deadline instead of after it. It costs up to ``spin_s`` of CPU per tick,
and that thread waits for the GIL as long.

:class:`ClockDeadlines` drives the tick under ``use_sim_time``, from the ``/clock`` messages
themselves: each reading yields every deadline of the grid ``k * period`` it crossed, in order,
so there is exactly one tick per period of simulated time however late a reading is handled
and however far apart two readings are. An rcl timer on the ROS clock does not: when the clock
has moved two or more periods past its deadline by the time the timer runs (a busy process,
several ``/clock`` messages taken at once, one dropped by best-effort delivery) it runs once and
skips the rest, as under system time; the node then integrates less time than the simulation
ran (measured in a 5-step run: 968 commands for 1076 clock steps of 10 ms).
"""

from __future__ import annotations

import math
import threading
import time

from hexfft_interfaces.realtime import set_fifo_priority

__all__ = ['ClockDeadlines', 'DeadlineTicker', 'catch_up_deadline', 'next_deadline',
           'set_fifo_priority']


def next_deadline(deadline, now, period):
    """The deadline after ``deadline`` by rcl's timer rule, and how many were skipped.

    Parameters
    ----------
    deadline : float
        The deadline just served (s, any monotonic clock).
    now : float
        The time the tick starts (s, same clock).
    period : float
        Grid period (s), > 0.

    Returns
    -------
    (float, int)
        The next deadline (on the grid ``deadline + k * period``, and not before ``now``
        unless it is the very next one) and the number of grid points skipped: 0 when the
        next deadline is still ahead, else ``ceil((now - (deadline + period)) / period)``.

    Raises
    ------
    ValueError
        If ``period`` is not a positive finite number.
    """
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f'period must be a positive number of seconds, got {period!r}')
    following = deadline + period
    if now <= following:
        return following, 0
    skipped = math.ceil((now - following) / period)
    return following + skipped * period, skipped


def catch_up_deadline(deadline, now, period, max_catch_up):
    """The deadline to serve after ``deadline`` when missed deadlines are caught up.

    Parameters
    ----------
    deadline : float
        The deadline just served (s, any monotonic clock).
    now : float
        The time the tick starts (s, same clock).
    period : float
        Grid period (s), > 0.
    max_catch_up : float
        Oldest a missed deadline may be at ``now`` and still be served (s, >= 0); 0 gives
        :func:`next_deadline` (rcl's rule: none is served).

    Returns
    -------
    (float, int)
        The next deadline to serve (on the grid ``deadline + k * period``; in the past when it
        is a missed one still to catch up) and the number of grid points skipped: those older
        than ``max_catch_up`` at ``now``.

    Raises
    ------
    ValueError
        If ``period`` is not a positive finite number or ``max_catch_up`` is negative.
    """
    if not (math.isfinite(max_catch_up) and max_catch_up >= 0):
        raise ValueError(f'max_catch_up must be >= 0 s, got {max_catch_up!r}')
    if max_catch_up == 0:
        return next_deadline(deadline, now, period)
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f'period must be a positive number of seconds, got {period!r}')
    following = deadline + period
    age = now - following
    if age <= max_catch_up:
        return following, 0
    skipped = math.floor((age - max_catch_up) / period) + 1
    return following + skipped * period, skipped


class DeadlineTicker:
    """Call ``tick()`` at ``start + k * period_s`` (``time.monotonic``) in a daemon thread.

    Parameters
    ----------
    period_s : float
        Grid period (s), > 0.
    tick : callable
        Called with no arguments; an exception stops the ticker (kept in :attr:`error`, then
        re-raised in the thread so ``threading.excepthook`` reports it).
    priority : int, optional
        SCHED_FIFO priority for the thread (0: normal scheduling); see
        :func:`set_fifo_priority`.
    on_priority_refused : callable, optional
        Called once in the thread with the reason when ``priority`` could not be applied.
    name : str
        Thread name.
    spin_s : float
        Wake this long before each deadline and spin to it holding the GIL (0: sleep to the
        deadline). Must be below the period.
    clock : callable, optional
        Monotonic time in seconds (tests pass a fake one).
    wait : callable, optional
        ``wait(seconds) -> bool`` sleeps and returns True when the ticker was stopped
        meanwhile (default: the stop event's ``wait``; tests pass a fake one).
    max_catch_up_s : float
        Missed deadlines up to this old when the thread wakes are ticked one by one (s,
        >= 0; 0: skipped, rcl's rule; see the module docstring).

    Attributes
    ----------
    ticks : int
        Calls of ``tick`` so far.
    deadline : float or None
        The deadline the running (or last) tick serves (``clock`` s).
    late : int
        Ticks that ran a whole period or more after their deadline (caught up).
    skipped : int
        Deadlines never ticked: missed by a whole period or more under rcl's rule, or older
        than ``max_catch_up_s``.
    priority : int
        The SCHED_FIFO priority in force (0 until the thread applied one, or when refused).
    error : BaseException or None
        What stopped the ticker, if ``tick`` raised.
    """

    def __init__(self, period_s, tick, priority=0, on_priority_refused=None, name='ticker',
                 clock=time.monotonic, wait=None, spin_s=0.0, max_catch_up_s=0.0):
        if not (isinstance(period_s, (int, float)) and math.isfinite(period_s) and
                period_s > 0):
            raise ValueError(f'period_s must be a positive number of seconds, got {period_s!r}')
        if isinstance(priority, bool) or not isinstance(priority, int) or \
                not 0 <= priority <= 99:
            raise ValueError(f'priority must be an integer 0-99, got {priority!r}')
        if isinstance(spin_s, bool) or not isinstance(spin_s, (int, float)) or \
                not math.isfinite(spin_s) or not 0.0 <= spin_s < period_s:
            raise ValueError(f'spin_s must be >= 0 s and below the period {period_s} s, got '
                             f'{spin_s!r}')
        if isinstance(max_catch_up_s, bool) or not isinstance(max_catch_up_s, (int, float)) or \
                not math.isfinite(max_catch_up_s) or max_catch_up_s < 0:
            raise ValueError(f'max_catch_up_s must be >= 0 s, got {max_catch_up_s!r}')
        self.period_s = float(period_s)
        self.spin_s = float(spin_s)
        self.max_catch_up_s = float(max_catch_up_s)
        self._tick = tick
        self._requested_priority = priority
        self._on_priority_refused = on_priority_refused
        self._clock = clock
        self._stop = threading.Event()
        self._wait = wait if wait is not None else self._stop.wait
        self._thread = threading.Thread(target=self.run, name=name, daemon=True)
        self.ticks = 0
        self.deadline = None
        self.late = 0
        self.skipped = 0
        self.priority = 0
        self.error = None

    def start(self):
        """Start the thread; the first tick is one period from now."""
        self._thread.start()
        return self

    def stop(self, timeout_s=5.0):
        """Stop ticking and join the thread (unless called from it).

        Returns
        -------
        bool
            Whether the thread has finished.
        """
        self._stop.set()
        thread = self._thread
        if thread.ident is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout_s)
        return not thread.is_alive()

    @property
    def stopped(self):
        """Whether :meth:`stop` was called."""
        return self._stop.is_set()

    def is_alive(self):
        """Whether the thread runs."""
        return self._thread.is_alive()

    def run(self):
        """The thread's loop (public so tests can drive it with a fake clock and wait)."""
        applied, reason = set_fifo_priority(self._requested_priority)
        self.priority = applied
        if reason and self._on_priority_refused is not None:
            self._on_priority_refused(reason)
        period, spin, catch_up = self.period_s, self.spin_s, self.max_catch_up_s
        clock = self._clock
        deadline = clock() + period
        while not self._stop.is_set():
            delay = deadline - spin - clock()
            if delay > 0 and self._wait(delay):
                return
            if self._stop.is_set():
                return
            if spin > 0.0:
                while clock() < deadline:  # holds the GIL to the deadline (see module doc)
                    pass
            # As rcl_timer_call: the next deadline is fixed when the tick starts, so a tick that
            # overran it is followed at once by the next one, not by a skip.
            now = self._clock()
            self.deadline = deadline
            self.late += now - deadline >= period
            deadline, skipped = catch_up_deadline(deadline, now, period, catch_up)
            self.skipped += skipped
            try:
                self._tick()
            except BaseException as exc:
                self.error = exc
                raise
            self.ticks += 1


class ClockDeadlines:
    """The deadlines ``k * period_ns`` that a clock crossed, from its readings (no thread).

    Each :meth:`update` with a new reading returns the deadlines in ``(previous reading,
    reading]``, oldest first, so a consumer that ticks once per deadline ticks exactly once per
    period of that clock, whatever the steps between readings. Times are integer nanoseconds
    (a ROS ``builtin_interfaces/Time``), so the grid does not drift.

    - The first reading (and the first after the clock went back) only sets where the grid
      starts: deadlines after it are served.
    - A reading that moved back (a restarted simulation, a replayed recording looping) starts
      the grid again from there and is counted in :attr:`restarts`.
    - A jump longer than ``max_catch_up_ns`` serves only its last deadline and counts the
      others in :attr:`skipped` (a seek in a replayed recording must not release a burst of
      thousands of ticks).

    Parameters
    ----------
    period_ns : int
        Grid period (ns), > 0.
    max_catch_up_ns : int
        Longest stretch of missed deadlines still served one by one (ns), >= ``period_ns``.

    Attributes
    ----------
    served : int
        Deadlines returned so far.
    late : int
        Of those, the ones returned a whole period or more after they passed (the reading came
        late or the one before it was missed): the ticks a timer would have skipped.
    skipped : int
        Deadlines dropped by a jump beyond ``max_catch_up_ns``.
    restarts : int
        Readings that went back in time.
    last_ns : int or None
        The latest reading.
    """

    def __init__(self, period_ns, max_catch_up_ns):
        for name, value in (('period_ns', period_ns), ('max_catch_up_ns', max_catch_up_ns)):
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f'{name} must be a positive integer of nanoseconds, got '
                                 f'{value!r}')
        if max_catch_up_ns < period_ns:
            raise ValueError(f'max_catch_up_ns ({max_catch_up_ns}) must be at least one period '
                             f'({period_ns} ns)')
        self.period_ns = period_ns
        self.max_catch_up_ns = max_catch_up_ns
        self._next_ns = None
        self.last_ns = None
        self.served = 0
        self.late = 0
        self.skipped = 0
        self.restarts = 0

    @property
    def next_ns(self):
        """The next deadline to serve (ns), or None before the first reading."""
        return self._next_ns

    def _start(self, now_ns):
        self._next_ns = (now_ns // self.period_ns + 1) * self.period_ns

    def update(self, now_ns):
        """The deadlines crossed since the last reading, given the clock reads ``now_ns``.

        Parameters
        ----------
        now_ns : int
            Clock reading (ns since the clock's epoch, >= 0).

        Returns
        -------
        list of int
            Deadlines (ns), increasing; empty when none was crossed.
        """
        if isinstance(now_ns, bool) or not isinstance(now_ns, int) or now_ns < 0:
            raise ValueError(f'now_ns must be a non-negative integer, got {now_ns!r}')
        previous, self.last_ns = self.last_ns, now_ns
        if previous is None or now_ns < previous:
            self.restarts += previous is not None
            self._start(now_ns)
            return []
        period, first = self.period_ns, self._next_ns
        if now_ns < first:
            return []
        due = (now_ns - first) // period + 1
        if now_ns - first >= self.max_catch_up_ns:
            self.skipped += due - 1
            first += (due - 1) * period
            due = 1
        deadlines = [first + k * period for k in range(due)]
        self._next_ns = deadlines[-1] + period
        self.served += due
        self.late += sum(1 for deadline in deadlines if now_ns - deadline >= period)
        return deadlines
