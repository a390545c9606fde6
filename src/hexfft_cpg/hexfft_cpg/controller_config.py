"""The CPG controller's configuration read from a ``cpg_node`` parameter file (no rclpy)."""

import pathlib

from hexfft_interfaces.config import config_path, node_parameters


def controller_config_from_file(cpg_file=None):
    """The CPG controller's configuration from a ``cpg_node`` parameter file.

    The offline tools, the planner's twin and the fake robot's calibration use it so that they
    run the controller with the parameters the CPG node would run with.

    Parameters
    ----------
    cpg_file : path, optional
        Default ``config/cpg.yaml`` (:func:`hexfft_interfaces.config.config_path`).

    Returns
    -------
    hexfft_cpg.controller.ControllerConfig

    Raises
    ------
    hexfft_interfaces.config.ConfigError
        If the file is missing or holds no ``cpg_node: ros__parameters:`` mapping.
    """
    from hexfft_cpg.controller import ControllerConfig
    from hexfft_cpg.cpg_parameters import CONTROLLER_FIELDS

    path = pathlib.Path(cpg_file) if cpg_file else config_path('cpg.yaml')
    values = node_parameters(path, 'cpg_node')
    return ControllerConfig(**{field: values[name] for name, field in CONTROLLER_FIELDS.items()
                               if name in values})
