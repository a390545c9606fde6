"""Session-wide test setup: loopback-only DDS, a private ROS domain, per-test rclpy contexts.

Network safety comes first: discovery is forced to loopback (unless the caller set a range
explicitly) before anything can call ``rclpy.init``, and the session reserves a ROS_DOMAIN_ID
no other test session on this machine holds, so two runs never see each other's topics.
"""

import fcntl
import os
import tempfile

import pytest

from hexfft_interfaces import ensure_local_discovery

ensure_local_discovery()

_DOMAIN_LOCK_DIR = os.path.join(tempfile.gettempdir(), 'hexfft-ros-domains')
_domain_lock_file = None


def _reserve_domain_id():
    """Hold an exclusive lock on a per-domain file for the life of this process."""
    global _domain_lock_file
    os.makedirs(_DOMAIN_LOCK_DIR, exist_ok=True)
    start = os.getpid() % 200
    for offset in range(200):
        domain = 1 + (start + offset) % 200
        handle = open(os.path.join(_DOMAIN_LOCK_DIR, f'{domain}.lock'), 'w')  # noqa: SIM115
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _domain_lock_file = handle
        return domain
    raise RuntimeError(f'no free ROS_DOMAIN_ID in 1..200 (locks in {_DOMAIN_LOCK_DIR})')


if not os.environ.get('HEXFFT_KEEP_DOMAIN_ID'):
    os.environ['ROS_DOMAIN_ID'] = str(_reserve_domain_id())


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
