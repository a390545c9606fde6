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
