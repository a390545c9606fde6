"""The parameter schemas (pure): validation, generated files, parameter-file checks."""

import math
import pathlib

import pytest
import yaml

from hexfft_interfaces.parameter_files import (
    check_parameter_file,
    parameters_from_files,
    write_checked_parameter_file,
)
from hexfft_interfaces.parameters import (
    NodeSchema,
    ParameterError,
    ParameterSpec,
    all_schemas,
    generated_files,
    yaml_value,
)

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCHEMAS = all_schemas()


def test_every_node_has_a_schema_with_its_shipped_file():
    assert set(SCHEMAS) == {'cpg_node', 'perception_node', 'gait_manager', 'fake_robot',
                            'mujoco_robot', 'hexa_bridge', 'recorder', 'markers_node',
                            'joint_relay'}
    for schema in SCHEMAS.values():
        assert (ROOT / 'config' / schema.yaml_file).is_file()
        for spec in schema.specs:
            assert spec.description and '\n' not in spec.description, spec.name


@pytest.mark.parametrize('path', sorted(generated_files(ROOT)), ids=lambda p: p.name)
def test_shipped_yaml_and_docs_match_the_schemas(path):
    expected = generated_files(ROOT)[path]
    assert path.read_text(encoding='utf-8') == expected, (
        f'{path.relative_to(ROOT)} is out of date: python -m hexfft_interfaces.parameters '
        f'--write')


@pytest.mark.parametrize('node', sorted(SCHEMAS))
def test_shipped_yaml_reads_back_as_the_defaults_with_their_types(node):
    schema = SCHEMAS[node]
    values = yaml.safe_load((ROOT / 'config' / schema.yaml_file).read_text())
    values = values[node]['ros__parameters']
    defaults = schema.defaults()
    assert values == defaults
    for name, value in values.items():
        assert type(value) is type(defaults[name]), name
    assert check_parameter_file(ROOT / 'config' / schema.yaml_file) == {node: defaults}


def test_validation_reasons():
    rate = ParameterSpec('rate_hz', 'float', 100.0, 'rate', 'Hz', range=(0.0, 1000.0),
                         min_exclusive=True)
    assert rate.check(50) is None and rate.validate(50) == 50.0
    assert type(rate.validate(50)) is float
    assert rate.check(-5.0) == 'must be > 0 Hz, got -5.0'
    assert rate.check(0.0) == 'must be > 0 Hz, got 0.0'
    assert rate.check(2000.0) == 'must be <= 1000 Hz, got 2000.0'
    assert 'finite' in rate.check(math.nan)
    assert 'finite' in rate.check(math.inf)
    assert rate.check('fast') == "must be a number, got 'fast'"
    assert rate.check(True) == 'must be a number, got True'
    method = ParameterSpec('method', 'str', 'centres', 'estimator', choices=('centres', 'fft'))
    assert method.check('bogus') == "must be one of centres, fft; got 'bogus'"
    count = ParameterSpec('total_steps', 'int', 0, 'steps', range=(0, None))
    assert count.check(-1) == 'must be >= 0, got -1'
    assert count.check(1.5) == 'must be an integer, got 1.5'
    hsv = ParameterSpec('hsv', 'int[]', [1, 2, 3], 'bound', range=(0, 255), lengths=(3,))
    assert hsv.check([1, 2]) == 'must have 3 values, got 2'
    assert hsv.check([1, 2, 300]) == 'must be <= 255, got 300'
    assert 'list' in hsv.check(5)
    joints = ParameterSpec('q', 'float[]', [0.0], 'angles', 'rad', lengths=(1, 18))
    assert joints.validate([0, 1] * 9) == [0.0, 1.0] * 9
    with pytest.raises(ParameterError, match=r'^rate_hz: must be > 0 Hz, got -5.0$'):
        rate.validate(-5.0)


def test_specs_and_schemas_refuse_bad_definitions():
    with pytest.raises(ValueError, match='default'):
        ParameterSpec('x', 'float', -1.0, 'x', range=(0.0, None))
    with pytest.raises(ValueError, match='type'):
        ParameterSpec('x', 'double', 1.0, 'x')
    with pytest.raises(ValueError, match='twice'):
        NodeSchema('n', 'p', 'n.yaml', (ParameterSpec('x', 'bool', True, 'x'),
                                        ParameterSpec('x', 'bool', True, 'x')))


def test_schema_validate_names_unknown_parameters_with_a_hint():
    schema = SCHEMAS['cpg_node']
    with pytest.raises(ParameterError, match=r'^rate_hzz: unknown \(did you mean rate_hz\?\)'):
        schema.validate({'rate_hzz': 100.0})
    assert schema.validate({'use_sim_time': True}, partial=True) == {'use_sim_time': True}


def test_yaml_values_keep_their_type_through_yaml():
    for value in (1e-06, 2.5e-10, 1e20, 0.1, -0.0, 3, True, 'a "quoted" text', [1e-06, 2.0],
                  ['a', 'b'], [1, 2]):
        assert yaml.safe_load(f'v: {yaml_value(value)}')['v'] == value
        assert type(yaml.safe_load(f'v: {yaml_value(value)}')['v']) is type(value)


def _write(tmp_path, text, name='params.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize('text, needle', [
    ('cpg_node:\n  ros__parameters:\n    rate_hzz: 100.0\n',
     'node cpg_node: parameter rate_hzz: unknown (did you mean rate_hz?)'),
    ('cpg_node:\n  ros__parameters:\n    rate_hz: fast\n',
     "node cpg_node: parameter rate_hz: must be a number, got 'fast'"),
    ('cpg_node:\n  ros__parameters:\n    rate_hz: -5.0\n',
     'node cpg_node: parameter rate_hz: must be > 0 Hz, got -5.0'),
    ('perception_node:\n  ros__parameters:\n    min_confidence: 5.0\n',
     'node perception_node: parameter min_confidence: must be <= 1, got 5.0'),
    ('perception_node:\n  ros__parameters:\n    method: bogus\n',
     'parameter method: must be one of centres, fft, interp, argmax'),
    ('gait_manager:\n  ros__parameters:\n    total_steps: -1\n',
     'node gait_manager: parameter total_steps: must be >= 0, got -1'),
    ('cpg_nod:\n  ros__parameters:\n    rate_hz: 100.0\n',
     "unknown node 'cpg_nod' (did you mean cpg_node?)"),
    ('cpg_node:\n  rate_hz: 100.0\n', 'node cpg_node: expected "ros__parameters:"'),
    ('cpg_node:\n  ros__parameters:\n    rate_hz: [1.0\n', 'YAML syntax error at line'),
    ('/**:\n  ros__parameters:\n    no_such_thing: 1\n', 'not a parameter of any hexfft node'),
    ('/**:\n  ros__parameters:\n    warn_period_s: -1.0\n', 'warn_period_s: must be > 0 s'),
])
def test_parameter_file_errors_are_one_line_naming_file_node_parameter(tmp_path, text,
                                                                         needle):
    path = _write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        check_parameter_file(path, SCHEMAS)
    message = str(info.value)
    assert needle in message
    assert message.startswith(str(path))
    assert '\n' not in message


def test_parameter_file_missing_is_one_line(tmp_path):
    with pytest.raises(ParameterError, match='cannot read') as info:
        check_parameter_file(tmp_path / 'nope.yaml', SCHEMAS)
    assert '\n' not in str(info.value)


def test_parameter_file_converts_ints_for_doubles_and_writes_a_typed_copy(tmp_path):
    path = _write(tmp_path, '/cpg_node:\n  ros__parameters:\n    rate_hz: 200\n'
                            '    use_sim_time: true\n'
                            '/**:\n  ros__parameters:\n    warn_period_s: 3\n')
    checked = check_parameter_file(path, SCHEMAS)
    assert checked['/cpg_node'] == {'rate_hz': 200.0, 'use_sim_time': True}
    assert type(checked['/cpg_node']['rate_hz']) is float
    assert checked['/**'] == {'warn_period_s': 3.0}
    copy = tmp_path / 'checked.yaml'
    write_checked_parameter_file(checked, copy)
    again = yaml.safe_load(copy.read_text())
    assert again == {'/cpg_node': {'ros__parameters': {'rate_hz': 200.0, 'use_sim_time': True}},
                     '/**': {'ros__parameters': {'warn_period_s': 3.0}}}
    assert type(again['/cpg_node']['ros__parameters']['rate_hz']) is float


def test_descriptors_carry_description_unit_range_choices_and_read_only():
    schema = SCHEMAS['cpg_node']
    rate = schema['rate_hz'].descriptor()
    assert rate.description.endswith('[Hz]') and rate.read_only
    assert rate.floating_point_range[0].from_value == 0.0
    assert rate.floating_point_range[0].to_value == 1000.0
    assert '> 0' in rate.additional_constraints
    gait = schema['gait'].descriptor()
    assert 'tripod, wave, ripple' in gait.additional_constraints
    priority = schema['tick_thread_priority'].descriptor()
    assert (priority.integer_range[0].from_value, priority.integer_range[0].to_value) == (0, 99)
    live = schema['status_period_s'].descriptor()
    assert not live.read_only and 'while the node runs' in live.additional_constraints


def test_perception_methods_are_the_pipelines():
    from hexfft_perception.perception_parameters import METHODS
    from hexfft_perception.pipeline import PIPELINE_METHODS

    assert METHODS == PIPELINE_METHODS


def test_module_cli_check_and_check_file(tmp_path, capsys):
    from hexfft_interfaces.parameters import main

    assert main(['--check', '--root', str(ROOT)]) == 0
    bad = _write(tmp_path, 'cpg_node:\n  ros__parameters:\n    rate_hzz: 1.0\n')
    assert main(['--check-file', str(bad)]) == 2
    assert 'rate_hzz' in capsys.readouterr().err
    stale = tmp_path / 'root'
    (stale / 'config').mkdir(parents=True)
    assert main(['--check', '--root', str(stale)]) == 1


def test_parameters_from_files_are_the_defaults_then_each_files_section_in_order(tmp_path):
    first = tmp_path / 'first.yaml'
    first.write_text('/fake_robot:\n  ros__parameters:\n    servo_time_constant_s: 0.1\n'
                     '    servo_slew_rate_rad_s: 4\n'
                     'cpg_node:\n  ros__parameters:\n    rate_hz: 200.0\n')
    second = tmp_path / 'second.yaml'
    second.write_text('/**:\n  ros__parameters:\n    warn_period_s: 3.0\n'
                      'fake_robot:\n  ros__parameters:\n    servo_slew_rate_rad_s: 5.0\n')
    values = parameters_from_files('fake_robot', [first, second], SCHEMAS)
    defaults = SCHEMAS['fake_robot'].defaults()
    assert set(values) == set(defaults)
    assert values['servo_time_constant_s'] == 0.1
    assert values['servo_slew_rate_rad_s'] == 5.0 and isinstance(
        values['servo_slew_rate_rad_s'], float)
    assert values['warn_period_s'] == 3.0
    assert values['physics_dt_s'] == defaults['physics_dt_s']
    assert 'rate_hz' not in values
