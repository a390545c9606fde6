"""Locate and read hexfft's YAML configuration files (no rclpy).

A configuration file is found, in order, in

1. the directory named by the ``HEXFFT_CONFIG_DIR`` environment variable,
2. the source tree: the first ``config/`` directory above this file that holds the file asked
   for, up to the checkout's root (an editable install or a clone),
3. ``share/<pkg>/config`` of the installed package that ships the file (:data:`CONFIG_OWNERS`),
   found through ``ament_index_python`` (a colcon workspace built without --symlink-install).

Every problem with a configuration file (missing, unreadable, not YAML, not a mapping, no
section for the node) raises :class:`ConfigError` with one line that names the file.
"""

import os
import pathlib

import yaml

CONFIG_DIR_ENV = 'HEXFFT_CONFIG_DIR'

# Which package installs which file into share/<pkg>/config (each package's setup.py).
CONFIG_OWNERS = {
    'cpg.yaml': 'hexfft_cpg',
    'hexa.yaml': 'hexfft_cpg',
    'perception.yaml': 'hexfft_perception',
    'camera.yaml': 'hexfft_perception',
    'fake_robot.yaml': 'hexfft_bringup',
    'gait_manager.yaml': 'hexfft_bringup',
    'hexa_bridge.yaml': 'hexfft_bringup',
    'mujoco_robot.yaml': 'hexfft_bringup',
    'world.yaml': 'hexfft_bringup',
    'world_ideal.yaml': 'hexfft_bringup',
    'plant_ideal.yaml': 'hexfft_bringup',
    'offset_limits.yaml': 'hexfft_bringup',
    'robot_generic_hexapod.yaml': 'hexfft_bringup',
    'recorder.yaml': 'hexfft_bringup',
    'markers.yaml': 'hexfft_bringup',
    'joint_relay.yaml': 'hexfft_bringup',
}


class ConfigError(ValueError):
    """A configuration file is missing or malformed; the message names the file."""


def _installed_candidate(filename):
    """``share/<owner>/config/<filename>`` of the installed owner package, or None."""
    owner = CONFIG_OWNERS.get(filename)
    if owner is None:
        return None
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:  # not an ament install: nothing to look up
        return None
    try:
        share = get_package_share_directory(owner)
    except (PackageNotFoundError, ValueError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        return None
    return pathlib.Path(share) / 'config' / filename


def config_path(filename, search_source_tree=True):
    """Path of a hexfft configuration file.

    Parameters
    ----------
    filename : str
        Base name, for example ``'hexa.yaml'``.
    search_source_tree : bool
        Look in the ``config/`` of the checkout this module lives in (step 2). False finds
        only what ``HEXFFT_CONFIG_DIR`` or an installed package provides.

    Returns
    -------
    pathlib.Path
        Existing file.

    Raises
    ------
    ConfigError
        If no candidate directory holds ``filename``; the message lists where it looked.
    """
    tried = []
    env = os.environ.get(CONFIG_DIR_ENV)
    if env:
        candidate = pathlib.Path(env) / filename
        if candidate.is_file():
            return candidate
        tried.append(str(candidate))
    if search_source_tree:
        for parent in pathlib.Path(__file__).resolve().parents:
            candidate = parent / 'config' / filename
            if candidate.is_file():
                return candidate
            tried.append(str(candidate))
            if (parent / '.git').exists():
                break
    candidate = _installed_candidate(filename)
    if candidate is not None:
        if candidate.is_file():
            return candidate
        tried.append(str(candidate))
    elif filename not in CONFIG_OWNERS:
        tried.append('no installed package ships it')
    else:
        tried.append(f'no installed {CONFIG_OWNERS[filename]} package')
    raise ConfigError(
        f'cannot find {filename}; set {CONFIG_DIR_ENV} to the directory holding it '
        f'(looked at: {", ".join(tried)})')


def load_yaml(path):
    """Read a YAML mapping.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    dict
        Empty for an empty file.

    Raises
    ------
    ConfigError
        If the file cannot be read, is not valid YAML or is not a mapping at top level.
    """
    try:
        with open(path, encoding='utf-8') as stream:
            data = yaml.safe_load(stream)
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read: {exc.strerror or exc}') from exc
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ConfigError(f'{path}: not valid YAML{where}: {problem}') from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(
            f'{path}: expected a YAML mapping at top level, got {type(data).__name__}')
    return data


def node_parameters(path, node_name):
    """The ``ros__parameters`` mapping of one node in a ROS 2 parameter file.

    Parameters
    ----------
    path : str or os.PathLike
        File of the form ``node_name: {ros__parameters: {...}}``.
    node_name : str

    Returns
    -------
    dict

    Raises
    ------
    ConfigError
        If the file cannot be read (see :func:`load_yaml`) or the node or its
        ``ros__parameters`` is missing.
    """
    data = load_yaml(path)
    section = data.get(node_name, data.get('/' + node_name))
    if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
        raise ConfigError(f'{path}: no "{node_name}: ros__parameters:" mapping')
    return dict(section['ros__parameters'])
