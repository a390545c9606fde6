"""The Go MIND skill (hexa/skill), built here against the stand-in MIND drivers: the
conformance suite against the compiled skill on 127.0.0.1, and a short walk of the Python
bridge against it (``make test`` runs ``go vet`` and ``go test`` of the skill itself).
Skipped, saying why, where Go or Debian's gorilla/websocket is missing
(``apt-get install golang-go golang-github-gorilla-websocket-dev``)."""

import json
import os
import pathlib
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
from hexa_conformance import CHECKS
from rclpy.parameter import Parameter

from hexfft_bringup.hexa.bridge import Mode
from hexfft_bringup.tools.fake_hexa_peer import ready_posture
from hexfft_interfaces.joints import joint_state_from_array

REPO = pathlib.Path(__file__).resolve().parents[2]
SKILL_DIR = REPO / 'src' / 'hexfft_bringup' / 'hexfft_bringup' / 'hexa' / 'skill'
GO_CACHE = REPO / 'build' / 'go-cache'
"""The build cache ``make test`` fills too (``go vet`` and ``go test``), so the build here reuses
what it compiled."""
GORILLA = pathlib.Path('/usr/share/gocode/src/github.com/gorilla/websocket')
TOKEN = 'go-skill-test-token'
TOKEN_VAR = 'HEXFFT_TEST_HEXA_TOKEN'

pytestmark = pytest.mark.skipif(
    shutil.which('go') is None or not GORILLA.is_dir(),
    reason='the Go skill needs Debian\'s Go toolchain and WebSocket library: apt-get install '
           'golang-go golang-github-gorilla-websocket-dev')


def _go_env(tmp):
    env = dict(os.environ)
    env.update(GOFLAGS='-mod=mod', GOPROXY='off', GOSUMDB='off', GO111MODULE='on',
               GOCACHE=str(GO_CACHE), GOPATH=str(tmp / 'gopath'))
    return env


def _go(args, tmp, timeout_s=600):
    result = subprocess.run(['go', *args], cwd=SKILL_DIR, env=_go_env(tmp), timeout=timeout_s,
                            capture_output=True, text=True)
    assert result.returncode == 0, f'go {" ".join(args)}:\n{result.stdout}\n{result.stderr}'
    return result


@pytest.fixture(scope='module')
def go_tmp(tmp_path_factory):
    return tmp_path_factory.mktemp('go')


class SkillProcess:
    """The compiled skill on a free loopback port (its address read from its log)."""

    def __init__(self, binary):
        env = dict(os.environ, HEXFFT_HEXA_TOKEN=TOKEN, HEXFFT_HEXA_LISTEN='127.0.0.1:0')
        self.process = subprocess.Popen([str(binary)], env=env, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30.0
        self.url = None
        while time.monotonic() < deadline and self.url is None:
            line = self.process.stderr.readline()
            if not line:
                break
            if 'listening on' in line:
                self.url = f'ws://{line.split("listening on")[1].strip()}/hexfft'
        assert self.url, 'the skill did not report where it listens'

    def stop(self):
        """SIGTERM (MIND's way of closing a skill); returns the stand-in's driver call counts."""
        self.process.send_signal(signal.SIGTERM)
        out, _ = self.process.communicate(timeout=10.0)
        line = next(x for x in out.splitlines() if 'hexabody calls' in x)
        return json.loads(line.split('hexabody calls:')[1])


@pytest.fixture(scope='module')
def skill_binary(go_tmp):
    binary = go_tmp / 'hexfft-skill'
    _go(['build', '-o', str(binary), './cmd/hexfft-skill'], go_tmp)
    return binary


@pytest.fixture(scope='module')
def skill(skill_binary):
    process = SkillProcess(skill_binary)
    try:
        yield process
    finally:
        if process.process.poll() is None:
            process.stop()


@pytest.mark.parametrize('check', CHECKS, ids=[c.__name__[len('check_'):] for c in CHECKS])
def test_the_go_skill_conforms(skill, check):
    check(skill.url, TOKEN)


@pytest.mark.ros
def test_a_short_walk_of_the_bridge_against_the_go_skill(skill_binary, ros_context,
                                                         monkeypatch):
    """The Python bridge drives the compiled skill: the start-up move, then 2 s of 100 Hz
    commands; every command one frame, no robot error, MoveLegs per frame, StopLegs on the
    bridge's shutdown hold."""
    from hexfft_bringup.hexa.bridge_node import HexaBridgeNode

    process = SkillProcess(skill_binary)
    monkeypatch.setenv(TOKEN_VAR, TOKEN)
    node = HexaBridgeNode(context=ros_context, parameter_overrides=[
        Parameter('url', value=process.url), Parameter('token_env', value=TOKEN_VAR),
        Parameter('camera_rate_hz', value=0.0),
        Parameter('ready_joint_positions', value=[float(v) for v in ready_posture().ravel()])])
    try:
        assert node.wait_for_link(10.0), node.status()
        assert _wait(lambda: node.bridge.mode is Mode.HELD and
                     node.bridge.hold_reason == 'startup', 30.0), node.status()
        ready = node.bridge.mapper.from_hexa(node.bridge.ready_deg)
        frames_before = node.status()['frames_sent']
        start = time.monotonic()
        for k in range(200):
            q = ready.copy()
            q[:, 0] += 0.05 * np.sin(2 * np.pi * k / 100)
            node._on_joint_commands(joint_state_from_array(q))
            time.sleep(max(0.0, start + 0.01 * (k + 1) - time.monotonic()))
        status = node.status()
        assert status['frames_sent'] - frames_before == 200, status
        assert status['robot_errors'] == 0 and status['link_state'] == 'up', status
        assert status['robot_holds'] == 0, status
    finally:
        node.destroy_node()
        calls = process.stop()
    print(f'\ngo skill driver calls: {calls}')
    assert calls['MoveLegs'] >= 100, calls  # newest frame wins on a busy servo loop
    assert calls['StopLegs'] >= 1


def _wait(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()
