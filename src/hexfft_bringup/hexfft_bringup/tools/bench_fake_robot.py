"""Benchmark of the fake robot core: how much faster than real time it simulates.

Prints the real-time factor (simulated seconds per wall second) of the pure core standing and
walking a tripod gait, and the camera's cost per frame, all measured in the same run:

    python -m hexfft_bringup.tools.bench_fake_robot [--seconds 10]

The walking load is a joint trajectory solved beforehand with the HEXA model's inverse
kinematics (stance feet straight back, swing on a half-sine), so the timing is the simulation's
alone. Figures depend on the machine; compare ratios, not absolute times.
"""

import argparse
import math
import time

import numpy as np

from hexfft_bringup.sim.simulation import build_simulation
from hexfft_bringup.sim.world import StartPose

TICK_S = 0.01


def tripod_trajectory(model, step_length_m=0.095, cycle_s=1.0, lift_m=0.02):
    """Joint commands (K, 6, 3) rad for one tripod-gait cycle sampled every TICK_S."""
    neutral = model.feet_at_yaw(model.hip_yaw)
    ticks = round(cycle_s / TICK_S)
    stroke = step_length_m / 2.0
    feet = np.repeat(neutral[None], ticks, axis=0)
    for k in range(ticks):
        for leg in range(6):
            p = (k / ticks + (0.0 if leg in (0, 3, 4) else 0.5)) % 1.0
            if p < 0.5:
                s = p / 0.5
                feet[k, leg, 0] += -stroke / 2 + stroke * (0.5 - 0.5 * math.cos(math.pi * s))
                feet[k, leg, 2] += lift_m * math.sin(math.pi * s)
            else:
                feet[k, leg, 0] += stroke / 2 - stroke * (p - 0.5) / 0.5
    solution = model.inverse_kinematics(feet)
    solution.raise_if_invalid()
    return solution.q


def _time_robot(sim, seconds, trajectory=None):
    robot = sim.robot
    ticks = round(seconds / TICK_S)
    start = time.perf_counter()
    for k in range(ticks):
        if trajectory is not None:
            robot.set_command(trajectory[k % len(trajectory)])
        robot.advance(TICK_S)
    return seconds / (time.perf_counter() - start)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='simulated seconds per measurement (default 10)')
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error('--seconds must be > 0')

    standing = build_simulation(noise=False)
    rtf_stand = _time_robot(standing, args.seconds)
    # Walk 2 m short of the holes: the figure is the simulation's speed on a clean walk.
    walking = build_simulation(start=StartPose(gap_offset_m=-2.0))
    trajectory = tripod_trajectory(walking.model)
    walking.robot.set_command(trajectory[0])
    walking.robot.advance(0.5)
    x0 = walking.robot.body_position[0]
    rtf_walk = _time_robot(walking, args.seconds, trajectory)
    advance = walking.robot.body_position[0] - x0

    frames = 20
    clean = build_simulation(noise=False)
    start = time.perf_counter()
    for _ in range(frames):
        clean.image()
    clean_ms = (time.perf_counter() - start) / frames * 1e3
    start = time.perf_counter()
    for _ in range(frames):
        walking.image()
    noisy_ms = (time.perf_counter() - start) / frames * 1e3
    dt = walking.robot.config.physics_dt_s
    cam = walking.camera.intrinsics
    camera_share = 10 * noisy_ms / 1e3  # wall seconds of rendering per simulated second

    print(f'fake robot core, physics step {dt * 1e3:g} ms, {args.seconds:g} s simulated each')
    print(f'  standing still      : {rtf_stand:6.1f} x real time')
    summary = walking.robot.summary()
    print(f'  walking (tripod)    : {rtf_walk:6.1f} x real time (world noise on; body advanced '
          f'{advance:.3f} m for {args.seconds * 0.095:.3f} m commanded, '
          f'{summary["footfalls"]} footfalls, max stance residual '
          f'{summary["max_stance_residual_m"] * 1e3:.2f} mm)')
    print(f'camera {cam.width}x{cam.height}')
    print(f'  render, no effects  : {clean_ms:6.1f} ms/frame')
    print(f'  render, world noise : {noisy_ms:6.1f} ms/frame '
          f'({noisy_ms / clean_ms:.2f} x the clean frame)')
    print(f'  at 10 Hz: {camera_share:.2f} wall s per simulated s; walking with the camera '
          f'on: {1.0 / (1.0 / rtf_walk + camera_share):.1f} x real time')


if __name__ == '__main__':
    main()
