"""The protocol conformance suite (hexa_conformance.py) against the fake HEXA peer."""

import pytest
from hexa_conformance import CHECKS

from hexfft_bringup.hexa.bridge import Secret
from hexfft_bringup.hexa.fake_peer import PeerConfig
from hexfft_bringup.sim.fake_robot import FakeRobotConfig
from hexfft_bringup.tools.fake_hexa_peer import simulated_peer

TOKEN = 'conformance-token'
CAMERA_YAML = """camera: {width: 160, height: 120, fx: 171.25, fy: 171.25, cx: 79.5, cy: 59.5}
photograph_mount: {x: 0.05, y: 0.0, z: 0.14, pitch_deg: 33.0, yaw_deg: 0.0, roll_deg: 0.0}
"""


@pytest.fixture(scope='module')
def peer(tmp_path_factory):
    camera_file = tmp_path_factory.mktemp('camera') / 'camera.yaml'
    camera_file.write_text(CAMERA_YAML)
    p = simulated_peer(Secret(TOKEN), PeerConfig(), noise=False, camera_file=str(camera_file),
                     robot_config=FakeRobotConfig(physics_dt_s=0.005))
    p.start()
    try:
        yield p
    finally:
        p.stop()


@pytest.mark.parametrize('check', CHECKS, ids=[c.__name__[len('check_'):] for c in CHECKS])
def test_the_fake_peer_conforms(peer, check):
    check(peer.url, TOKEN)
