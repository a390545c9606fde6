"""Network safety: discovery defaults to loopback; an explicit choice is respected."""

import os
import pathlib
import subprocess
import sys

from hexfft_interfaces.network import DISCOVERY_RANGE_VARIABLE, ensure_local_discovery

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


def test_the_session_runs_on_loopback_in_its_own_domain():
    assert os.environ[DISCOVERY_RANGE_VARIABLE] in ('LOCALHOST', os.environ.get(
        'HEXFFT_EXPECT_DISCOVERY_RANGE', 'LOCALHOST'))
    assert 1 <= int(os.environ['ROS_DOMAIN_ID']) <= 200


def test_a_fresh_process_gets_the_default():
    env = {k: v for k, v in os.environ.items() if k != DISCOVERY_RANGE_VARIABLE}
    code = ('import os, hexfft_interfaces as h; h.ensure_local_discovery(); '
            f'print(os.environ[{DISCOVERY_RANGE_VARIABLE!r}])')
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.strip() == 'LOCALHOST'
    env[DISCOVERY_RANGE_VARIABLE] = 'SUBNET'
    out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True,
                         check=True, timeout=60)
    assert out.stdout.strip() == 'SUBNET'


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
