"""The contract: topics, vocabularies, payload helpers, and that nobody bypasses them."""

import math
import pathlib
import re

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_interfaces import GaitCommand, GaitState, footfalls, holes, qos, stamps, topics

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_topic_names_are_relative_except_clock_and_unique():
    names = [spec.name for spec in topics.TOPICS]
    assert len(names) == len(set(names))
    for spec in topics.TOPICS:
        assert spec.name.startswith('/') == (spec is topics.CLOCK), spec.name


def test_qos_choices_follow_the_contract():
    for spec in (topics.HOLE_PERIOD, topics.HOLE_SPACING):
        assert spec.qos.durability.name == 'TRANSIENT_LOCAL'
        assert spec.qos.reliability.name == 'RELIABLE'
    assert topics.CAMERA_IMAGE.qos.reliability.name == 'BEST_EFFORT'
    for spec in (topics.GAIT_COMMAND, topics.STEP_LENGTH, topics.JOINT_COMMANDS):
        assert spec.qos.reliability.name == 'RELIABLE'


def test_readme_topic_table_matches_the_contract():
    readme = (ROOT / 'README.md').read_text()
    assert topics.topic_table_markdown() in readme, (
        'README topic table is out of date: paste hexfft_interfaces.topics.topic_table_markdown()')


def _python_sources():
    for path in sorted((ROOT / 'src').rglob('*.py')):
        if 'hexfft_interfaces' not in path.parts:
            yield path
    yield from sorted((ROOT / 'tests').rglob('*.py'))


def test_no_hard_coded_topic_names_outside_the_contract():
    literal = '|'.join(re.escape(spec.name.lstrip('/')) for spec in topics.TOPICS
                       if '/' in spec.name.lstrip('/'))
    slash_names = re.compile(r"""['"]/?(""" + literal + r""")['"]""")
    in_calls = re.compile(r"""create_(publisher|subscription)\([^)]*?,\s*f?['"]""")
    offenders = []
    for path in _python_sources():
        text = path.read_text()
        for pattern in (slash_names, in_calls):
            for match in pattern.finditer(text):
                line = text.count('\n', 0, match.start()) + 1
                offenders.append(f'{path.relative_to(ROOT)}:{line}: {match.group(0)}')
    assert not offenders, 'topic names must come from hexfft_interfaces.topics:\n' + '\n'.join(
        offenders)


def test_gait_command_parsing():
    assert GaitCommand.parse('walk') == (GaitCommand.WALK, None)
    assert GaitCommand.parse(' Walk 3 ') == (GaitCommand.WALK, 3)
    assert GaitCommand.parse('photograph') == (GaitCommand.PHOTOGRAPH, None)
    for bad in ('', 'run', 'walk -1', 'walk x', 'stop 2', 'walk 1 2'):
        with pytest.raises(ValueError):
            GaitCommand.parse(bad)
    assert GaitState.PHOTOGRAPH == 'photograph'


def test_footfall_rows_round_trip_and_validation():
    rows = np.random.default_rng(3).normal(size=(3, len(footfalls.FOOTFALL_COLUMNS)))
    msg = footfalls.footfalls_to_msg(rows)
    npt.assert_array_equal(footfalls.footfalls_from_msg(msg), rows)
    assert msg.layout.dim[1].label == 't_s,leg,x_m,y_m,z_m,in_hole,margin_m'
    with pytest.raises(ValueError):
        footfalls.footfalls_to_msg(np.zeros((2, 3)))
    msg.data = msg.data[:-1]
    with pytest.raises(ValueError):
        footfalls.footfalls_from_msg(msg)


def test_holes_round_trip():
    xs = np.array([0.2, 0.295, 0.39])
    msg = holes.holes_to_pose_array(xs, stamp=stamps.seconds_to_stamp(12.5))
    centres, yaw = holes.pose_array_to_holes(msg)
    npt.assert_allclose(centres[:, 0], xs)
    npt.assert_allclose(yaw, math.pi / 2)
    assert msg.header.frame_id == 'base_footprint'
    assert stamps.stamp_to_seconds(msg.header.stamp) == 12.5
    with pytest.raises(ValueError):
        holes.holes_to_pose_array([float('nan')])


def test_stamps():
    assert stamps.stamp_to_seconds(stamps.seconds_to_stamp(1.999999999)) == pytest.approx(
        1.999999999)
    with pytest.raises(ValueError):
        stamps.seconds_to_stamp(-1.0)


def test_qos_description():
    assert qos.describe(qos.LATCHED) == 'reliable, transient local, depth 1'
