"""Where the fake robot's calibration is cached: beside the configuration, or the user's cache."""

import pathlib

from hexfft_bringup.sim import calibration_loop
from hexfft_interfaces.config import CONFIG_DIR_ENV


def _config_dir(tmp_path):
    config = tmp_path / 'share' / 'config'
    config.mkdir(parents=True)
    (config / 'camera.yaml').write_text('{}\n')
    return config


def test_cache_beside_a_writable_configuration(tmp_path, monkeypatch):
    config = _config_dir(tmp_path)
    monkeypatch.setenv(CONFIG_DIR_ENV, str(config))
    assert calibration_loop.default_cache_dir() == config / 'calibration'


def test_cache_in_the_user_cache_when_the_configuration_is_read_only(tmp_path, monkeypatch):
    # An installed share directory: not writable by its user. (Tests run as root in CI, where
    # a chmod would not stop a write, so the permission answer is what is replaced here.)
    config = _config_dir(tmp_path)
    monkeypatch.setenv(CONFIG_DIR_ENV, str(config))
    monkeypatch.setenv('XDG_CACHE_HOME', str(tmp_path / 'cache'))
    writable = calibration_loop.os.access
    monkeypatch.setattr(calibration_loop.os, 'access',
                        lambda path, mode: (pathlib.Path(path) != config and
                                            writable(path, mode)))
    assert calibration_loop.default_cache_dir() == tmp_path / 'cache' / 'hexfft' / 'calibration'
    monkeypatch.delenv('XDG_CACHE_HOME')
    assert calibration_loop.default_cache_dir() == (pathlib.Path.home() / '.cache' / 'hexfft' /
                                                    'calibration')


def test_the_cache_key_changes_with_the_lens(tmp_path):
    camera = tmp_path / 'camera.yaml'
    camera.write_text('{}\n')
    files = {'camera': camera}
    lens = (640, 480, 685.0, 685.0, 319.5, 239.5, -0.2, 0.05, 0.0, 0.0, 0.0)
    key = calibration_loop._cache_key({}, 'controller', files, lens=lens)
    assert key == calibration_loop._cache_key({}, 'controller', files, lens=lens)
    assert key != calibration_loop._cache_key({}, 'controller', files,
                                              lens=(*lens[:6], -0.25, *lens[7:]))
    assert key != calibration_loop._cache_key({}, 'controller', files, lens=None)


def test_the_cache_key_changes_with_the_robots_servos_only_where_they_differ(tmp_path):
    # The robot photographs the board with the servos it walks with (their play in the
    # photograph posture is in the calibration); the default robot keeps its old key.
    from hexfft_bringup.sim.fake_robot import FakeRobotConfig

    camera = tmp_path / 'camera.yaml'
    camera.write_text('{}\n')
    files = {'camera': camera}
    key = calibration_loop._cache_key({}, 'controller', files)
    assert key == calibration_loop._cache_key({}, 'controller', files, robot=FakeRobotConfig())
    slow = FakeRobotConfig(servo_time_constant_s=0.1, servo_slew_rate_rad_s=4.0)
    assert key != calibration_loop._cache_key({}, 'controller', files, robot=slow)
