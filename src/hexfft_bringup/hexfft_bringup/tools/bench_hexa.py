"""Benchmark of the HEXA bridge's two latencies, through the fake HEXA peer on loopback.

Run ``python -m hexfft_bringup.tools.bench_hexa [--commands N] [--frames N]``. It starts the fake
peer (127.0.0.1, ephemeral port) and the bridge node in this process, then measures on one
monotonic clock:

1. **joint command received -> frame on the wire**: from the bridge's ``joint_commands``
   callback entry to the peer's WebSocket receive of the resulting frame (median, p95; target
   <= 2 ms median), beside the pure part alone (core + JSON encoding) as a baseline;
2. **JPEG received -> camera/image_raw published** at 1280x720: from the link thread's receipt
   of a camera message to the return of ``publish`` (median, p95; target <= 10 ms median),
   beside ``cv2.imdecode`` of the same JPEG alone as a baseline.
"""

import argparse
import os
import tempfile
import threading
import time

import cv2
import numpy as np

from hexfft_interfaces import ensure_local_discovery

TOKEN_VAR = 'HEXFFT_BENCH_HEXA_TOKEN'


def _stats(samples_ms):
    a = np.asarray(samples_ms, dtype=float)
    return f'median {np.median(a):.3f} ms, p95 {np.percentile(a, 95):.3f} ms (n={a.size})'


def _test_jpeg(width, height, quality, seed=0):
    from hexfft_bringup.sim.simulation import build_simulation

    sim = build_simulation(noise=False)
    image = cv2.resize(sim.image(), (width, height), interpolation=cv2.INTER_LINEAR)
    noise = np.random.default_rng(seed).normal(0.0, 4.0, image.shape)
    image = np.clip(image + noise, 0, 255).astype(np.uint8)  # camera-like texture
    ok, jpeg = cv2.imencode('.jpg', image, [cv2.IMWRITE_JPEG_QUALITY, quality])
    assert ok
    return jpeg.tobytes()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--commands', type=int, default=500, help='joint commands at 100 Hz')
    parser.add_argument('--frames', type=int, default=60, help='1280x720 JPEG frames at 10 Hz')
    parser.add_argument('--quality', type=int, default=85)
    args = parser.parse_args(argv)
    ensure_local_discovery()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    import hexfft_bringup.hexa.protocol as proto
    from hexfft_bringup.hexa.bridge import Secret
    from hexfft_bringup.hexa.bridge_node import HexaBridgeNode
    from hexfft_bringup.hexa.fake_peer import PeerConfig
    from hexfft_bringup.sim.fake_robot import FakeRobotConfig
    from hexfft_bringup.tools.fake_hexa_peer import simulated_peer
    from hexfft_cpg.kinematics import standing_posture
    from hexfft_interfaces import topics
    from hexfft_interfaces.joints import joint_state_from_array
    from hexfft_interfaces.ros import create_publisher, create_subscription

    width, height = 1280, 720
    jpeg = _test_jpeg(width, height, args.quality)
    tmp = tempfile.TemporaryDirectory()
    camera_file = os.path.join(tmp.name, 'camera.yaml')
    with open(camera_file, 'w', encoding='utf-8') as stream:
        stream.write(f'camera: {{width: {width}, height: {height}, fx: 1370.0, fy: 1370.0, '
                     f'cx: {(width - 1) / 2}, cy: {(height - 1) / 2}}}\n'
                     'photograph_mount: {x: 0.05, y: 0.0, z: 0.14, pitch_deg: 33.0}\n')
    token = 'bench-' + os.urandom(8).hex()
    os.environ[TOKEN_VAR] = token
    peer = simulated_peer(Secret(token), PeerConfig(camera_enabled=False), noise=False,
                          camera_file=camera_file,
                          robot_config=FakeRobotConfig(physics_dt_s=0.005)).start()
    rclpy.init()
    executor = SingleThreadedExecutor()
    bridge = HexaBridgeNode(parameter_overrides=[
        Parameter('url', value=peer.url), Parameter('token_env', value=TOKEN_VAR),
        Parameter('camera_file', value=camera_file), Parameter('feedback_rate_hz', value=0.0),
        Parameter('camera_rate_hz', value=0.0)])
    commander = Node('bench_hexa_commander')
    pub = create_publisher(commander, topics.JOINT_COMMANDS)
    images = []  # a subscriber, as perception would be: publishing then really serialises
    create_subscription(commander, topics.CAMERA_IMAGE, lambda msg: images.append(msg.width))
    q0 = standing_posture(bridge.bridge.mapper.model)
    sent = {'n': 0}

    def publish():
        if sent['n'] < args.commands + 100:
            q = q0.copy()
            q[:, 0] += 0.05 * np.sin(0.05 * sent['n'])
            pub.publish(joint_state_from_array(q))
            sent['n'] += 1

    commander.create_timer(0.01, publish)
    executor.add_node(bridge)
    executor.add_node(commander)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + 10.0 + args.commands * 0.02
        while sent['n'] < args.commands + 100 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.1)
        receipts = dict(bridge.command_receipts)
        wire = dict(peer.receive_log)
        joint_ms = [(wire[s] - receipts[s]) * 1e-6 for s in sorted(receipts)[100:] if s in wire]

        # The pure part alone: core + JSON encoding of one frame (the same work, no I/O).
        core = bridge.bridge
        pure = []
        for i in range(300):
            start = time.perf_counter()
            proto.encode(proto.joints(10 ** 6 + i, core.mapper.clamp(core.mapper.to_hexa(
                q0))[0], 10))
            pure.append((time.perf_counter() - start) * 1e3)

        frame_bytes = [proto.encode_camera_frame(i + 1, 0.1 * i, jpeg) for i in range(args.frames)]
        bridge.camera_latencies_ns.clear()
        for data in frame_bytes:
            peer.send_raw(data)
            time.sleep(0.1)
        time.sleep(0.2)
        camera_ms = [(pub_ns - rec_ns) * 1e-6 for rec_ns, pub_ns in bridge.camera_latencies_ns]
        decode = []
        buffer = np.frombuffer(jpeg, np.uint8)
        for _ in range(max(20, args.frames)):
            start = time.perf_counter()
            cv2.imdecode(buffer, cv2.IMREAD_COLOR)
            decode.append((time.perf_counter() - start) * 1e3)
        status = bridge.status()
    finally:
        executor.shutdown(timeout_sec=2.0)
        bridge.destroy_node()
        commander.destroy_node()
        rclpy.try_shutdown()
        peer.stop()
        tmp.cleanup()

    print(f'HEXA bridge latency through the fake peer on loopback ({os.cpu_count()} cores)')
    if joint_ms:
        print(f'  joint command received -> frame on the wire: {_stats(joint_ms)}  '
              f'(target <= 2 ms median)')
    else:
        print('  joint command received -> frame on the wire: NO SAMPLES (link not up?)')
    print(f'    baseline, core + JSON encoding alone: {_stats(pure)}')
    if camera_ms:
        print(f'  {width}x{height} JPEG ({len(jpeg) / 1024:.0f} KiB, q{args.quality}) received '
              f'-> camera/image_raw published: {_stats(camera_ms)}  (target <= 10 ms median)')
        print(f'    baseline, cv2.imdecode alone: {_stats(decode)}; bridge / decode = '
              f'{np.median(camera_ms) / np.median(decode):.2f}x')
    else:
        print('  camera: NO SAMPLES')
    print(f'  frames sent {status["frames_sent"]}, peer violations {peer.violations}, '
          f'camera frames published {status.get("camera_published", 0)}, received by the '
          f'subscriber {len(images)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
