"""Helpers for tests: spin or wait against deadlines, wait for discovery instead of sleeping.

:func:`spin_until` drives an executor from the test's thread; :func:`wait_until` is for when
something else does the work (an :class:`hexfft_interfaces.ros.ExecutorSet` spinning in its own
threads, as ``hexfft_bringup.run`` spins the graph, or a child process). Both return whether the
predicate became true before the deadline: the test asserts on that, never on how long it took.
"""

import time


def spin_until(executor, predicate, timeout_s=5.0, step_s=0.01):
    """Spin ``executor`` until ``predicate()`` is true or ``timeout_s`` passes.

    Returns
    -------
    bool
        Whether the predicate became true before the deadline.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            return False
        executor.spin_once(timeout_sec=min(step_s, remaining))


def wait_until(predicate, timeout_s=5.0, step_s=0.01):
    """Poll ``predicate()`` every ``step_s`` until it is true or ``timeout_s`` passes (while
    other threads or processes spin).

    Returns
    -------
    bool
        Whether the predicate became true before the deadline (checked once more at it).
    """
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            return predicate()
        time.sleep(step_s)
    return True


def wait_for_subscribers(executor, publisher, count=1, timeout_s=5.0):
    """Spin until ``publisher`` has matched at least ``count`` subscriptions."""
    return spin_until(executor, lambda: publisher.get_subscription_count() >= count, timeout_s)


def wait_for_publishers(executor, subscription, count=1, timeout_s=5.0):
    """Spin until ``subscription`` has matched at least ``count`` publishers."""
    return spin_until(executor, lambda: subscription.get_publisher_count() >= count, timeout_s)


class Collector:
    """Subscription callback that keeps every message it receives (with receive times)."""

    def __init__(self):
        self.messages = []
        self.receive_times = []

    def __call__(self, msg):
        self.messages.append(msg)
        self.receive_times.append(time.monotonic())

    @property
    def last(self):
        return self.messages[-1] if self.messages else None

    def __len__(self):
        return len(self.messages)
