"""Start the hexfft graph from plain Python: ``python -m hexfft_bringup.run``.

This first version starts whichever hexfft nodes are installed so far, in one process, spins
them for ``--duration`` seconds (or until Ctrl-C), and says which parts of the closed loop are
not there yet. The closed-loop bringup (fake robot, gait manager, summary and plots) replaces it.
"""

import argparse
import importlib
import sys

from hexfft_interfaces import ensure_local_discovery

# (module, class) of each node of the graph, in start order.
NODES = (
    ('fake_robot', 'hexfft_bringup.fake_robot_node', 'FakeRobotNode'),
    ('cpg', 'hexfft_cpg.cpg_node', 'CpgNode'),
    ('perception', 'hexfft_perception.perception_node', 'PerceptionNode'),
    ('gait_manager', 'hexfft_bringup.gait_manager_node', 'GaitManagerNode'),
)


def available_nodes():
    """(key, class) of the nodes that exist in this installation, and the keys missing."""
    found, missing = [], []
    for key, module_name, class_name in NODES:
        try:
            module = importlib.import_module(module_name)
            found.append((key, getattr(module, class_name)))
        except (ImportError, AttributeError):
            missing.append(key)
    return found, missing


def main(argv=None):
    parser = argparse.ArgumentParser(description='Start the hexfft graph in one process.')
    parser.add_argument('--duration', type=float, default=3.0,
                        help='seconds to run (default 3; 0 = until Ctrl-C)')
    args = parser.parse_args(argv)
    ensure_local_discovery()
    found, missing = available_nodes()
    print(f'hexfft: nodes available: {[k for k, _ in found] or "none"}')
    if missing:
        print(f'hexfft: not built yet (the closed loop is unfinished): {missing}')
    if not found:
        return 0
    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

    rclpy.init()
    nodes = []
    executor = MultiThreadedExecutor()
    try:
        for _key, cls in found:
            nodes.append(cls())
            executor.add_node(nodes[-1])
        if args.duration > 0:
            end = nodes[0].get_clock().now().nanoseconds + int(args.duration * 1e9)
            while rclpy.ok() and nodes[0].get_clock().now().nanoseconds < end:
                executor.spin_once(timeout_sec=0.1)
        else:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
