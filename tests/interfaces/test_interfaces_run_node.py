"""run_node: the shared main() of every node (init, spin, clean shutdown, config errors)."""

import pytest

from hexfft_interfaces.ros import run_node


class BadParameterNode:
    def __init__(self):
        raise ValueError('rate_hz must be positive, got -1')


@pytest.mark.ros
def test_a_configuration_error_exits_2_with_the_message(capsys):
    import rclpy

    assert run_node(BadParameterNode, args=[], config_errors=(ValueError,)) == 2
    assert 'BadParameterNode: rate_hz must be positive' in capsys.readouterr().err
    assert not rclpy.ok()


@pytest.mark.ros
def test_other_errors_are_not_swallowed():
    with pytest.raises(ValueError):
        run_node(BadParameterNode, args=[], config_errors=())
