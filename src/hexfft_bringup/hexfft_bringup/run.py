"""Start the hexfft graph from plain Python: ``python -m hexfft_bringup.run``.

Interim version. By default it runs what exists of the closed loop in plain Python
(:mod:`hexfft_bringup.offline_demo`: calibration in the loop, period estimate from a rendered
camera frame, the CPG walking the fake robot) and prints a summary. ``--graph`` instead starts
whichever hexfft nodes are installed, in one process, for ``--duration`` seconds, and says which
are missing. The closed-loop ROS bringup (issue 5) is unfinished.
"""

import argparse
import importlib
import json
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
    parser.add_argument('--graph', action='store_true',
                        help='start the installed ROS nodes instead of the offline demo')
    parser.add_argument('--duration', type=float, default=3.0,
                        help='with --graph: seconds to run (default 3; 0 = until Ctrl-C)')
    parser.add_argument('--spacing', type=float, default=0.095,
                        help='hole period of the world (m, default the paper\'s 0.095)')
    parser.add_argument('--steps', type=int, default=10, help='steps to walk (default 10)')
    parser.add_argument('--summary', help='write the summary JSON here')
    args = parser.parse_args(argv)
    ensure_local_discovery()
    if not args.graph:
        from .offline_demo import run

        print('hexfft: the ROS closed loop is unfinished; running what exists, in plain Python')
        summary = run(period_m=args.spacing, steps=args.steps)
        print(json.dumps(summary, indent=2))
        if args.summary:
            with open(args.summary, 'w') as handle:
                json.dump(summary, handle, indent=2)
        return 0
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
