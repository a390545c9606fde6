"""Session-wide test setup: loopback-only DDS, a private ROS domain, per-test rclpy contexts.

Network safety comes first: discovery is forced to loopback (unless the caller set a range
explicitly) before anything can call ``rclpy.init``, and the session reserves a ROS_DOMAIN_ID
no other test session on this machine holds, so two runs never see each other's topics.
"""

import os

import pytest

from hexfft_interfaces import ensure_local_discovery
from hexfft_interfaces.network import reserve_domain_id

ensure_local_discovery()

# Held for the life of the session: the reserved domain stays ours.
_domain_lock_file = None

if not os.environ.get('HEXFFT_KEEP_DOMAIN_ID'):
    _domain, _domain_lock_file = reserve_domain_id()
    os.environ['ROS_DOMAIN_ID'] = str(_domain)


@pytest.fixture(autouse=True)
def _test_thread_scheduling_restored():
    """The test's thread back at the scheduling it had, should code under test have put it
    under SCHED_FIFO (a node that prioritises the thread its callback runs in, spun in the
    test's thread): later tests in the same worker must not run at real-time priority."""
    if not hasattr(os, 'sched_getscheduler'):
        yield
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    yield
    if (os.sched_getscheduler(0), os.sched_getparam(0)) != (policy, param):
        os.sched_setscheduler(0, policy, param)


@pytest.fixture
def ros_context():
    """A fresh, initialised rclpy Context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@pytest.fixture
def executor(ros_context):
    """A SingleThreadedExecutor bound to the test's context."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    try:
        yield ex
    finally:
        ex.shutdown(timeout_sec=5.0)


# Tests that measure rates, gaps or deadlines on the wall clock: `make test` runs them alone,
# after the rest (which runs on two workers), so no other test shares the cores with them.
SERIAL_FILES = frozenset({
    'tests/integration/test_hexa_closed_loop.py',
    'tests/interfaces/test_interfaces_spin.py',
    'tests/interfaces/test_interfaces_dds.py',
    'tests/bringup/test_bench_cpg.py',
    'tests/bringup/test_hexa_delivery.py',
    'tests/bringup/test_hexa_link.py',
    'tests/bringup/test_hexa_bridge_node.py',
    'tests/cpg/test_cpg_node.py',
})


def pytest_collection_modifyitems(config, items):
    """Mark the wall-clock rate tests ``serial``; put every other ROS test in one xdist group,
    so that under ``-n 2 --dist loadgroup`` one ROS graph runs at a time, beside the pure
    tests on the other worker."""
    root = config.rootpath
    for item in items:
        path = item.path.relative_to(root).as_posix()
        if path in SERIAL_FILES:
            item.add_marker(pytest.mark.serial)
        elif item.get_closest_marker('ros') is not None:
            item.add_marker(pytest.mark.xdist_group('ros_graph'))
