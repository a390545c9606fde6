"""What exists of the closed loop, run in plain Python (no ROS graph): the interim demo.

1. Perception: calibrate from a rendered chessboard (the real calibration code, never the true
   homography), render the hole field through the camera, estimate the period.
2. CPG: walk the fake robot (servos, FK, stance-foot body fit, footfall judging) with the CPG
   controller at the estimated step length, and count the footfalls that land in holes.

It reports honestly what the pieces do today. The ROS closed loop (gait manager photographing
before every step, footfall planning that also corrects the phase of each tripod) is unfinished:
with ``step = period`` alone the two tripods land half a period apart relative to the holes, so
many footfalls fall in holes. See README, "What is unfinished".
"""

import numpy as np


def estimate_period_from_camera(period_m, seed=0):
    """Calibrate in the loop and estimate the period of a rendered field (m)."""
    from hexfft_perception import render, scenes
    from hexfft_perception.pipeline import HolePipeline

    calibration = scenes.calibrate_in_the_loop(seed=seed)
    rng = np.random.default_rng(seed)
    hole_scene = scenes.random_hole_scene(rng, period_range=(period_m, period_m))
    image = render.render(scenes.DEFAULT_INTRINSICS, scenes.DEFAULT_MOUNT.pose(),
                          hole_scene.scene, scenes.HARD_EFFECTS, rng=seed + 1)
    return HolePipeline(calibration).process(image)


def walk_fake_robot(step_length_m, period_m, steps, noise=True, seed=1):
    """Walk ``steps`` gait cycles on a field of the given period; returns the fake robot."""
    from hexfft_bringup.sim.simulation import build_simulation
    from hexfft_cpg.controller import GaitController
    from hexfft_cpg.controller_config import ControllerConfig
    from hexfft_cpg.kinematics import load_hexa_model

    model = load_hexa_model()
    controller = GaitController(model, ControllerConfig(step_length=step_length_m))
    sim = build_simulation(period_override_m=period_m, noise=noise, seed=seed,
                           initial_q=controller.ready_q)
    controller.command('walk', steps)
    dt = 1.0 / controller.config.rate_hz
    for _ in range(int((steps + 4) * 3.0 / dt)):
        sim.robot.set_command(controller.tick())
        sim.robot.advance(dt)
        if controller.step_count >= steps and controller.state_name == 'standing':
            break
    return sim.robot, controller


def run(period_m=0.095, steps=10, seed=0, log=print):
    """Run both parts and return the summary dict."""
    log(f'[1/2] perception: calibrating from a rendered chessboard, then estimating a '
        f'{period_m * 100:.1f} cm field')
    estimate = estimate_period_from_camera(period_m, seed=seed)
    if not estimate.ok:
        raise RuntimeError(f'perception found no holes: {estimate.reason}')
    log(f'      estimated period {estimate.period_m * 100:.2f} cm (truth {period_m * 100:.2f} '
        f'cm, error {(estimate.period_m - period_m) * 1e3:+.2f} mm), confidence '
        f'{estimate.confidence:.2f}')
    log(f'[2/2] CPG + fake robot: walking {steps} steps at step = estimated period')
    robot, controller = walk_fake_robot(estimate.period_m, period_m, steps, seed=seed + 1)
    footfalls = robot.footfalls
    in_holes = int(np.count_nonzero(footfalls[:, 5] > 0.5))
    log(f'      {controller.step_count} steps, {len(footfalls)} footfalls, {in_holes} in holes; '
        f'body advanced {robot.body_position[0]:.3f} m')
    log('      unfinished: footfall planning (per-tripod phase) and the ROS closed loop; '
        'see README "What is unfinished"')
    return {
        'steps': int(controller.step_count),
        'footfalls': int(len(footfalls)),
        'footfalls_in_holes': in_holes,
        'estimated_periods_m': [float(estimate.period_m)],
        'true_period_m': float(period_m),
        'mean_photograph_pause_s': None,
        'closed_loop': False,
    }
