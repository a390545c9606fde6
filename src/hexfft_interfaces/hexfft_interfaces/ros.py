"""Small helpers that create publishers and subscriptions from a :class:`TopicSpec`."""


def create_publisher(node, spec, **kwargs):
    """``node.create_publisher`` with the spec's type, name and QoS."""
    return node.create_publisher(spec.msg_type, spec.name, spec.qos, **kwargs)


def create_subscription(node, spec, callback, **kwargs):
    """``node.create_subscription`` with the spec's type, name and QoS."""
    return node.create_subscription(spec.msg_type, spec.name, callback, spec.qos, **kwargs)


def run_node(node_class, args=None, config_errors=(), multithreaded=False):
    """The body of every hexfft node's ``main()``: init, spin, clean shutdown.

    Applies the loopback discovery default before ``rclpy.init``, spins one ``node_class()``
    until Ctrl-C or external shutdown, then destroys the node and calls
    ``rclpy.try_shutdown()``. A configuration error (one of ``config_errors``, raised by the
    node's constructor) is printed without a traceback and gives exit status 2.

    Parameters
    ----------
    node_class : callable
        Builds the node (no arguments).
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.
    config_errors : tuple of type
        Exceptions that mean "bad parameters".
    multithreaded : bool
        Spin with a ``MultiThreadedExecutor`` (for nodes with several callback groups).

    Returns
    -------
    int
        Exit status: 0, or 2 for a configuration error.
    """
    import sys

    import rclpy
    from rclpy.executors import (
        ExternalShutdownException,
        MultiThreadedExecutor,
        SingleThreadedExecutor,
    )

    from .network import ensure_local_discovery

    ensure_local_discovery()
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = node_class()
        executor = MultiThreadedExecutor() if multithreaded else SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except tuple(config_errors) as exc:
        name = getattr(node_class, '__name__', 'node')
        print(f'{name}: {exc}', file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status
