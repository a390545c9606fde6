"""``python -m hexfft_bringup.tools.identify_servo``: the twin's servo model from a recording."""

import functools
import sys

import numpy as np
import pytest
import yaml

from hexfft_bringup.recording import BagWriter, qos_profile
from hexfft_bringup.sim.servo import ServoBank
from hexfft_bringup.tools.identify_servo import main
from hexfft_interfaces import topics
from hexfft_interfaces.joints import JOINT_NAMES

sys.path.insert(0, str(__import__('pathlib').Path(__file__).parents[1] / 'cpg'))
from test_servo_identification import _gait_like_commands  # noqa: E402


@functools.cache
def _store():
    from hexfft_bringup.recording import typestore

    return typestore()


def _serialized(q, t):
    """CDR of an 18-joint JointState stamped ``t`` (s), by the recording's own type store."""
    store = _store()
    stamp = store.types['builtin_interfaces/msg/Time'](
        sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
    msg = store.types['sensor_msgs/msg/JointState'](
        header=store.types['std_msgs/msg/Header'](stamp=stamp, frame_id=''),
        name=list(JOINT_NAMES), position=np.asarray(q, dtype=np.float64).ravel(),
        velocity=np.zeros(0), effort=np.zeros(0))
    return bytes(store.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


def _record(path, echo=False, tau=0.05, slew=6.0):
    """A recording of commands and the read-back of the plant's servos (or an echo)."""
    t, q = _gait_like_commands(seconds=3.0)
    t = t + 100.0
    bank = ServoBank(tau, slew, q[0].reshape(6, 3))
    bag = BagWriter(path)
    for spec in (topics.JOINT_COMMANDS, topics.JOINT_STATES):
        bag.add_topic('/' + spec.name, 'sensor_msgs/msg/JointState', qos_profile(True, False, 10))
    for i in range(t.size):
        measured = q[i] if echo else bank.position_rad.ravel()
        ns = int(t[i] * 1e9)
        bag.write('/' + topics.JOINT_STATES.name, ns, _serialized(measured, t[i]))
        bag.write('/' + topics.JOINT_COMMANDS.name, ns, _serialized(q[i], t[i]))
        bank.set_command(q[i].reshape(6, 3))
        for _ in range(5):
            bank.step(0.002)
    bag.close()
    return path


def test_a_recording_gives_the_twin_servo_parameters(tmp_path, capsys):
    bag = _record(tmp_path / 'walk')
    out = tmp_path / 'twin.yaml'
    assert main([str(bag), '--write', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'time constant' in printed and str(out) in printed
    params = yaml.safe_load(out.read_text())['gait_manager']['ros__parameters']
    assert params['twin_servo_time_constant_s'] == pytest.approx(0.05, rel=0.15)
    assert params['twin_servo_slew_rate_rad_s'] == pytest.approx(6.0, rel=0.15)


def test_an_echoing_robot_is_said_to_be_unidentifiable(tmp_path, capsys):
    bag = _record(tmp_path / 'echo', echo=True)
    out = tmp_path / 'twin.yaml'
    assert main([str(bag), '--write', str(out)]) == 1
    assert 'echoes them' in capsys.readouterr().out
    assert not out.exists()


def test_a_recording_without_read_back_fails_in_one_line(tmp_path, capsys):
    bag = BagWriter(tmp_path / 'commands_only')
    bag.add_topic('/' + topics.JOINT_COMMANDS.name, 'sensor_msgs/msg/JointState',
                  qos_profile(True, False, 10))
    for i in range(20):
        bag.write('/' + topics.JOINT_COMMANDS.name, i * 10_000_000,
                  _serialized(np.zeros(18), i * 0.01))
    bag.close()
    assert main([str(tmp_path / 'commands_only')]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count('\n') == 0 and '0 messages on /joint_states' in err
    assert main([str(tmp_path / 'missing')]) == 2
