"""Closed-loop sweep: unsafe footfalls closed loop vs open loop across hole periods.

``python -m hexfft_bringup.tools.bench_closed_loop [--spacings 0.09 0.10 ...] [--steps 50]``
runs the whole graph with the fake robot (noise on) once closed loop and once open loop (the
paper's fixed 10 cm step) per period, on a uniform field of ``steps + 30`` holes, each on a
fresh graph, and prints the table:
spacing, unsafe footfalls closed/open, least margin, mean estimate error, mean and median
photograph pause (robot time; the mean includes the first plan on the field, seconds long).
"""

import argparse
import os
import statistics
import sys

from hexfft_bringup.run import Graph, parse_args
from hexfft_interfaces import ensure_local_discovery
from hexfft_interfaces.network import reserve_domain_id


def run_once(argv, wall_timeout_s):
    graph = Graph(parse_args(['--quiet', *argv])).start()
    try:
        graph.wait(wall_timeout_s=wall_timeout_s)
    finally:
        summary = graph.finish()
    return summary


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--spacings', type=float, nargs='+',
                        default=[0.09, 0.10, 0.11, 0.12, 0.13])
    parser.add_argument('--steps', type=int, default=50)
    parser.add_argument('--open-steps', type=int, default=10,
                        help='steps of the open-loop baseline (it needs few to fail)')
    parser.add_argument('--domain', type=int, default=None,
                        help='ROS_DOMAIN_ID to use (default: $ROS_DOMAIN_ID, else one that no '
                             'other hexfft process on this machine holds)')
    args = parser.parse_args(argv)
    ensure_local_discovery()
    lock = None
    if args.domain is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    elif not os.environ.get('ROS_DOMAIN_ID'):
        # Two sweeps at once on one domain would drive each other's robots (a fixed default,
        # 87, did until this was found).
        domain, lock = reserve_domain_id()
        os.environ['ROS_DOMAIN_ID'] = str(domain)
    print(f'bench_closed_loop: ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}', flush=True)
    rows = []
    for spacing in args.spacings:
        # A uniform field long enough for the walk (a step crosses one period; the camera
        # looks about five holes ahead).
        common = ['--spacing', str(spacing), '--holes', str(max(args.steps, args.open_steps) + 30)]
        # Robot time runs at most as fast as the wall clock, slower on a busy machine.
        closed = run_once(common + ['--steps', str(args.steps)], 120 + 15 * args.steps)
        opened = run_once(common + ['--steps', str(args.open_steps), '--open-loop'],
                          120 + 15 * args.open_steps)
        errors = [abs(p - spacing) for p in closed['estimated_periods_m']]
        rows.append((spacing, closed, opened, statistics.mean(errors) if errors else float('nan')))
        print(f'{spacing:.3f} m: closed {closed["footfalls_in_holes"]}/{closed["footfalls"]} '
              f'in holes over {closed["steps"]} steps ({closed["outcome"]}: {closed["reason"]}); '
              f'open {opened["footfalls_in_holes"]}/{opened["footfalls"]} over '
              f'{opened["steps"]} steps', flush=True)
    print()
    print('| spacing (m) | steps closed | unsafe closed | least margin closed (mm) | '
          'blind steps | steps open | unsafe open | mean estimate error (mm) | '
          'mean photograph pause (s) | median pause (s) | '
          'made ahead: held / alternative / searched | closed-loop outcome |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|')
    for spacing, closed, opened, error in rows:
        pause = closed['mean_photograph_pause_s']
        median = closed.get('median_photograph_pause_s')
        outcome = closed['outcome'] if closed['outcome'] == 'done' else \
            f'{closed["outcome"]}: {closed["reason"]}'
        margin = closed['min_margin_m']
        margin = '-' if margin is None else f'{margin * 1e3:.1f}'
        print(f'| {spacing:.3f} | {closed["steps"]} | {closed["footfalls_in_holes"]} of '
              f'{closed["footfalls"]} | {margin} | {closed.get("blind_steps", 0)} | '
              f'{opened["steps"]} | '
              f'{opened["footfalls_in_holes"]} of {opened["footfalls"]} | {error * 1e3:.2f} | '
              f'{pause if pause is None else round(pause, 2)} | '
              f'{median if median is None else round(median, 2)} | '
              f'{closed.get("plans_ahead_taken", 0)} / {closed.get("alternatives_taken", 0)} / '
              f'{closed.get("plans_ahead_refused", 0)} | {outcome} |')
    if lock is not None:
        lock.close()  # the domain is free again
    return 0


if __name__ == '__main__':
    sys.exit(main())
