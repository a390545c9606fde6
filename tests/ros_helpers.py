"""Helpers for ROS tests: spin against deadlines, wait for discovery instead of sleeping."""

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
