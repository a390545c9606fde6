"""Benchmark of the MuJoCo plant: real-time factor walking, beside the fake robot core's.

Prints simulated seconds per wall second of :class:`hexfft_bringup.sim.mujoco_plant.MujocoPlant`
standing and walking a tripod gait (the joint trajectory of
:mod:`hexfft_bringup.tools.bench_fake_robot`, solved beforehand, so the timing is the plant's
alone), the fake robot core's on the same load in the same run, and the plant walking with the
camera rendering at the node's default rate:

    python -m hexfft_bringup.tools.bench_mujoco [--seconds 10]

The plant runs at least at real time when the walking factor is >= 1. Figures depend on the
machine and its load; compare the ratio.
"""

import argparse
import time

from hexfft_bringup.sim.mujoco_plant import build_mujoco_simulation
from hexfft_bringup.sim.simulation import build_simulation
from hexfft_bringup.sim.world import StartPose
from hexfft_bringup.tools.bench_fake_robot import TICK_S, tripod_trajectory

CAMERA_RATE_HZ = 15.0
"""Frame rate of the robot nodes' camera (config/mujoco_robot.yaml, simulated time)."""


def _real_time_factor(sim, seconds, trajectory=None, camera_rate_hz=0.0):
    robot = sim.robot
    ticks = round(seconds / TICK_S)
    frame_every = round(1.0 / (camera_rate_hz * TICK_S)) if camera_rate_hz else 0
    start = time.perf_counter()
    for k in range(ticks):
        if trajectory is not None:
            robot.set_command(trajectory[k % len(trajectory)])
        robot.advance(TICK_S)
        if frame_every and k % frame_every == 0:
            sim.image()
    return seconds / (time.perf_counter() - start)


def _walking(build):
    # 2 m short of the holes: the figure is the simulation's speed on a clean walk.
    sim = build(start=StartPose(gap_offset_m=-2.0))
    trajectory = tripod_trajectory(sim.model)
    sim.robot.set_command(trajectory[0])
    sim.robot.advance(0.5)
    return sim, trajectory


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='simulated seconds per measurement (default 10)')
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error('--seconds must be > 0')

    standing = build_mujoco_simulation(noise=False)
    rtf_stand = _real_time_factor(standing, args.seconds)
    mujoco_sim, trajectory = _walking(build_mujoco_simulation)
    x0 = mujoco_sim.robot.body_position[0]
    rtf_mujoco = _real_time_factor(mujoco_sim, args.seconds, trajectory)
    advance = mujoco_sim.robot.body_position[0] - x0
    fake_sim, fake_trajectory = _walking(build_simulation)
    fake_x0 = fake_sim.robot.body_position[0]
    rtf_fake = _real_time_factor(fake_sim, args.seconds, fake_trajectory)
    fake_advance = fake_sim.robot.body_position[0] - fake_x0
    rtf_camera = _real_time_factor(mujoco_sim, args.seconds, trajectory, CAMERA_RATE_HZ)

    plant = mujoco_sim.robot
    summary = plant.summary()
    print(f'MuJoCo plant, physics step {plant.config.physics_dt_s * 1e3:g} ms, '
          f'{args.seconds:g} s simulated each ({plant.mj_model.ngeom} geoms)')
    print(f'  standing still            : {rtf_stand:6.2f} x real time')
    print(f'  walking (tripod)          : {rtf_mujoco:6.2f} x real time (body advanced '
          f'{advance:.3f} m for {args.seconds * 0.095:.3f} m commanded, '
          f'{summary["footfalls"]} footfalls)')
    print(f'  walking, camera {CAMERA_RATE_HZ:g} Hz     : {rtf_camera:6.2f} x real time')
    print(f'fake robot core, same walk  : {rtf_fake:6.2f} x real time (body advanced '
          f'{fake_advance:.3f} m)')
    print(f'ratio MuJoCo / fake robot   : {rtf_mujoco / rtf_fake:6.3f}')


if __name__ == '__main__':
    main()
