"""Clock sync between the bridge and the HEXA skill: NTP-style offset estimation (pure, no I/O).

The bridge sends ``time_sync`` with its clock ``t0``; the skill notes ``t1`` on receipt and
``t2`` just before it replies; the bridge notes ``t3`` when the reply arrives. With ``theta`` the
skill's clock minus the bridge's and ``d_out``, ``d_in`` the one-way delays,

    t1 - t0 = theta + d_out,    t3 - t2 = -theta + d_in,

so one sample gives the round-trip delay ``delta = (t3 - t0) - (t2 - t1) = d_out + d_in`` and the
offset estimate ``theta_hat = ((t1 - t0) + (t2 - t3)) / 2 = theta + (d_out - d_in) / 2``, whose
error is at most ``delta / 2`` whatever the asymmetry. The estimate is taken from the sample of
least delay among the most recent ones (a queued message only ever adds delay), so the error
bound is ``min delta / 2`` over the window; refreshing the window keeps up with clock drift.
Not modelled: a rate difference between the two clocks (quartz, ~50 ppm: 0.5 ms over a 10 s
window), which the sliding window bounds rather than estimates.
"""

import collections
import math

__all__ = ['ClockSample', 'ClockOffsetEstimator', 'ClockSync', 'sample_from_times']

ClockSample = collections.namedtuple('ClockSample', 't3 offset_s delay_s')
"""One sync exchange: ``t3`` (bridge clock of the reply, s), offset (skill - bridge, s) and
round-trip delay (s)."""


def sample_from_times(t0, t1, t2, t3):
    """Offset and round-trip delay of one exchange.

    Parameters
    ----------
    t0, t3 : float
        Bridge clock (s): ping sent, reply received.
    t1, t2 : float
        Skill clock (s): ping received, reply sent.

    Returns
    -------
    ClockSample

    Raises
    ------
    ValueError
        For a non-finite time, a reply before its ping (``t3 < t0``), a reply sent before the
        ping arrived (``t2 < t1``) or a negative round trip (the skill took longer than the
        whole exchange: times from another clock).
    """
    times = (t0, t1, t2, t3)
    if not all(isinstance(t, (int, float)) and math.isfinite(t) for t in times):
        raise ValueError(f'clock sync times must be finite numbers, got {times}')
    if t3 < t0 or t2 < t1:
        raise ValueError(f'clock sync times out of order: t0={t0}, t1={t1}, t2={t2}, t3={t3}')
    delay = (t3 - t0) - (t2 - t1)
    if delay < 0:
        raise ValueError(f'clock sync round trip is negative ({delay:.6f} s): the skill spent '
                         f'longer on the reply than the whole exchange took')
    return ClockSample(float(t3), ((t1 - t0) + (t2 - t3)) / 2.0, delay)


class ClockOffsetEstimator:
    """Skill-minus-bridge clock offset from the least-delay sample of a sliding window.

    Parameters
    ----------
    window : int
        How many recent samples are kept (the oldest falls out when a new one comes).
    max_delay_s : float
        Samples with a longer round trip are refused (they bound the offset too loosely).

    Attributes
    ----------
    rejected : int
        Samples refused (out of order or too slow).
    """

    def __init__(self, window=16, max_delay_s=0.5):
        if int(window) < 1:
            raise ValueError(f'window must be >= 1, got {window!r}')
        if not (math.isfinite(max_delay_s) and max_delay_s > 0):
            raise ValueError(f'max_delay_s must be finite and > 0, got {max_delay_s!r}')
        self.window = int(window)
        self.max_delay_s = float(max_delay_s)
        self._samples = collections.deque(maxlen=self.window)
        self._best = None
        self.rejected = 0

    def reset(self):
        """Forget every sample (a new session: the skill's clock may have restarted)."""
        self._samples.clear()
        self._best = None
        self.rejected = 0

    def add(self, t0, t1, t2, t3):
        """Add one exchange (see :func:`sample_from_times` for the arguments).

        Returns
        -------
        bool
            Whether the sample was kept (False: out of order or slower than ``max_delay_s``).
        """
        try:
            sample = sample_from_times(t0, t1, t2, t3)
        except ValueError:
            self.rejected += 1
            return False
        if sample.delay_s > self.max_delay_s:
            self.rejected += 1
            return False
        self._samples.append(sample)
        self._best = min(self._samples, key=lambda s: s.delay_s)
        return True

    @property
    def ready(self):
        """Whether there is an estimate."""
        return self._best is not None

    @property
    def samples(self):
        """The kept samples, oldest first (list of :class:`ClockSample`)."""
        return list(self._samples)

    @property
    def offset_s(self):
        """Skill clock minus bridge clock (s), or None before the first sample."""
        return None if self._best is None else self._best.offset_s

    @property
    def delay_s(self):
        """Round trip of the sample in use (s), or None."""
        return None if self._best is None else self._best.delay_s

    @property
    def error_bound_s(self):
        """Largest possible error of :attr:`offset_s` (half the round trip in use, s), or None."""
        return None if self._best is None else self._best.delay_s / 2.0

    def to_local(self, t_remote):
        """A skill time (s) on the bridge's clock (s), or None before the first sample."""
        if self._best is None:
            return None
        return float(t_remote) - self._best.offset_s


class ClockSync:
    """When to ping, which pings are outstanding, and the estimate (the bridge side).

    Parameters
    ----------
    period_s : float
        Ping period once ``window`` samples were collected.
    initial_period_s : float
        Faster pings at the start of a session, until the window is full.
    window : int
        Samples the estimate chooses from (:class:`ClockOffsetEstimator`).
    max_delay_s : float
        Slower exchanges are ignored; a ping unanswered this long is forgotten.

    Attributes
    ----------
    estimator : ClockOffsetEstimator
    counters : collections.Counter
        ``pings``, ``replies``, ``unmatched`` (reply to no outstanding ping), ``rejected``.
    """

    def __init__(self, period_s=1.0, initial_period_s=0.1, window=16, max_delay_s=0.5):
        for name, value in (('period_s', period_s), ('initial_period_s', initial_period_s)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
        self.period_s = float(period_s)
        self.initial_period_s = float(initial_period_s)
        self.estimator = ClockOffsetEstimator(window, max_delay_s)
        self.counters = collections.Counter()
        self._pending = {}
        self._last_ping = None

    def reset(self):
        """A new session: no estimate, no outstanding ping, ping soon."""
        self.estimator.reset()
        self._pending.clear()
        self._last_ping = None

    def due(self, now):
        """Whether a ping should go out at bridge time ``now`` (s)."""
        if self._last_ping is None:
            return True
        full = len(self.estimator.samples) >= self.estimator.window
        return now - self._last_ping >= (self.period_s if full else self.initial_period_s)

    def requested(self, now):
        """A ping was queued at bridge time ``now`` (s): not due again before its period."""
        self._last_ping = float(now)

    def sent(self, seq, t0):
        """Record that ping ``seq`` left at bridge time ``t0`` (s)."""
        self._last_ping = t0
        horizon = t0 - self.estimator.max_delay_s
        for old in [s for s, t in self._pending.items() if t < horizon]:
            del self._pending[old]
        self._pending[int(seq)] = float(t0)
        self.counters['pings'] += 1

    def on_reply(self, seq, t0, t1, t2, t3):
        """A ``time_sync_reply`` arrived at bridge time ``t3``; returns whether it was used."""
        expected = self._pending.pop(int(seq), None)
        if expected is None or not abs(expected - t0) <= 1e-6:  # t0 is echoed, JSON round trip
            self.counters['unmatched'] += 1
            return False
        self.counters['replies'] += 1
        if not self.estimator.add(expected, t1, t2, t3):
            self.counters['rejected'] += 1
            return False
        return True
