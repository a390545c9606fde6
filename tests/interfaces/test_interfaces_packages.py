"""Each src/ package is a real ament_python package, and every console script resolves."""

import importlib.metadata
import pathlib
import xml.etree.ElementTree as ET

import pytest

from hexfft_interfaces.config import CONFIG_OWNERS

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ('hexfft_interfaces', 'hexfft_perception', 'hexfft_cpg', 'hexfft_bringup')


@pytest.mark.parametrize('name', PACKAGES)
def test_ament_python_layout(name):
    pkg = ROOT / 'src' / name
    tree = ET.parse(pkg / 'package.xml').getroot()
    assert tree.get('format') == '3'
    assert tree.findtext('name') == name
    assert tree.findtext('license') == 'Apache-2.0'
    assert tree.findtext('version') == '0.1.0'
    assert len(tree.findtext('description').strip()) > 20
    assert tree.find('maintainer').get('email') and tree.findtext('maintainer').strip()
    assert tree.findtext('buildtool_depend') == 'python3-setuptools'
    assert tree.find('export/build_type').text == 'ament_python'
    assert {'rclpy'} <= {d.text for d in tree.findall('exec_depend')}
    assert (pkg / 'resource' / name).is_file()
    assert (pkg / 'setup.cfg').read_text().count(f'$base/lib/{name}') == 2
    assert (pkg / name / '__init__.py').is_file()


@pytest.mark.parametrize('name', PACKAGES)
def test_console_scripts_resolve(name):
    scripts = [ep for ep in importlib.metadata.distribution(name).entry_points
               if ep.group == 'console_scripts']
    for ep in scripts:
        assert callable(ep.load()), ep


@pytest.mark.parametrize('name', sorted(set(CONFIG_OWNERS.values())))
def test_package_installs_the_configuration_it_owns(name, tmp_path):
    """A workspace built without --symlink-install finds config/ files in
    share/<pkg>/config, where ``config_path`` looks: the wheel of each package carries the
    files that ``CONFIG_OWNERS`` gives it, and no others."""
    import shutil
    import subprocess
    import sys
    import zipfile

    # Build from a copy, so the checkout gets no build/ directory.
    shutil.copytree(ROOT / 'src' / name, tmp_path / 'src' / name,
                    ignore=shutil.ignore_patterns('*.egg-info', 'build', '__pycache__'))
    shutil.copytree(ROOT / 'config', tmp_path / 'config',
                    ignore=shutil.ignore_patterns('calibration'))
    subprocess.run([sys.executable, '-m', 'pip', 'wheel', '-q', '--no-deps',
                    '--no-build-isolation', '--disable-pip-version-check', '-w',
                    str(tmp_path / 'wheel'), str(tmp_path / 'src' / name)],
                   check=True, capture_output=True, timeout=120)
    (wheel,) = (tmp_path / 'wheel').glob(f'{name}-*.whl')
    prefix = f'{name}-0.1.0.data/data/share/{name}/config/'
    names = {entry[len(prefix):] for entry in zipfile.ZipFile(wheel).namelist()
             if entry.startswith(prefix)}
    assert names == {filename for filename, owner in CONFIG_OWNERS.items() if owner == name}
