"""How much of a commanded turn the fake robot walks (no rclpy).

``python -m hexfft_bringup.tools.turn_response [--steps 0.095 0.11 0.13] [--turns 0.5 1 2]`` walks
the CPG controller (``config/cpg.yaml``) on the fake robot without noise, short of the holes,
and prints, per step length and turn per step, the body's yaw per step after the first
turning step, and its ratio to the turn asked for.

The CPG turns by striding the legs on the outside of the turn further and tilting each stance
line so that the front and rear feet also sweep sideways (``GaitKinematics.turn_slopes``):
together one rigid motion of the body, which the fake robot then walks (97-98 % of the turn;
on straight stance lines, before, 12-35 %: stance feet that move by different amounts fit no
rigid motion, and the fake robot's body followed their least-squares fit while the feet
strained or scrubbed). The heading hold (``gait_manager``) measures the heading at each
photograph and corrects what is left.
"""

import argparse
import math

import numpy as np

from hexfft_bringup.sim.simulation import build_simulation
from hexfft_bringup.sim.world import StartPose

DT_S = 0.01  # CPG tick (s)


def turn_response(step_length_m, turn_rad, steps=4, controller=None):
    """Yaw the fake robot walks per step for a commanded turn per step.

    Parameters
    ----------
    step_length_m : float
        Step length (m).
    turn_rad : float
        Commanded turn per step (rad, + counter-clockwise).
    steps : int
        Steps measured, after two straight steps and one turning step (the legs take up a new
        stroke during their swings, so the first turning step walks part of it).
    controller : hexfft_cpg.controller.GaitController, optional
        Default: configured from ``config/cpg.yaml``.

    Returns
    -------
    float
        Mean body yaw per measured step (rad).
    """
    from hexfft_cpg.controller import GaitController
    from hexfft_cpg.controller_config import controller_config_from_file
    from hexfft_cpg.kinematics import load_hexa_model

    if steps < 1:
        raise ValueError(f'steps must be >= 1, got {steps}')
    cpg = controller or GaitController(load_hexa_model(), controller_config_from_file())
    # 2 m short of the first hole: no foot meets one.
    sim = build_simulation(noise=False, initial_q=cpg.ready_q,
                           start=StartPose(gap_offset_m=-2.0))
    robot = sim.robot

    def walk(count, turn):
        cpg.set_stroke_request(step_length_m, np.zeros(6), turn)
        cpg.command('walk', count)
        robot.set_command(cpg.tick())
        robot.advance(DT_S)
        while cpg.state_name != 'standing':
            robot.set_command(cpg.tick())
            robot.advance(DT_S)

    def yaw():
        pose = robot.body_transform
        return math.atan2(pose[1, 0], pose[0, 0])

    walk(2, 0.0)
    walk(1, turn_rad)
    before = yaw()
    walk(steps, turn_rad)
    return (yaw() - before) / steps


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steps', type=float, nargs='+', default=[0.095, 0.11, 0.13],
                        metavar='M', help='step lengths (m)')
    parser.add_argument('--turns', type=float, nargs='+', default=[0.5, 1.0, 2.0],
                        metavar='DEG', help='turns per step (degrees)')
    args = parser.parse_args(argv)
    print('| step (m) | turn asked (deg/step) | turn walked (deg/step) | walked / asked |')
    print('|---|---|---|---|')
    for step in args.steps:
        for turn in args.turns:
            walked = math.degrees(turn_response(step, math.radians(turn)))
            print(f'| {step:.3f} | {turn:+.2f} | {walked:+.3f} | {walked / turn:.0%} |',
                  flush=True)


if __name__ == '__main__':
    main()
