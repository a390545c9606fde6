"""Identify the robot's servo model from a recording, for the gait manager's twin.

Run ``python -m hexfft_bringup.tools.identify_servo RECORDING [--write FILE]`` on a rosbag2
directory of a walk (``python -m hexfft_bringup.run --record DIR``, or ``ros2 bag record`` of
``/joint_commands`` and ``/joint_states``). It fits the first-order lag and slew limit of the
twin's servo model (:mod:`hexfft_cpg.servo_identification`) to the recorded commands and
read-back, prints the fit beside the error of a twin without servo model, and with ``--write``
writes the gait manager's ``twin_servo_time_constant_s`` and ``twin_servo_slew_rate_rad_s`` as
a parameter file for ``run --params FILE``.

A robot whose read-back echoes its commands (a HEXA skill) cannot be identified this way; the
tool says so and exits 1. A recording it cannot use: one line, exit 2.
"""

import argparse
import math
import pathlib
import sys

import numpy as np
import yaml

from hexfft_cpg.servo_identification import identify_servo
from hexfft_interfaces import topics
from hexfft_interfaces.joints import array_from_joint_state
from hexfft_interfaces.stamps import stamp_to_seconds


def read_joints(path):
    """Commands and read-back of a recording, by header stamp.

    Parameters
    ----------
    path : str or pathlib.Path
        rosbag2 directory.

    Returns
    -------
    dict
        ``'commands'`` and ``'states'``: each ``(t, q)`` with t shape (n,) in s (header
        stamps, sorted, duplicates dropped) and q shape (n, 18) rad in canonical joint order.

    Raises
    ------
    ValueError
        For a directory that is no recording or lacks one of the two topics.
    """
    from rosbags.highlevel import AnyReader

    path = pathlib.Path(path)
    if not path.is_dir():
        raise ValueError(f'{path} is not a rosbag2 directory')
    names = {topics.JOINT_COMMANDS.name: 'commands', topics.JOINT_STATES.name: 'states'}
    rows = {'commands': [], 'states': []}
    with AnyReader([path]) as reader:
        connections = [c for c in reader.connections if c.topic.lstrip('/') in names]
        for conn, _, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, conn.msgtype)
            try:
                q = array_from_joint_state(msg).ravel()
            except ValueError:
                continue  # not an 18-joint state: not ours to fit
            rows[names[conn.topic.lstrip('/')]].append((stamp_to_seconds(msg.header.stamp), q))
    out = {}
    for kind, samples in rows.items():
        if len(samples) < 10:
            topic = next(t for t, k in names.items() if k == kind)
            raise ValueError(f'{path}: {len(samples)} messages on /{topic}; a walk with both '
                             f'/{topics.JOINT_COMMANDS.name} and /{topics.JOINT_STATES.name} '
                             f'is needed')
        samples.sort(key=lambda row: row[0])
        t = np.array([s[0] for s in samples])
        keep = np.concatenate([[True], np.diff(t) > 0])
        out[kind] = (t[keep], np.array([s[1] for s in samples])[keep])
    return out


def parameters_file(fit):
    """The gait manager's ``ros__parameters`` for a fit (a slew limit never reached: 0)."""
    slew = 0.0 if math.isinf(fit.slew_rate_rad_s) else round(fit.slew_rate_rad_s, 3)
    return {'gait_manager': {'ros__parameters': {
        'twin_servo_time_constant_s': round(fit.time_constant_s, 4),
        'twin_servo_slew_rate_rad_s': slew}}}


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m hexfft_bringup.tools.identify_servo',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('recording', help='rosbag2 directory with /joint_commands and '
                                          '/joint_states')
    parser.add_argument('--write', metavar='FILE', help="write the gait manager's twin servo "
                                                        'parameters here (YAML)')
    args = parser.parse_args(argv)
    try:
        joints = read_joints(args.recording)
        fit = identify_servo(*joints['commands'], *joints['states'])
    except (ValueError, OSError) as exc:
        print(f'identify_servo: {exc}', file=sys.stderr)
        return 2
    except Exception as exc:  # rosbags' own errors for a damaged recording
        print(f'identify_servo: cannot read {args.recording}: {exc}', file=sys.stderr)
        return 2
    print(f'servo model: {fit.describe()}')
    if fit.echo:
        return 1
    if args.write:
        path = pathlib.Path(args.write)
        path.write_text('# The twin servo model identified by hexfft_bringup.tools.'
                        f'identify_servo from {args.recording}\n'
                        + yaml.safe_dump(parameters_file(fit), sort_keys=False))
        print(f'wrote {path} (python -m hexfft_bringup.run --params {path})')
    return 0


if __name__ == '__main__':
    sys.exit(main())
