"""Locate and read hexfft's YAML configuration files (no rclpy).

The configuration directory is found, in order, from

1. the ``HEXFFT_CONFIG_DIR`` environment variable (must exist when set),
2. the source tree: the first ``config/`` directory above this file that holds the file asked
   for (an editable install or a clone),
3. the ament share directory ``share/hexfft_cpg/config`` of an installed package.
"""

import os
import pathlib

import yaml

CONFIG_DIR_ENV = 'HEXFFT_CONFIG_DIR'


def config_path(filename):
    """Path of a hexfft configuration file.

    Parameters
    ----------
    filename : str
        Base name, for example ``'hexa.yaml'``.

    Returns
    -------
    pathlib.Path
        Existing file.

    Raises
    ------
    FileNotFoundError
        If no candidate directory holds ``filename``; the message lists where it looked.
    """
    tried = []
    env = os.environ.get(CONFIG_DIR_ENV)
    if env:
        candidate = pathlib.Path(env) / filename
        if candidate.is_file():
            return candidate
        tried.append(str(candidate))
    here = pathlib.Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / 'config' / filename
        if candidate.is_file():
            return candidate
        tried.append(str(candidate))
        if (parent / '.git').exists():
            break
    try:
        from ament_index_python.packages import get_package_share_directory

        candidate = pathlib.Path(get_package_share_directory('hexfft_cpg')) / 'config' / filename
        if candidate.is_file():
            return candidate
        tried.append(str(candidate))
    except Exception:  # noqa: BLE001 - ament_index is optional outside an ament install
        pass
    raise FileNotFoundError(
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

    Raises
    ------
    ValueError
        If the document is not a mapping.
    """
    with open(path, encoding='utf-8') as stream:
        data = yaml.safe_load(stream)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(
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
    ValueError
        If the node or its ``ros__parameters`` is missing.
    """
    data = load_yaml(path)
    section = data.get(node_name, data.get('/' + node_name))
    if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
        raise ValueError(f'{path}: no "{node_name}: ros__parameters:" mapping')
    return dict(section['ros__parameters'])
