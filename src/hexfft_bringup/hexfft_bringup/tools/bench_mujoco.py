"""Benchmark of the MuJoCo plant: real-time factor walking, with its camera, beside the fake
robot core's.

Prints simulated seconds per wall second of :class:`hexfft_bringup.sim.mujoco_plant.MujocoPlant`
standing and walking a tripod gait (the joint trajectory of
:mod:`hexfft_bringup.tools.bench_fake_robot`, solved beforehand, so the timing is the plant's
alone), the fake robot core's on the same load in the same run, and the plant walking the same
gait on the hole field (front feet over the first gap, as a run starts) without its camera,
with the camera rendering at the node's rate by the renderer's fast path, and by its reference
path; then the renderer alone on the poses of that walk, reference against fast path:

    python -m hexfft_bringup.tools.bench_mujoco [--seconds 10]

The plant with its camera runs at least at real time when the camera line is >= 1. Figures
depend on the machine and its load; compare the ratios, measured in the same run. The walks on
the holes also print simulated seconds per CPU second of this process (its threads included):
the factor with a core to itself, which a loaded machine's wall clock does not show.
"""

import argparse
import time

import numpy as np

from hexfft_bringup.sim.mujoco_plant import build_mujoco_simulation
from hexfft_bringup.sim.simulation import build_simulation
from hexfft_bringup.sim.world import StartPose
from hexfft_bringup.tools.bench_fake_robot import TICK_S, tripod_trajectory
from hexfft_perception import render

CAMERA_RATE_HZ = 15.0
"""Frame rate of the robot nodes' camera (config/mujoco_robot.yaml, simulated time)."""


def _real_time_factor(sim, seconds, trajectory=None, camera_rate_hz=0.0, poses=None,
                      cpu=None):
    """Simulated seconds per wall second; with ``cpu`` (a list), also appends simulated
    seconds per CPU second of this process (what it would run at with a core to itself)."""
    robot = sim.robot
    ticks = round(seconds / TICK_S)
    frame_every = round(1.0 / (camera_rate_hz * TICK_S)) if camera_rate_hz else 0
    start, start_cpu = time.perf_counter(), time.process_time()
    for k in range(ticks):
        if trajectory is not None:
            robot.set_command(trajectory[k % len(trajectory)])
        robot.advance(TICK_S)
        if frame_every and k % frame_every == 0:
            sim.image()
            if poses is not None:
                poses.append(robot.body_transform)
    if cpu is not None:
        cpu.append(seconds / max(time.process_time() - start_cpu, 1e-9))
    return seconds / (time.perf_counter() - start)


def _walking(build, gap_offset_m=-2.0, reference=False):
    # 2 m short of the holes by default: the figure is the simulation's speed on a clean walk.
    sim = build(start=StartPose(gap_offset_m=gap_offset_m))
    sim.camera.reference = reference
    trajectory = tripod_trajectory(sim.model)
    sim.robot.set_command(trajectory[0])
    sim.robot.advance(0.5)
    return sim, trajectory


def _renderer_alone(camera, poses):
    """Wall ms per frame (optical image and exposure) of the reference and the fast path on
    the same poses, interleaved; and the largest difference of their optical images."""
    spent = {True: 0.0, False: 0.0}
    worst = 0.0
    rng = np.random.default_rng(0)
    for T in poses:
        pose = camera.pose_in_world(T)
        images = {}
        for reference in (True, False):
            start = time.perf_counter()
            optical = render.render_optical(camera.intrinsics, pose, camera.scene,
                                            camera.effects, reference=reference)
            render.expose(optical, camera.effects, rng=rng)
            spent[reference] += time.perf_counter() - start
            images[reference] = optical
        worst = max(worst, float(np.abs(images[True] - images[False]).max()))
    n = max(len(poses), 1)
    return spent[True] / n * 1e3, spent[False] / n * 1e3, worst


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
    # On the holes (the camera sees the field, as in a run), the same walk three times.
    cpu = []
    bare, trajectory = _walking(build_mujoco_simulation, gap_offset_m=0.0)
    rtf_bare = _real_time_factor(bare, args.seconds, trajectory, cpu=cpu)
    fast, _ = _walking(build_mujoco_simulation, gap_offset_m=0.0)
    poses = []
    rtf_camera = _real_time_factor(fast, args.seconds, trajectory, CAMERA_RATE_HZ, poses, cpu)
    slow, _ = _walking(build_mujoco_simulation, gap_offset_m=0.0, reference=True)
    rtf_reference = _real_time_factor(slow, args.seconds, trajectory, CAMERA_RATE_HZ, cpu=cpu)
    ms_reference, ms_fast, worst = _renderer_alone(fast.camera, poses)

    plant = mujoco_sim.robot
    summary = plant.summary()
    intr = fast.camera.intrinsics
    print(f'MuJoCo plant, physics step {plant.config.physics_dt_s * 1e3:g} ms, '
          f'{args.seconds:g} s simulated each ({plant.mj_model.ngeom} geoms)')
    print(f'  standing still            : {rtf_stand:6.2f} x real time')
    print(f'  walking (tripod)          : {rtf_mujoco:6.2f} x real time (body advanced '
          f'{advance:.3f} m for {args.seconds * 0.095:.3f} m commanded, '
          f'{summary["footfalls"]} footfalls)')
    print(f'on the hole field, the same walk, camera {intr.width}x{intr.height} '
          f'{"with lens distortion " if intr.distorted else ""}at {CAMERA_RATE_HZ:g} Hz:')
    print(f'  walking, no camera        : {rtf_bare:6.2f} x real time '
          f'({cpu[0]:.2f} x per CPU second)')
    print(f'  walking, camera 15 Hz     : {rtf_camera:6.2f} x real time '
          f'({cpu[1]:.2f} x per CPU second; {rtf_camera / rtf_bare:.2f} of the walk without '
          'camera; fast renderer)')
    print(f'  camera, reference renderer: {rtf_reference:6.2f} x real time '
          f'({cpu[2]:.2f} x per CPU second; {rtf_reference / rtf_bare:.2f} of the walk '
          'without camera)')
    print(f'renderer alone, {len(poses)} frames of that walk (optical image and exposure):')
    print(f'  reference path            : {ms_reference:6.1f} ms per frame')
    print(f'  fast path                 : {ms_fast:6.1f} ms per frame '
          f'(ratio fast / reference {ms_fast / ms_reference:.2f}; optical images differ by '
          f'at most {worst:.2g} grey levels)')
    print(f'fake robot core, same walk  : {rtf_fake:6.2f} x real time (body advanced '
          f'{fake_advance:.3f} m)')
    print(f'ratio MuJoCo / fake robot   : {rtf_mujoco / rtf_fake:6.3f}')


if __name__ == '__main__':
    main()
