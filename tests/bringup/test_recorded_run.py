"""A recorded run of the whole graph, read with rosbags only (each message with the definition
recorded in the bag): one joint command per 10 ms of simulated time, and final markers that
hold every footfall."""

import numpy as np
import pytest

from hexfft_interfaces import topics

pytestmark = pytest.mark.ros

NS = 1_000_000_000


def _messages(path, *specs, log_times=False):
    from rosbags.highlevel import AnyReader

    names = {'/' + spec.name.lstrip('/') for spec in specs}
    out = {name: [] for name in names}
    with AnyReader([path]) as reader:  # no default typestore: the recorded definitions only
        connections = [c for c in reader.connections if c.topic in names]
        for connection, t_ns, raw in reader.messages(connections=connections):
            msg = reader.deserialize(raw, connection.msgtype)
            out[connection.topic].append((t_ns, msg) if log_times else msg)
    return [out['/' + spec.name.lstrip('/')] for spec in specs]


def test_joint_commands_are_100_per_simulated_second_on_the_grid(recording):
    commands, clock = _messages(recording, topics.JOINT_COMMANDS, topics.CLOCK)
    stamps = np.array([m.header.stamp.sec * NS + m.header.stamp.nanosec for m in commands])
    ticks = np.array([m.clock.sec * NS + m.clock.nanosec for m in clock])
    assert len(stamps) > 300 and np.all(np.diff(stamps) == 10_000_000)
    # Every 10 ms deadline from the first recorded clock reading on (the graph stops while
    # the last readings are on their way to the CPG).
    first, last = stamps[0], stamps[-1]
    assert first - ticks.min() <= 20_000_000 and ticks.max() - last <= 50_000_000
    whole = np.arange(first // NS + 1, last // NS)
    per_second = [int(np.count_nonzero((stamps - 1) // NS == s)) for s in whole]
    assert per_second == [100] * len(whole)


def test_the_last_markers_draw_every_footfall(recording):
    """The final picture comes after the walk's last footfalls (run publishes it once the
    robot has settled, not only on its timer)."""
    footfalls, markers = _messages(recording, topics.FOOTFALLS, topics.MARKERS, log_times=True)
    final_t, final = markers[-1]
    assert final_t >= footfalls[-1][0]
    rows = sum(m.layout.dim[0].size for _t, m in footfalls)
    assert rows >= 12  # two steps of six feet, and the tripod that lands after them
    drawn = {m.ns: len(m.points) for m in final.markers}
    assert drawn['footfalls_safe'] + drawn['footfalls_in_hole'] == rows


def test_the_fake_robots_servos_are_identified_from_the_recording(recording, capsys):
    """identify_servo recovers the fake robot's configured servo model from the recorded
    commands and read-back, or says that the read-back only echoes the commands."""
    import yaml

    from hexfft_bringup.tools.identify_servo import main
    from hexfft_interfaces.config import config_path

    robot = yaml.safe_load(config_path('fake_robot.yaml').read_text())
    robot = robot['fake_robot']['ros__parameters']
    readback = yaml.safe_load(config_path('world.yaml').read_text())['noise']['joint_readback']
    code = main([str(recording)])
    out = capsys.readouterr().out
    if not readback:
        assert code == 1 and 'echoes them' in out
        return
    assert code == 0, out
    tau = float(out.split('time constant ')[1].split(' ms')[0]) * 1e-3
    # Each servo's time constant is spread by servo_time_constant_spread (10 %) around it.
    assert tau == pytest.approx(robot['servo_time_constant_s'], rel=0.3), out
