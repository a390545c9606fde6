"""The import layers of the four packages, read with ``ast`` (no module is imported).

Rules (an "import" is any absolute or relative ``import`` / ``from ... import`` statement,
relative ones resolved against the module's own package):

1. Packages, anywhere in a module (also inside functions):
   ``hexfft_interfaces`` imports no other hexfft package; ``hexfft_cpg`` imports neither
   ``hexfft_perception`` nor ``hexfft_bringup``; ``hexfft_perception`` imports neither
   ``hexfft_cpg`` nor ``hexfft_bringup``.
2. Inside ``hexfft_bringup``, anywhere in a module: ``hexa/`` does not import ``sim/``;
   ``gait/`` does not import ``sim/`` (the planner never reads the plant's truth); ``sim/``
   imports neither ``gait/`` nor ``hexa/``.
3. Pure modules do not load ROS: at module level (the statements that run on import: the
   module body, including its top-level ``if``/``try``/``with`` blocks and class bodies, but not
   function bodies), no module imports ``rclpy`` or ``rcl_interfaces``, unless it is one of
   the modules that exist to talk ROS: files named ``*_node.py``, and :data:`ROS_MODULES`.
   Message packages (:data:`MESSAGE_PACKAGES`) are allowed at module level in those modules
   too, and in the message-conversion modules of ``hexfft_interfaces``
   (:data:`MESSAGE_MODULES`); nowhere else. A function may import any of them lazily.
"""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SRC = ROOT / 'src'
PACKAGES = ('hexfft_interfaces', 'hexfft_perception', 'hexfft_cpg', 'hexfft_bringup')

FORBIDDEN_PACKAGES = {
    'hexfft_interfaces': {'hexfft_perception', 'hexfft_cpg', 'hexfft_bringup'},
    'hexfft_cpg': {'hexfft_perception', 'hexfft_bringup'},
    'hexfft_perception': {'hexfft_cpg', 'hexfft_bringup'},
    'hexfft_bringup': set(),
}
FORBIDDEN_SUBPACKAGES = {  # inside hexfft_bringup
    'hexa': {'sim'},
    'gait': {'sim'},
    'sim': {'gait', 'hexa'},
}
ROS_CLIENT_PACKAGES = {'rclpy', 'rcl_interfaces'}
MESSAGE_PACKAGES = {'std_msgs', 'sensor_msgs', 'geometry_msgs', 'rosgraph_msgs',
                    'builtin_interfaces'}
# Besides the *_node.py files: the modules that exist to talk ROS (paths under src/).
ROS_MODULES = {
    'hexfft_bringup/hexfft_bringup/run.py',
    'hexfft_bringup/hexfft_bringup/run_monitor.py',
    'hexfft_interfaces/hexfft_interfaces/ros.py',
    'hexfft_interfaces/hexfft_interfaces/qos.py',
}
# hexfft_interfaces' conversions between messages and numpy (and their benchmark).
MESSAGE_MODULES = {
    'hexfft_interfaces/hexfft_interfaces/bench.py',
    'hexfft_interfaces/hexfft_interfaces/footfalls.py',
    'hexfft_interfaces/hexfft_interfaces/holes.py',
    'hexfft_interfaces/hexfft_interfaces/image.py',
    'hexfft_interfaces/hexfft_interfaces/joints.py',
    'hexfft_interfaces/hexfft_interfaces/markers.py',
    'hexfft_interfaces/hexfft_interfaces/stamps.py',
    'hexfft_interfaces/hexfft_interfaces/topics.py',
}


def modules(package):
    return sorted((SRC / package / package).rglob('*.py'))


def _resolve(node, path, src):
    """Absolute dotted names an import statement imports."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if node.level == 0:
        return [node.module] + [f'{node.module}.{alias.name}' for alias in node.names]
    # src/hexfft_bringup/hexfft_bringup/sim/world.py is in package hexfft_bringup.sim
    package = list(path.relative_to(src).parts[1:-1])
    base = package[:len(package) - (node.level - 1)]
    prefix = '.'.join(base + ([node.module] if node.module else []))
    return [prefix] + [f'{prefix}.{alias.name}' for alias in node.names]


def imports(path, module_level_only=False, src=SRC):
    """``[(line, dotted name)]`` of the imports of a module under ``src``
    (``from a import b`` gives both ``a`` and ``a.b``, since ``b`` may be a submodule)."""
    tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
    found = []
    pending = list(tree.body)
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.extend((node.lineno, name) for name in _resolve(node, path, src))
            continue
        if module_level_only and isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                   ast.Lambda)):
            continue
        pending.extend(ast.iter_child_nodes(node))
    return sorted(found)


def _where(path, line):
    return f'{path.relative_to(SRC)}:{line}'


@pytest.mark.parametrize('package', PACKAGES)
def test_package_layers(package):
    problems = []
    for path in modules(package):
        for line, name in imports(path):
            top = name.split('.')[0]
            if top in FORBIDDEN_PACKAGES[package]:
                problems.append(f'{_where(path, line)}: {package} must not import {top}')
    assert not problems, '\n'.join(sorted(set(problems)))


def test_bringup_subpackage_layers():
    problems = {}
    root = SRC / 'hexfft_bringup' / 'hexfft_bringup'
    for subpackage, forbidden in FORBIDDEN_SUBPACKAGES.items():
        paths = sorted((root / subpackage).rglob('*.py'))
        assert paths, subpackage
        for path in paths:
            for line, name in imports(path):
                parts = name.split('.')
                if parts[0] == 'hexfft_bringup' and len(parts) > 1 and parts[1] in forbidden:
                    problems.setdefault(_where(path, line), f'{subpackage}/ must not import '
                                                            f'{parts[1]}/ ({name})')
    assert not problems, '\n'.join(f'{where}: {text}' for where, text in problems.items())


@pytest.mark.parametrize('package', PACKAGES)
def test_pure_modules_do_not_load_ros(package):
    problems = []
    for path in modules(package):
        relative = str(path.relative_to(SRC))
        if path.name.endswith('_node.py') or relative in ROS_MODULES:
            continue
        allowed = MESSAGE_PACKAGES if relative in MESSAGE_MODULES else set()
        for line, name in imports(path, module_level_only=True):
            top = name.split('.')[0]
            if top in ROS_CLIENT_PACKAGES or (top in MESSAGE_PACKAGES and top not in allowed):
                problems.append(f'{_where(path, line)}: imports {top} at module level; import '
                                'it inside the function that needs it, or keep ROS in a node')
    assert not problems, '\n'.join(sorted(set(problems)))


def test_listed_modules_exist():
    for relative in ROS_MODULES | MESSAGE_MODULES:
        assert (SRC / relative).is_file(), relative


def test_the_reader_resolves_relative_and_sees_lazy_imports(tmp_path):
    package = tmp_path / 'hexfft_bringup' / 'hexfft_bringup' / 'hexa'
    package.mkdir(parents=True)
    probe = package / 'probe.py'
    probe.write_text('from ..sim import world\nfrom . import link\nimport rclpy\n\n'
                     'def f():\n    import std_msgs.msg\n\nclass C:\n    import rclpy.node\n')
    assert imports(probe, src=tmp_path) == [
        (1, 'hexfft_bringup.sim'), (1, 'hexfft_bringup.sim.world'), (2, 'hexfft_bringup.hexa'),
        (2, 'hexfft_bringup.hexa.link'), (3, 'rclpy'), (6, 'std_msgs.msg'), (9, 'rclpy.node')]
    assert [name for _, name in imports(probe, module_level_only=True, src=tmp_path)] == [
        'hexfft_bringup.sim', 'hexfft_bringup.sim.world', 'hexfft_bringup.hexa',
        'hexfft_bringup.hexa.link', 'rclpy', 'rclpy.node']
