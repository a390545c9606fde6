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
