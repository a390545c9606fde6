"""Each package.xml declares what its package imports, under the module's rosdep key.

The imports are read with ``ast`` (nothing is imported): every absolute ``import x`` and
``from x import y`` anywhere in a module, at module level or inside a function, counts by its
top-level name. Standard-library modules (``sys.stdlib_module_names``) and the package itself
are ignored; every other module must be in :data:`ROSDEP_KEYS` and its key must be an
``<exec_depend>`` of the package. The other way round, a declared ``hexfft_*`` package must be
imported, and every declared key must be one the table knows (a typo, or a dependency the code
no longer has). ``setup.py`` imports are ``<buildtool_depend>``; the third-party modules the
tests of a package import are its ``<exec_depend>`` or ``<test_depend>``.
"""

import ast
import pathlib
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ('hexfft_interfaces', 'hexfft_perception', 'hexfft_cpg', 'hexfft_bringup')

# Import name -> rosdep key (https://github.com/ros/rosdistro/blob/master/rosdep/python.yaml
# for the python3-* keys; ROS packages are their own keys).
ROSDEP_KEYS = {
    'ament_index_python': 'ament_index_python',
    'builtin_interfaces': 'builtin_interfaces',
    'cv2': 'python3-opencv',
    'geometry_msgs': 'geometry_msgs',
    'hexfft_bringup': 'hexfft_bringup',
    'hexfft_cpg': 'hexfft_cpg',
    'hexfft_interfaces': 'hexfft_interfaces',
    'hexfft_perception': 'hexfft_perception',
    'hypothesis': 'python3-hypothesis',
    'matplotlib': 'python3-matplotlib',
    'numpy': 'python3-numpy',
    'pytest': 'python3-pytest',
    'rcl_interfaces': 'rcl_interfaces',
    'rclpy': 'rclpy',
    'rosgraph_msgs': 'rosgraph_msgs',
    'scipy': 'python3-scipy',
    'sensor_msgs': 'sensor_msgs',
    'setuptools': 'python3-setuptools',
    'std_msgs': 'std_msgs',
    'websockets': 'python3-websockets',
    'yaml': 'python3-yaml',
    'visualization_msgs': 'visualization_msgs',
    'trajectory_msgs': 'trajectory_msgs',
    'mujoco': 'python3-mujoco-pip',
    # Not packaged for Debian/Ubuntu: rosdep's pip keys.
    'rosbags': 'python3-rosbags-pip',
    'mcap': 'python3-mcap-pip',
    'mcap_ros2': 'python3-mcap-ros2-support-pip',
}
# Keys with no import of their own: pytest-timeout is the plugin pyproject's `timeout` option
# needs.
PLUGIN_KEYS = {'python3-pytest-timeout'}
# The tests of each package (tests/integration runs the whole graph, started by bringup).
TEST_DIRS = {'hexfft_interfaces': ('interfaces',), 'hexfft_perception': ('perception',),
             'hexfft_cpg': ('cpg',), 'hexfft_bringup': ('bringup', 'integration')}
LOCAL_TEST_MODULES = {path.stem for path in (ROOT / 'tests').rglob('*.py')}
"""The tests' own helper modules (tests/*.py imported by name), which need no key."""


def imported_modules(paths):
    """Top-level names of the absolute imports in ``paths``: {name: [file:line, ...]}."""
    found = {}
    for path in paths:
        tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names:
                    shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
                    found.setdefault(top, []).append(f'{shown}:{node.lineno}')
    return found


def declared(package, tag):
    root = ET.parse(ROOT / 'src' / package / 'package.xml').getroot()
    return {element.text.strip() for element in root.findall(tag)}


def _missing(imports, keys, tag, package):
    problems = []
    for module, where in sorted(imports.items()):
        key = ROSDEP_KEYS.get(module)
        if key is None:
            problems.append(f'{where[0]} imports {module}, which ROSDEP_KEYS in '
                            f'{pathlib.Path(__file__).name} does not know: add its rosdep key')
        elif key not in keys:
            problems.append(f'{where[0]} imports {module}: add <{tag}>{key}</{tag}> to '
                            f'src/{package}/package.xml')
    return problems


@pytest.mark.parametrize('package', PACKAGES)
def test_exec_depends_cover_the_imports(package):
    modules = sorted((ROOT / 'src' / package / package).rglob('*.py'))
    assert modules
    imports = imported_modules(modules)
    imports.pop(package, None)
    problems = _missing(imports, declared(package, 'exec_depend'), 'exec_depend', package)
    assert not problems, '\n'.join(problems)


@pytest.mark.parametrize('package', PACKAGES)
def test_declared_keys_are_known_and_hexfft_packages_used(package):
    modules = sorted((ROOT / 'src' / package / package).rglob('*.py'))
    imported = set(imported_modules(modules))
    known = set(ROSDEP_KEYS.values()) | PLUGIN_KEYS
    problems = []
    for tag in ('exec_depend', 'test_depend', 'buildtool_depend', 'build_depend', 'depend'):
        for key in sorted(declared(package, tag)):
            if key not in known:
                problems.append(f'src/{package}/package.xml: <{tag}>{key}</{tag}> is no key '
                                'that ROSDEP_KEYS knows')
    for key in sorted(declared(package, 'exec_depend')):
        if key.startswith('hexfft_') and key not in imported:
            problems.append(f'src/{package}/package.xml: <exec_depend>{key}</exec_depend> but '
                            f'no module of {package} imports {key}')
    assert not problems, '\n'.join(problems)


@pytest.mark.parametrize('package', PACKAGES)
def test_buildtool_depends_cover_setup_py(package):
    imports = imported_modules([ROOT / 'src' / package / 'setup.py'])
    problems = _missing(imports, declared(package, 'buildtool_depend'), 'buildtool_depend',
                        package)
    assert not problems, '\n'.join(problems)


@pytest.mark.parametrize('package', PACKAGES)
def test_test_depends_cover_the_tests(package):
    tests = sorted(path for directory in TEST_DIRS[package]
                   for path in (ROOT / 'tests' / directory).rglob('*.py'))
    assert tests
    # Tests import across the packages; only third-party modules are checked here.
    imports = {module: where for module, where in imported_modules(tests).items()
               if not module.startswith('hexfft_') and module not in LOCAL_TEST_MODULES}
    keys = declared(package, 'exec_depend') | declared(package, 'test_depend')
    problems = _missing(imports, keys, 'test_depend', package)
    assert not problems, '\n'.join(problems)
    assert 'python3-pytest-timeout' in declared(package, 'test_depend')


def test_every_test_directory_belongs_to_a_package():
    owned = {directory for directories in TEST_DIRS.values() for directory in directories}
    assert owned == {path.name for path in (ROOT / 'tests').iterdir()
                     if path.is_dir() and not path.name.startswith(('.', '__'))}


def test_the_checker_sees_imports_inside_functions(tmp_path):
    module = tmp_path / 'probe.py'
    module.write_text('import os\n\ndef f():\n    import cv2\n    from scipy import fft\n'
                      '    from . import sibling\n    return cv2, fft, os, sibling\n')
    assert imported_modules([module]) == {'cv2': [f'{module}:4'], 'scipy': [f'{module}:5']}
