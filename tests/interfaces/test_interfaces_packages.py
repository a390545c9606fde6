"""Each src/ package is a real ament_python package, and every console script resolves."""

import importlib.metadata
import pathlib
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ('hexfft_interfaces', 'hexfft_perception', 'hexfft_cpg', 'hexfft_bringup')


@pytest.mark.parametrize('name', PACKAGES)
def test_ament_python_layout(name):
    pkg = ROOT / 'src' / name
    tree = ET.parse(pkg / 'package.xml').getroot()
    assert tree.get('format') == '3'
    assert tree.findtext('name') == name
    assert tree.findtext('license') == 'Apache-2.0'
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


def test_hexfft_cpg_installs_the_configuration(tmp_path):
    """A workspace built without --symlink-install finds config/ in share/hexfft_cpg/config,
    where ``config_path`` looks: the wheel of hexfft_cpg carries every config/*.yaml."""
    import shutil
    import subprocess
    import sys
    import zipfile

    # Build from a copy, so the checkout gets no build/ directory.
    shutil.copytree(ROOT / 'src' / 'hexfft_cpg', tmp_path / 'src' / 'hexfft_cpg',
                    ignore=shutil.ignore_patterns('*.egg-info', 'build', '__pycache__'))
    shutil.copytree(ROOT / 'config', tmp_path / 'config',
                    ignore=shutil.ignore_patterns('calibration'))
    subprocess.run([sys.executable, '-m', 'pip', 'wheel', '-q', '--no-deps',
                    '--no-build-isolation', '--disable-pip-version-check', '-w',
                    str(tmp_path / 'wheel'), str(tmp_path / 'src' / 'hexfft_cpg')],
                   check=True, capture_output=True, timeout=120)
    (wheel,) = (tmp_path / 'wheel').glob('hexfft_cpg-*.whl')
    prefix = 'hexfft_cpg-0.1.0.data/data/share/hexfft_cpg/config/'
    names = {name[len(prefix):] for name in zipfile.ZipFile(wheel).namelist()
             if name.startswith(prefix)}
    assert names == {path.name for path in (ROOT / 'config').glob('*.yaml')}
