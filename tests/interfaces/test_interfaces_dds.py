"""A 640x480 rgb8 image crosses real DDS on loopback bit-exact, through the contract's QoS."""

import numpy as np
import numpy.testing as npt
import pytest
from ros_helpers import Collector, spin_until, wait_for_publishers, wait_for_subscribers

from hexfft_interfaces import topics
from hexfft_interfaces.image import image_to_numpy, numpy_to_image
from hexfft_interfaces.ros import create_publisher, create_subscription


@pytest.mark.ros
def test_image_crosses_dds_bit_exact(ros_context, executor):
    import rclpy

    sender = rclpy.create_node('image_sender', context=ros_context)
    receiver = rclpy.create_node('image_receiver', context=ros_context)
    executor.add_node(sender)
    executor.add_node(receiver)
    try:
        publisher = create_publisher(sender, topics.CAMERA_IMAGE)
        received = Collector()
        subscription = create_subscription(receiver, topics.CAMERA_IMAGE, received)
        assert wait_for_subscribers(executor, publisher, 1, timeout_s=10.0)
        assert wait_for_publishers(executor, subscription, 1, timeout_s=10.0)
        image = np.random.default_rng(11).integers(0, 256, (480, 640, 3), dtype=np.uint8)
        msg = numpy_to_image(image, 'rgb8', frame_id='camera_optical_frame')

        def delivered():
            # Sensor QoS is best effort: a sample may be dropped, so offer it again.
            if not received.messages:
                publisher.publish(msg)
            return bool(received.messages)

        assert spin_until(executor, delivered, timeout_s=10.0, step_s=0.05)
        got = received.last
        assert (got.height, got.width, got.encoding) == (480, 640, 'rgb8')
        assert got.header.frame_id == 'camera_optical_frame'
        npt.assert_array_equal(image_to_numpy(got), image)
    finally:
        executor.remove_node(sender)
        executor.remove_node(receiver)
        sender.destroy_node()
        receiver.destroy_node()


_FRAME_SENDER = '''
import sys, time
import numpy as np
import rclpy
from rclpy.context import Context
from hexfft_interfaces import ensure_local_discovery, topics
from hexfft_interfaces.image import numpy_to_image
from hexfft_interfaces.ros import create_publisher
ensure_local_discovery()
context = Context()
rclpy.init(context=context)
node = rclpy.create_node('frame_sender', context=context)
pub = create_publisher(node, topics.CAMERA_IMAGE)
deadline = time.monotonic() + 20.0
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.01)
time.sleep(0.5)  # let the subscriber side match too
frame = np.random.default_rng(5).integers(0, 256, (480, 640, 3), dtype=np.uint8)
count = int(sys.argv[1])
start = time.monotonic()
for k in range(count):
    msg = numpy_to_image(frame, 'bgr8', frame_id=str(k))
    pub.publish(msg)
    time.sleep(max(0.0, start + (k + 1) / 30.0 - time.monotonic()))
time.sleep(0.5)
node.destroy_node()
rclpy.try_shutdown(context=context)
'''


@pytest.mark.ros
def test_camera_frames_between_processes_arrive_at_30_per_second(ros_context, executor):
    """0.92 MB frames at 30 Hz from another process all arrive (best effort, newest wins).

    Fast DDS's own 512 KiB shared-memory segment cannot hold such a frame, so without
    hexfft's profile (network.ensure_large_sample_transport) the frames cross as UDP fragments
    and a lost fragment loses the frame: 65-85 % arrived in the CPG benchmark.
    """
    import os
    import subprocess
    import sys

    import rclpy

    assert os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE'), 'the session sets the profile'
    receiver = rclpy.create_node('frame_receiver', context=ros_context)
    executor.add_node(receiver)
    received = Collector()
    subscription = create_subscription(receiver, topics.CAMERA_IMAGE, received)
    count = 60
    sender = subprocess.Popen([sys.executable, '-c', _FRAME_SENDER, str(count)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert wait_for_publishers(executor, subscription, 1, timeout_s=20.0)
        spin_until(executor, lambda: sender.poll() is not None, timeout_s=30.0, step_s=0.01)
        output = sender.communicate(timeout=10.0)[0]
    finally:
        if sender.poll() is None:
            sender.kill()
        receiver.destroy_node()
    assert sender.returncode == 0, output
    assert 'XMLPARSER' not in output, output
    ids = {int(m.header.frame_id) for m in received.messages}
    # 2 of 60 may go (a frame replaced before the spin took it); losses were 9-21 of 60.
    assert len(ids) >= count - 2, f'{len(ids)} of {count} frames arrived'
