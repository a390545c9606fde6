"""rosbag2 recording: the writer core, a crash, and the recorder node, each read back with
readers independent of hexfft (rosbags' AnyReader; mcap with mcap_ros2's decoder)."""

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from ros_helpers import spin_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from hexfft_bringup.recording import BagWriter, qos_profile, recover
from hexfft_interfaces import topics
from hexfft_interfaces.footfalls import footfalls_to_msg


def _read_all(path):
    """(topic, type, receive time ns, deserialised message) of every message, by AnyReader."""
    from rosbags.highlevel import AnyReader

    out = []
    with AnyReader([path]) as reader:
        for conn, t_ns, raw in reader.messages():
            out.append((conn.topic, conn.msgtype, t_ns, reader.deserialize(raw, conn.msgtype)))
    return out


def _decode_with_mcap(path):
    """Decode every message with its own recorded schema through mcap_ros2 (Foxglove's)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    decoded = []
    (mcap_file,) = path.glob('*.mcap')
    with open(mcap_file, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        for schema, channel, message, ros_msg in reader.iter_decoded_messages():
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            decoded.append((channel.topic, message.log_time, ros_msg))
    return decoded


def _write_sample(path, flush_every=None):
    writer = BagWriter(path)
    writer.add_topic('/hole_period', 'std_msgs/msg/Float64', qos_profile(True, True, 1))
    writer.add_topic('/joint_commands', 'sensor_msgs/msg/JointState',
                     qos_profile(True, False, 10))
    writer.add_topic('/footfalls', 'std_msgs/msg/Float64MultiArray',
                     qos_profile(True, False, 100))
    for i in range(50):
        q = JointState(name=[f'j{k}' for k in range(18)], position=[0.01 * i] * 18,
                       velocity=[0.0] * 18, effort=[0.0] * 18)
        writer.write('/joint_commands', 1_000_000_000 + i * 10_000_000, serialize_message(q))
        if i % 10 == 0:
            writer.write('/hole_period', 1_000_000_000 + i * 10_000_000,
                         serialize_message(Float64(data=0.095 + i * 1e-5)))
        if flush_every and i % flush_every == 0:
            writer.flush()
    writer.write('/footfalls', 1_500_000_000, serialize_message(
        footfalls_to_msg([[1.5, 2, 0.3, 0.1, 0.0, 0.0, 0.012]])))
    return writer


def test_bag_reads_back_with_independent_readers(tmp_path):
    path = tmp_path / 'bag'
    writer = _write_sample(path)
    writer.set_custom_data('hexfft/note', 'sample')
    writer.close()
    writer.close()  # idempotent
    assert (path / 'metadata.yaml').is_file()
    rows = _read_all(path)
    by_topic = {}
    for topic, _type, _t, msg in rows:
        by_topic.setdefault(topic, []).append(msg)
    assert {k: len(v) for k, v in by_topic.items()} == {
        '/joint_commands': 50, '/hole_period': 5, '/footfalls': 1}
    np.testing.assert_allclose([m.data for m in by_topic['/hole_period']],
                               0.095 + np.arange(0, 50, 10) * 1e-5)
    np.testing.assert_allclose(by_topic['/joint_commands'][7].position, [0.07] * 18)
    assert by_topic['/footfalls'][0].layout.dim[1].label.startswith('t_s,leg')
    decoded = _decode_with_mcap(path)
    assert len(decoded) == len(rows)
    assert [d.data for t, _, d in decoded if t == '/hole_period'] == \
        [m.data for m in by_topic['/hole_period']]

    import yaml

    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['message_count'] == 56
    assert info['custom_data'] == {'hexfft/note': 'sample'}
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles'][0]
           for t in info['topics_with_message_count']}
    assert qos['/hole_period']['durability'] == 'transient_local'
    assert qos['/joint_commands']['depth'] == 10


def test_writer_refuses_an_existing_directory_and_unknown_types(tmp_path):
    with pytest.raises(ValueError, match='never overwritten'):
        BagWriter(tmp_path)
    writer = BagWriter(tmp_path / 'bag')
    with pytest.raises(ValueError, match='not a ROS 2 Jazzy message type'):
        writer.add_topic('/x', 'hexfft_msgs/msg/Nope', qos_profile(True, False, 1))
    writer.add_topic('/x', 'std_msgs/msg/Float64', qos_profile(True, False, 1))
    with pytest.raises(ValueError, match='twice'):
        writer.add_topic('/x', 'std_msgs/msg/Float64', qos_profile(True, False, 1))
    writer.close()


_CRASHING_WRITER = textwrap.dedent('''
    import sys, time
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    from hexfft_bringup.recording import BagWriter, qos_profile
    writer = BagWriter(sys.argv[1])
    writer.add_topic('/hole_period', 'std_msgs/msg/Float64', qos_profile(True, True, 1))
    for i in range(300):
        writer.write('/hole_period', i * 1000, serialize_message(Float64(data=float(i))))
        if i == 199:
            writer.flush()
            print('flushed 200', flush=True)
    time.sleep(60)
''')


def test_a_killed_writer_loses_only_what_it_had_not_flushed(tmp_path):
    crashed, recovered = tmp_path / 'crashed', tmp_path / 'recovered'
    proc = subprocess.Popen([sys.executable, '-c', _CRASHING_WRITER, str(crashed)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == 'flushed 200'
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    assert not (crashed / 'metadata.yaml').exists()
    counts = recover(crashed, recovered)
    assert counts == {'/hole_period': 200}
    rows = _read_all(recovered)
    assert [m.data for *_, m in rows] == [float(i) for i in range(200)]
    assert [t for _, _, t, _ in rows] == [i * 1000 for i in range(200)]


def test_recorder_node_records_every_topic_with_its_definition(ros_context, executor, tmp_path):
    import yaml
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from hexfft_bringup.recorder_node import RecorderNode
    from hexfft_interfaces.ros import create_publisher

    path = tmp_path / 'run'
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter('output_dir', value=str(path)), Parameter('camera_every', value=3)])
    source = Node('source', context=ros_context)
    executor.add_node(recorder)
    executor.add_node(source)
    pubs = {spec.name: create_publisher(source, spec) for spec in (
        topics.HOLE_PERIOD, topics.JOINT_COMMANDS, topics.FOOTFALLS, topics.CAMERA_IMAGE)}
    # Latched: published before the recorder matched, it still arrives.
    pubs['hole_period'].publish(Float64(data=0.095))
    assert spin_until(executor, lambda: all(
        p.get_subscription_count() >= 1 for p in pubs.values()), 10.0)
    for i in range(30):
        pubs['joint_commands'].publish(JointState(name=['a'], position=[float(i)]))
    pubs['footfalls'].publish(footfalls_to_msg([[0.5, 1, 0.2, 0.1, 0.0, 1.0, -0.004]]))
    from hexfft_interfaces.image import numpy_to_image

    frame = np.zeros((4, 6, 3), np.uint8)
    camera = '/' + topics.CAMERA_IMAGE.name
    for _ in range(9):  # best effort: wait for each frame so none is dropped on the way
        seen = recorder.received()[camera]
        pubs[topics.CAMERA_IMAGE.name].publish(numpy_to_image(frame, 'bgr8'))
        assert spin_until(executor, lambda s=seen: recorder.received()[camera] > s, 5.0)
    assert spin_until(executor, lambda: recorder.counts()['/joint_commands'] == 30
                      and recorder.counts()['/footfalls'] == 1, 10.0)
    hashes = {name: source.get_publishers_info_by_topic('/' + name)[0].topic_type_hash
              for name in pubs}
    executor.remove_node(recorder)
    recorder.destroy_node()
    counts = {}
    for topic, msgtype, _t, _msg in _read_all(path):
        counts[topic] = counts.get(topic, 0) + 1
        assert msgtype == next(s.type_name for s in topics.TOPICS if '/' + s.name == topic
                               or s.name == topic)
    assert counts == {'/hole_period': 1, '/joint_commands': 30, '/footfalls': 1, camera: 3}
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    recorded = {t['topic_metadata']['name']: t['topic_metadata']
                for t in info['topics_with_message_count']}
    assert set(recorded) == {('' if s.name.startswith('/') else '/') + s.name
                             for s in topics.TOPICS}
    for name, type_hash in hashes.items():  # the definitions rclpy itself speaks
        assert recorded['/' + name]['type_description_hash'] == str(type_hash)
    assert len(_decode_with_mcap(path)) == 35
