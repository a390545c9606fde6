"""Check ROS parameter files against the node schemas before rclpy reads them (no rclpy).

rclpy drops an unknown parameter name silently, raises a type exception with a traceback for
a wrong type, and an RCLError for a YAML syntax error. :func:`check_parameter_file` reports
each as one line naming the file, the node, the parameter and the reason
(:class:`~hexfft_interfaces.parameters.ParameterError`); ``python -m hexfft_bringup.run
--params FILE`` calls it for every FILE, and ``python -m hexfft_interfaces.parameters
--check-file FILE`` does it alone. An integer given for a float is accepted (converted).
"""

import difflib
import json
import pathlib

import yaml

from .parameters import BUILTIN_PARAMETERS, NodeSchema, ParameterError, all_schemas, yaml_value


def _node_key(key):
    """The node name of a parameter-file section (``/ns/cpg_node`` -> ``cpg_node``)."""
    return str(key).strip('/').split('/')[-1]


def check_parameter_file(path, schemas=None):
    """Check a ROS parameter file against the schemas.

    Parameters
    ----------
    path : str or os.PathLike
    schemas : dict, optional
        ``{node name: NodeSchema}``; default :func:`all_schemas`.

    Returns
    -------
    dict
        ``{section key: {name: value}}``, values converted (an int for a float becomes a float).

    Raises
    ------
    ParameterError
        One line: ``'<file>: node <node>: parameter <name>: <reason>'`` (or the YAML error,
        an unknown node, a missing ``ros__parameters``).
    """
    schemas = all_schemas() if schemas is None else schemas
    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ParameterError(f'{path}: cannot read: {exc.strerror or exc}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ParameterError(f'{path}: YAML syntax error{where}: {problem}') from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParameterError(f'{path}: expected a mapping of node names to ros__parameters')
    checked = {}
    for key, section in data.items():
        node = _node_key(key)
        wildcard = node in ('*', '**')
        if not wildcard and node not in schemas:
            close = difflib.get_close_matches(node, list(schemas), n=1)
            hint = f' (did you mean {close[0]}?)' if close else ''
            raise ParameterError(f'{path}: unknown node {key!r}{hint}; hexfft nodes: '
                                 f'{", ".join(schemas)}')
        if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'),
                                                           dict):
            raise ParameterError(f'{path}: node {key}: expected "ros__parameters:" with a '
                                 f'mapping of parameters under it')
        extra = sorted(set(section) - {'ros__parameters'})
        if extra:
            raise ParameterError(f'{path}: node {key}: unknown keys {extra} beside '
                                 f'ros__parameters')
        values = section['ros__parameters']
        if wildcard:
            checked[key] = _check_wildcard(path, key, values, schemas)
            continue
        try:
            checked[key] = schemas[node].validate(values, partial=True)
        except ParameterError as exc:
            raise ParameterError(f'{path}: node {node}: parameter {exc}') from None
    return checked


def parameters_from_files(node, paths, schemas=None):
    """The parameters a node starts with from these files, as ``--params-file`` would give
    them: the schema's defaults, then each file's section for the node (and its ``/**``
    section's names the node has), in order.

    Parameters
    ----------
    node : str
        Node name (a key of ``schemas``).
    paths : iterable of str or os.PathLike
        Parameter files, later ones overriding earlier ones.
    schemas : dict, optional
        ``{node name: NodeSchema}``; default :func:`all_schemas`.

    Returns
    -------
    dict
        ``{name: value}``, converted.

    Raises
    ------
    ParameterError
        As :func:`check_parameter_file`.
    """
    schemas = all_schemas() if schemas is None else schemas
    schema = schemas[node]
    values = schema.defaults()
    for path in paths:
        for key, section in check_parameter_file(path, schemas).items():
            name = _node_key(key)
            if name == node or name in ('*', '**'):
                values.update((k, v) for k, v in section.items() if k in schema)
    return values


def _check_wildcard(path, key, values, schemas):
    """A ``/**`` section: each name must belong to some node, and be valid for each that has
    it."""
    out = {}
    for name, value in values.items():
        owners = [schema for schema in schemas.values() if name in schema]
        if name in BUILTIN_PARAMETERS:
            owners = [NodeSchema('*', '', '', ())]
        if not owners:
            raise ParameterError(f'{path}: node {key}: parameter {name}: not a parameter of '
                                 f'any hexfft node')
        for schema in owners:
            try:
                out.update(schema.validate({name: value}, partial=True))
            except ParameterError as exc:
                raise ParameterError(f'{path}: node {key} ({schema.node}): parameter '
                                     f'{exc}') from None
    return out


def write_checked_parameter_file(checked, path):
    """Write the converted sections of :func:`check_parameter_file` as a ROS parameter file
    (what rclpy then reads: integers given for doubles are doubles there)."""
    lines = []
    for key, values in checked.items():
        lines.append(f'{json.dumps(str(key))}:')
        lines.append('  ros__parameters:')
        lines += [f'    {name}: {yaml_value(value)}' for name, value in values.items()]
        if not values:
            lines[-1] += ' {}'
    pathlib.Path(path).write_text('\n'.join(lines) + '\n', encoding='utf-8')
