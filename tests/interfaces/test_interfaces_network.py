"""Network safety: discovery defaults to loopback; an explicit choice is respected."""

import os
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ET

from hexfft_interfaces.network import (
    DISCOVERY_RANGE_VARIABLE,
    FASTDDS_PROFILE,
    PROFILE_VARIABLES,
    ensure_large_sample_transport,
    ensure_local_discovery,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_default_is_applied_when_unset_or_empty():
    env = {}
    assert ensure_local_discovery(env) == 'LOCALHOST'
    assert env[DISCOVERY_RANGE_VARIABLE] == 'LOCALHOST'
    env = {DISCOVERY_RANGE_VARIABLE: ''}
    assert ensure_local_discovery(env) == 'LOCALHOST'


def test_explicit_value_is_respected():
    env = {DISCOVERY_RANGE_VARIABLE: 'SUBNET'}
    assert ensure_local_discovery(env) == 'SUBNET'
    assert env[DISCOVERY_RANGE_VARIABLE] == 'SUBNET'


def test_the_fastdds_profile_is_named_unless_the_user_configured_dds(tmp_path):
    env = {}
    assert ensure_large_sample_transport(env, cwd=str(tmp_path)) == FASTDDS_PROFILE
    assert env == {PROFILE_VARIABLES[0]: FASTDDS_PROFILE}
    for name in PROFILE_VARIABLES:  # the user's own profile file wins
        env = {name: '/etc/my_fastdds.xml'}
        assert ensure_large_sample_transport(env, cwd=str(tmp_path)) == '/etc/my_fastdds.xml'
        assert env == {name: '/etc/my_fastdds.xml'}
    env = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}  # another middleware: not ours to touch
    assert ensure_large_sample_transport(env, cwd=str(tmp_path)) is None
    assert env == {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    env = {'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}
    assert ensure_large_sample_transport(env, cwd=str(tmp_path)) == FASTDDS_PROFILE
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<profiles/>')  # Fast DDS loads it
    env = {}
    assert ensure_large_sample_transport(env, cwd=str(tmp_path)) is None
    assert env == {}


def test_the_profile_adds_a_shared_memory_segment_for_whole_frames():
    ns = {'p': 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'}
    root = ET.parse(FASTDDS_PROFILE).getroot()
    descriptors = root.findall('p:transport_descriptors/p:transport_descriptor', ns)
    assert [d.findtext('p:type', namespaces=ns) for d in descriptors] == ['SHM']
    segment = int(descriptors[0].findtext('p:segment_size', namespaces=ns))
    assert segment >= 2 * 1280 * 720 * 3  # two HEXA frames, bgr8
    participant = root.find('p:participant', ns)
    assert participant.get('is_default_profile') == 'true'
    used = [t.text for t in participant.findall('p:rtps/p:userTransports/p:transport_id', ns)]
    assert used == [descriptors[0].findtext('p:transport_id', namespaces=ns)]
    # Only added: the rmw's own transports and discovery settings are left alone.
    assert participant.find('p:rtps/p:useBuiltinTransports', ns) is None


def test_the_session_runs_on_loopback_in_its_own_domain():
    assert os.environ[DISCOVERY_RANGE_VARIABLE] in ('LOCALHOST', os.environ.get(
        'HEXFFT_EXPECT_DISCOVERY_RANGE', 'LOCALHOST'))
    assert 1 <= int(os.environ['ROS_DOMAIN_ID']) <= 200


def test_a_fresh_process_gets_the_default():
    env = {k: v for k, v in os.environ.items() if k != DISCOVERY_RANGE_VARIABLE}
    for name in PROFILE_VARIABLES:
        env.pop(name, None)
    code = ('import os, hexfft_interfaces as h; h.ensure_local_discovery(); '
            f'print(os.environ[{DISCOVERY_RANGE_VARIABLE!r}]); '
            f'print(os.environ[{PROFILE_VARIABLES[0]!r}])')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True, timeout=60, cwd=str(ROOT))
    assert out.stdout.split() == ['LOCALHOST', FASTDDS_PROFILE]
    env[DISCOVERY_RANGE_VARIABLE] = 'SUBNET'
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.split()[0] == 'SUBNET'


def test_every_entry_point_that_starts_rclpy_applies_the_default_first():
    offenders = []
    for path in sorted((ROOT / 'src').rglob('*.py')):
        text = path.read_text()
        if 'rclpy.init(' in text:
            first_init = text.index('rclpy.init(')
            guard = text.find('ensure_local_discovery(')
            if guard < 0 or guard > first_init:
                offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, f'call ensure_local_discovery() before rclpy.init in {offenders}'


def test_reserved_domains_are_exclusive_while_held():
    from hexfft_interfaces.network import reserve_domain_id

    first, first_lock = reserve_domain_id(first_guess=0)
    second, second_lock = reserve_domain_id(first_guess=first - 1)  # starts at the held one
    try:
        assert 1 <= first <= 200 and 1 <= second <= 200
        assert second != first
    finally:
        first_lock.close()
        second_lock.close()
