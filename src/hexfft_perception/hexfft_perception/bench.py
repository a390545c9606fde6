"""``python -m hexfft_perception.bench``: speed and accuracy of the perception stack.

Prints, for 640x480 and 1280x720 frames (each calibrated in the loop at its own size):

- p50 / p95 milliseconds per pipeline stage (warp, segment, profile, period, total);
- the paper's approach measured in the same run on the same frames (full bird's-eye mask,
  2-D FFT, central column, largest non-DC bin) and the time ratio ours / paper;
- the period error (mm) of both;
- through a lens (:data:`hexfft_perception.camera.DEFAULT_DISTORTION`, calibrated in the loop
  in both steps): p50 / p95 ms of the undistorting remap and of ``cv2.warpPerspective`` on the
  same frames, their ratio, and the period error through the lens;
- the camera pitch check (:mod:`hexfft_perception.pose_check`): rendered frames of a camera
  pitched 0-1 degree (and raised 5 mm) against its calibration, the period error without the
  check and as published with it;
- with ``--node``: image received -> ``hole_period`` published latency of perception_node
  at 640x480 through rclpy on loopback, and the interval of a 100 Hz timer in the same process
  while frames stream in.

Nothing here asserts; it prints figures. ``--frames`` sets the frames timed per size.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
import time

import cv2
import numpy as np

from . import render, scenes
from .birdseye import warp_to_birdseye
from .camera import DEFAULT_MOUNT, CameraIntrinsics
from .pipeline import HolePipeline


def paper_period_px(image, calibration, hsv_lower=(5, 100, 70), hsv_upper=(25, 255, 255)):
    """The paper's estimator: bird's-eye mask cropped to all contours, 2-D FFT, bin argmax.

    Returns
    -------
    float
        Period in bird's-eye pixels (NaN without a contour).
    """
    bird = warp_to_birdseye(image, calibration)
    hsv = cv2.cvtColor(bird, cv2.COLOR_BGR2HSV)
    mask = cv2.inRange(hsv, np.array(hsv_lower, np.uint8), np.array(hsv_upper, np.uint8))
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return float('nan')
    x, y, w, h = cv2.boundingRect(np.concatenate(contours))
    crop = (mask[y:y + h, x:x + w] > 0).astype(np.float64)
    spectrum = np.fft.fftshift(np.fft.fft2(crop))
    column = np.abs(spectrum[:, w // 2])  # zero horizontal frequency
    half = column[h // 2:]  # frequencies 0, 1/h, 2/h, ...
    k = 1 + int(np.argmax(half[1:]))
    return h / k


def _percentiles(values):
    arr = np.asarray(values)
    return float(np.percentile(arr, 50)), float(np.percentile(arr, 95))


def bench_size(width, height, n_frames, n_scenes=8):
    intrinsics = CameraIntrinsics.centred(width, height)
    calibration = scenes.calibrate_in_the_loop(intrinsics=intrinsics)
    pipeline = HolePipeline(calibration)
    frames, truths = [], []
    for seed in range(n_scenes):
        rng = np.random.default_rng(500 + seed)
        hole_scene = scenes.random_hole_scene(rng)
        frames.append(render.render(intrinsics, DEFAULT_MOUNT.pose(), hole_scene.scene,
                                    scenes.HARD_EFFECTS, rng=rng))
        truths.append(hole_scene.field.period)
    for frame in frames:  # warm-up (imports, caches)
        pipeline.process(frame)
        paper_period_px(frame, calibration)
    stages = {name: [] for name in ('warp', 'segment', 'profile', 'period', 'total')}
    paper_ms, ours_err, paper_err = [], [], []
    for i in range(n_frames):
        frame, truth = frames[i % n_scenes], truths[i % n_scenes]
        result = pipeline.process(frame)
        for name in stages:
            stages[name].append(result.timings_ms.get(name, np.nan))
        t0 = time.perf_counter()
        paper = paper_period_px(frame, calibration)
        paper_ms.append((time.perf_counter() - t0) * 1e3)
        if i < n_scenes:
            ours_err.append(abs(result.period_m - truth) * 1e3)
            paper_err.append(abs(paper / calibration.scale - truth) * 1e3)
    return {
        'size': f'{width}x{height}',
        'stages_ms': {name: _percentiles(v) for name, v in stages.items()},
        'paper_ms': _percentiles(paper_ms),
        'time_ratio_ours_to_paper_p50': _percentiles(stages['total'])[0]
        / _percentiles(paper_ms)[0],
        'error_mm_ours': {'median': float(np.median(ours_err)), 'max': float(np.max(ours_err))},
        'error_mm_paper': {'median': float(np.median(paper_err)),
                           'max': float(np.max(paper_err))},
    }


def bench_lens(width, height, n_frames, n_scenes=8):
    """The undistorting remap against today's ``cv2.warpPerspective``, in the same run.

    The camera has :data:`hexfft_perception.camera.DEFAULT_DISTORTION`; it is calibrated in the
    loop in both steps (14 hand-held views, then the ground board through the camera_info).
    Both warps run on the same distorted frames, interleaved, each first on every other frame;
    the pinhole calibration (no intrinsics) is what an older calibration file does with them.
    """
    from .calibration import calibrate_intrinsics
    from .camera import DEFAULT_DISTORTION

    lens = CameraIntrinsics.centred(width, height).with_distortion(*DEFAULT_DISTORTION)
    board = scenes.INTRINSICS_BOARD
    fit = calibrate_intrinsics(scenes.handheld_board_views(lens, 14, seed=1), board.cols,
                               board.rows, board.square)
    undistorting = scenes.calibrate_in_the_loop(intrinsics=lens, camera=fit.camera_info)
    pinhole = scenes.calibrate_in_the_loop(intrinsics=CameraIntrinsics.centred(width, height))
    frames, truths = [], []
    for seed in range(n_scenes):
        rng = np.random.default_rng(700 + seed)
        hole_scene = scenes.random_hole_scene(rng)
        frames.append(render.render(lens, DEFAULT_MOUNT.pose(), hole_scene.scene,
                                    scenes.HARD_EFFECTS, rng=rng))
        truths.append(hole_scene.field.period)
    for frame in frames:  # warm-up: the remap tables are made on the first frame
        warp_to_birdseye(frame, undistorting)
        warp_to_birdseye(frame, pinhole)
    remap_ms, perspective_ms = [], []
    for i in range(n_frames):
        frame = frames[i % n_scenes]
        # Alternate which warp goes first: the second one finds the frame in the cache.
        order = ((undistorting, remap_ms), (pinhole, perspective_ms))
        for calibration, times in order if i % 2 == 0 else order[::-1]:
            t0 = time.perf_counter()
            warp_to_birdseye(frame, calibration)
            times.append((time.perf_counter() - t0) * 1e3)
    pipeline, old_pipeline = HolePipeline(undistorting), HolePipeline(pinhole)
    totals, old_totals = [], []
    for i in range(n_frames):
        frame = frames[i % n_scenes]
        order = ((pipeline, totals), (old_pipeline, old_totals))
        for runner, times in order if i % 2 == 0 else order[::-1]:
            times.append(runner.process(frame).timings_ms['total'])
    errors = [abs(pipeline.process(f).period_m - t) * 1e3 for f, t in zip(frames, truths,
                                                                           strict=True)]
    k = fit.camera_info.camera_matrix
    return {
        'size': f'{width}x{height}',
        'lens': list(DEFAULT_DISTORTION),
        'intrinsics_fit': {'fx': float(k[0, 0]), 'k1': float(fit.camera_info.distortion[0]),
                           'rms_px': fit.rms_px},
        'remap_ms': _percentiles(remap_ms),
        'warp_perspective_ms': _percentiles(perspective_ms),
        'time_ratio_remap_to_warp_perspective_p50': _percentiles(remap_ms)[0]
        / _percentiles(perspective_ms)[0],
        # Each frame's two warps run back to back: their ratio is the least disturbed by the
        # load of other processes on a shared machine.
        'time_ratio_remap_to_warp_perspective_paired_median': float(np.median(
            np.asarray(remap_ms) / np.asarray(perspective_ms))),
        'frame_total_ms': {'undistorting': _percentiles(totals),
                           'pinhole_calibration': _percentiles(old_totals)},
        'time_ratio_frame_total_p50': _percentiles(totals)[0] / _percentiles(old_totals)[0],
        'error_mm_through_lens': {'median': float(np.median(errors)),
                                  'max': float(np.max(errors))},
    }


def bench_pitch(pitch_errors_deg=(0.0, 0.1, 0.25, 0.5, -0.5, 1.0), n_scenes=10,
                height_error_m=0.005):
    """The camera pitch check on rendered frames of a camera pitched against its calibration.

    For each pitch error, ``n_scenes`` random hole fields (9-13 cm) rendered through the
    default camera pitched that much further down, through one pipeline with the pitch check
    (frames in turn, as the node sees them) and one without; and once with the camera
    ``height_error_m`` higher, which evenly spaced holes cannot show.

    Returns
    -------
    list of dict
        Per case: estimated pitch (deg), period error (mm, max and median) uncorrected and as
        published after the check, frames published and refused.
    """
    import dataclasses
    import math

    from .camera import DEFAULT_INTRINSICS
    from .camera_info import CameraInfoFile
    from .pipeline import PipelineConfig
    from .pose_check import PitchCheckConfig

    k = DEFAULT_INTRINSICS
    calibration = scenes.calibrate_in_the_loop(
        intrinsics=k, camera=CameraInfoFile(k.width, k.height, k.matrix, np.zeros(5)))
    cases = [(p, 0.0) for p in pitch_errors_deg] + [(0.0, height_error_m)]
    rows = []
    for pitch_deg, height in cases:
        mount = dataclasses.replace(DEFAULT_MOUNT, z=DEFAULT_MOUNT.z + height,
                                    pitch=DEFAULT_MOUNT.pitch + math.radians(pitch_deg))
        checked = HolePipeline(calibration, PipelineConfig(pitch_check=PitchCheckConfig()))
        plain = HolePipeline(calibration)
        before, after, refused, estimate = [], [], 0, math.nan
        for seed in range(n_scenes):
            rng = np.random.default_rng(900 + seed)
            hole_scene = scenes.random_hole_scene(rng)
            frame = render.render(k, mount.pose(), hole_scene.scene, scenes.HARD_EFFECTS,
                                  rng=rng)
            truth = hole_scene.field.period
            before.append(abs(plain.process(frame).period_m - truth) * 1e3)
            result = checked.process(frame)
            if result.pitch_check is not None:
                estimate = math.degrees(result.pitch_check.pitch_error_rad)
            if result.ok:
                after.append(abs(result.period_m - truth) * 1e3)
            else:
                refused += 1
        rows.append({'pitch_error_deg': pitch_deg, 'height_error_m': height,
                     'estimated_pitch_deg': estimate,
                     'uncorrected_mm': {'median': float(np.median(before)),
                                        'max': float(np.max(before))},
                     'published_mm': {'median': float(np.median(after)) if after else None,
                                      'max': float(np.max(after)) if after else None},
                     'published': len(after), 'refused': refused})
    return rows


def bench_node(n_frames=60, rate_hz=20.0):
    """perception_node latency (image published -> hole_period received) and timer jitter."""
    import tempfile

    from hexfft_interfaces import ensure_local_discovery

    ensure_local_discovery()
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from hexfft_interfaces import topics
    from hexfft_interfaces.image import numpy_to_image
    from hexfft_interfaces.ros import create_publisher, create_subscription

    from .perception_node import PerceptionNode

    intrinsics = CameraIntrinsics.centred(640, 480)
    rng = np.random.default_rng(77)
    hole_scene = scenes.random_hole_scene(rng)
    frame = render.render(intrinsics, DEFAULT_MOUNT.pose(), hole_scene.scene,
                          scenes.HARD_EFFECTS, rng=rng)
    context = Context()
    rclpy.init(context=context)
    with tempfile.TemporaryDirectory() as tmp:
        path = f'{tmp}/calibration.yaml'
        scenes.calibrate_in_the_loop(intrinsics=intrinsics).save(path)
        node = PerceptionNode(context=context, parameter_overrides=[
            Parameter('calibration_file', value=path), Parameter('max_rate_hz', value=100.0),
            Parameter('require_photograph_posture', value=False)])
        client = Node('perception_bench_client', context=context)
        received = threading.Event()
        pub = create_publisher(client, topics.CAMERA_IMAGE)
        create_subscription(client, topics.HOLE_PERIOD, lambda msg: received.set())
        ticks = []
        client.create_timer(0.01, lambda: ticks.append(time.perf_counter()))
        executor = MultiThreadedExecutor(num_threads=2, context=context)
        executor.add_node(node)
        executor.add_node(client)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        latencies = []
        try:
            deadline = time.monotonic() + 10
            while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                time.sleep(0.01)
            msg = numpy_to_image(frame, 'bgr8')
            for _ in range(n_frames + 5):
                received.clear()
                t0 = time.perf_counter()
                pub.publish(msg)
                if received.wait(1.0):
                    latencies.append((time.perf_counter() - t0) * 1e3)
                time.sleep(1.0 / rate_hz)
        finally:
            executor.shutdown(timeout_sec=5)
            node.destroy_node()
            client.destroy_node()
            rclpy.try_shutdown(context=context)
    latencies = latencies[5:]
    intervals = np.diff(ticks) * 1e3
    return {
        'frames': len(latencies),
        'latency_ms': {'p50': float(np.percentile(latencies, 50)) if latencies else None,
                       'p95': float(np.percentile(latencies, 95)) if latencies else None},
        'timer_100hz_interval_ms': {'p50': float(np.percentile(intervals, 50)),
                                    'p99': float(np.percentile(intervals, 99)),
                                    'max': float(intervals.max())},
    }


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m hexfft_perception.bench',
                                     description=__doc__.splitlines()[0])
    parser.add_argument('--frames', type=int, default=200, help='frames timed per size')
    parser.add_argument('--node', action='store_true', help='also time perception_node')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)  # one core per stage, as inside a busy robot process
    report = {'sizes': [bench_size(640, 480, args.frames), bench_size(1280, 720, args.frames)],
              'lens': [bench_lens(640, 480, args.frames), bench_lens(1280, 720, args.frames)]}
    report['pitch'] = bench_pitch()
    if args.node:
        report['node'] = bench_node()
    if args.json:
        print(json.dumps(report))
        return 0
    for entry in report['sizes']:
        print(f"== {entry['size']} ({args.frames} frames)")
        for name, (p50, p95) in entry['stages_ms'].items():
            print(f'  {name:8s} p50 {p50:6.3f} ms   p95 {p95:6.3f} ms')
        p50, p95 = entry['paper_ms']
        print(f'  paper    p50 {p50:6.3f} ms   p95 {p95:6.3f} ms  (2-D FFT, bin argmax)')
        print(f"  time ours/paper (p50): {entry['time_ratio_ours_to_paper_p50']:.2f}")
        ours, paper = entry['error_mm_ours'], entry['error_mm_paper']
        print(f"  period error: ours median {ours['median']:.3f} mm max {ours['max']:.3f} mm;"
              f" paper median {paper['median']:.2f} mm max {paper['max']:.2f} mm")
    for entry in report['lens']:
        print(f"== {entry['size']} through a lens {entry['lens']} ({args.frames} frames)")
        fit = entry['intrinsics_fit']
        print(f"  intrinsics in the loop: fx {fit['fx']:.2f} px, k1 {fit['k1']:.4f}, rms "
              f"{fit['rms_px']:.3f} px")
        for name in ('remap_ms', 'warp_perspective_ms'):
            p50, p95 = entry[name]
            print(f'  {name[:-3]:16s} p50 {p50:6.3f} ms   p95 {p95:6.3f} ms')
        paired = entry['time_ratio_remap_to_warp_perspective_paired_median']
        ratio = entry['time_ratio_remap_to_warp_perspective_p50']
        verdict = ('no more than' if max(ratio, paired) <= 1.0 else
                   'more than' if min(ratio, paired) > 1.0 else 'about as much as')
        print(f'  undistorting remap / warpPerspective, same run: {ratio:.2f}x (p50), '
              f'{paired:.2f}x (median of the per-frame ratios): the remap costs {verdict} '
              f"today's warp (target <= 1.00x)")
        new, old = (entry['frame_total_ms'][k][0] for k in ('undistorting',
                                                             'pinhole_calibration'))
        print(f'  whole frame p50: {new:.3f} ms undistorting, {old:.3f} ms with a pinhole '
              f"calibration; ratio {entry['time_ratio_frame_total_p50']:.2f}")
        err = entry['error_mm_through_lens']
        print(f"  period error through the lens: median {err['median']:.3f} mm max "
              f"{err['max']:.3f} mm")
    print('== camera pitch check (640x480, 10 frames each, a pipeline in turn; period errors '
          'mm)')
    for row in report['pitch']:
        before, after = row['uncorrected_mm'], row['published_mm']
        label = (f"height {row['height_error_m'] * 1e3:+.0f} mm" if row['height_error_m'] else
                 f"pitch {row['pitch_error_deg']:+.2f} deg")
        shown = ('none' if after['max'] is None else
                 f"median {after['median']:.2f} max {after['max']:.2f}")
        print(f"  {label:16s} estimated {row['estimated_pitch_deg']:+.3f} deg; uncorrected "
              f"median {before['median']:.2f} max {before['max']:.2f}; published {shown} "
              f"({row['published']} published, {row['refused']} refused)")
    if 'node' in report:
        node = report['node']
        lat, tick = node['latency_ms'], node['timer_100hz_interval_ms']
        print(f"== perception_node 640x480 over rclpy loopback ({node['frames']} frames)")
        if lat['p50'] is not None:
            print(f"  image -> hole_period  p50 {lat['p50']:.2f} ms   p95 {lat['p95']:.2f} ms")
        print(f"  100 Hz timer in the same process: interval p50 {tick['p50']:.2f} ms, "
              f"p99 {tick['p99']:.2f} ms, max {tick['max']:.2f} ms")
    return 0


if __name__ == '__main__':
    sys.exit(main())
