"""Helpers for node parameter tests: set and describe through the parameter services, as
``ros2 param set`` and ``ros2 param describe`` do."""

import subprocess
import sys

from ros_helpers import spin_until


class RemoteParameters:
    """``AsyncParameterClient`` of ``target`` on ``client_node``, spun on ``executor``."""

    def __init__(self, executor, client_node, target, timeout_s=10.0):
        from rclpy.parameter_client import AsyncParameterClient

        self.executor = executor
        self.timeout_s = timeout_s
        self.client = AsyncParameterClient(client_node, target)
        assert self.client.wait_for_services(timeout_sec=timeout_s), f'{target}: no services'

    def _wait(self, future):
        assert spin_until(self.executor, future.done, self.timeout_s)
        return future.result()

    def set(self, name, value):
        """The ``SetParametersResult`` (``successful``, ``reason``) of one set."""
        from rclpy.parameter import Parameter

        return self._wait(self.client.set_parameters([Parameter(name, value=value)])).results[0]

    def describe(self, name):
        return self._wait(self.client.describe_parameters([name])).descriptors[0]


def assert_refused(result, *needles):
    assert not result.successful
    for needle in needles:
        assert needle in result.reason, result.reason


def run_module_expecting_exit_2(module, *ros_args, timeout_s=120.0):
    """Run ``python -m module --ros-args ...``: exit status 2, one line on stderr, no traceback.

    Returns the line.
    """
    done = subprocess.run([sys.executable, '-m', module, '--ros-args', *ros_args],
                          capture_output=True, text=True, timeout=timeout_s, check=False)
    assert done.returncode == 2, done.stderr
    assert 'Traceback' not in done.stderr + done.stdout, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    return lines[0]
