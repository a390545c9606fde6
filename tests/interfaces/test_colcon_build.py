"""``colcon build`` of the four packages: config files in share/<pkg>/config, console scripts in
lib/<pkg>, and the installed lookup finding them (run only where colcon is installed)."""

import importlib.util
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ('hexfft_interfaces', 'hexfft_perception', 'hexfft_cpg', 'hexfft_bringup')

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec('colcon_core') is None or
    importlib.util.find_spec('colcon_ros') is None,
    reason='colcon is not importable from this Python (pip install colcon-common-extensions '
           'into the environment that runs the tests to check the colcon build)')


def test_colcon_build_installs_config_and_console_scripts(tmp_path):
    from hexfft_interfaces.config import CONFIG_OWNERS

    workspace = tmp_path / 'ws'
    ignore = shutil.ignore_patterns('*.egg-info', 'build', '__pycache__')
    shutil.copytree(ROOT / 'src', workspace / 'src', ignore=ignore)
    shutil.copytree(ROOT / 'config', workspace / 'config',
                    ignore=shutil.ignore_patterns('calibration'))
    # Installed outside the workspace, so that no config/ lies above the installed modules
    # and the lookup has to go through the ament index.
    install = tmp_path / 'install'
    env = dict(os.environ)
    env.pop('HEXFFT_CONFIG_DIR', None)
    # colcon runs setup.py with the interpreter it runs in: this one, with the project's
    # setuptools.
    build = subprocess.run(
        [sys.executable, '-c', 'import sys; from colcon_core.command import main; '
                               'sys.exit(main())',
         'build', '--base-paths', 'src', '--build-base', str(tmp_path / 'build'),
         '--install-base', str(install), '--event-handlers', 'console_direct-'],
        cwd=workspace, env=env, capture_output=True, text=True, timeout=240)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]

    for filename, owner in CONFIG_OWNERS.items():
        assert (install / owner / 'share' / owner / 'config' / filename).is_file(), filename
    scripts = {'hexfft_perception': {'perception_node', 'hexfft_calibrate', 'hexfft_estimate',
                                     'hexfft_perception_bench'},
               'hexfft_cpg': {'cpg_node'},
               'hexfft_bringup': {'fake_robot_node', 'hexa_bridge_node', 'fake_hexa_peer',
                                  'gait_manager_node'}}
    for package, names in scripts.items():
        assert {p.name for p in (install / package / 'lib' / package).iterdir()} == names

    # The installed packages, not the editable ones, and their config from share/.
    site = [str(next((install / name / 'lib').glob('python3*')) / 'site-packages')
            for name in PACKAGES]
    env['PYTHONPATH'] = os.pathsep.join(site)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(str(install / name) for name in PACKAGES)
    probe = subprocess.run(
        [sys.executable, '-c', 'import hexfft_interfaces.config as c; print(c.__file__); '
                               "print(c.config_path('world.yaml')); "
                               "print(c.config_path('hexa.yaml'))"],
        env=env, capture_output=True, text=True, timeout=60, check=True)
    module, world, hexa = probe.stdout.split()
    assert pathlib.Path(module).is_relative_to(install)
    assert world == str(install / 'hexfft_bringup' / 'share' / 'hexfft_bringup' / 'config' /
                        'world.yaml')
    assert hexa == str(install / 'hexfft_cpg' / 'share' / 'hexfft_cpg' / 'config' / 'hexa.yaml')
    estimate = subprocess.run(
        [str(install / 'hexfft_perception' / 'lib' / 'hexfft_perception' / 'hexfft_estimate'),
         '--help'], env=env, capture_output=True, text=True, timeout=60)
    assert estimate.returncode == 0, estimate.stderr
