"""The precomputed offset limits (config/offset_limits.yaml): made for the shipped CPG, equal to
a fresh bisection, and ignored when made for another configuration."""

import numpy as np
import pytest
import yaml

from hexfft_bringup.gait.offset_choice import offset_limits_by_bisection
from hexfft_bringup.gait.step_planning import build_planner, build_twin, limits_file
from hexfft_bringup.tools.planning_loop import gait_manager_parameters


@pytest.fixture(scope='module')
def shipped():
    params = gait_manager_parameters()
    twin = build_twin(params)
    return params, twin, build_planner(params, twin)


def test_the_shipped_offset_limits_are_those_of_the_shipped_cpg(shipped):
    params, twin, planner = shipped
    assert planner.limits_loaded.startswith('offset limits from'), planner.limits_loaded
    table = yaml.safe_load(limits_file(params).read_text())
    rows = table['limits']['_check_stroke']
    rng = np.random.default_rng(5)
    # A few entries found again from scratch: a change to the CPG's checks that was not
    # followed by `python -m hexfft_bringup.gait.step_planning` fails here.
    for name, check in (('_check_stroke', planner.check_stroke),
                        ('_check_photograph', planner._check_photograph)):
        for index in rng.choice(len(rows), size=2, replace=False):
            length = twin.step_range.minimum + index * table['grid_m']
            lower, upper = offset_limits_by_bisection(check, length,
                                                      twin.config.max_stroke_offset)
            np.testing.assert_allclose(table['limits'][name][index], [lower, upper],
                                       atol=1.5e-6, err_msg=f'{name} at {length:.3f} m')


def test_the_shipped_entry_forecasts_are_those_of_the_shipped_cpg(shipped):
    params, twin, planner = shipped
    table = yaml.safe_load(limits_file(params).read_text())
    entries = table['entry_touchdowns']
    assert len(entries) >= 5  # every 2 cm of the step range (0.06-0.153 m)
    length = sorted(entries)[3]
    np.testing.assert_allclose(planner._entry_cache[round(length, 6)], entries[length])
    # Found again from scratch (a walk from the ready posture, zero offsets, no turn).
    planner._entry_cache.pop(round(length, 6))
    np.testing.assert_allclose(planner.entry_forecast(length), entries[length], atol=2e-9)


def test_a_table_for_another_configuration_is_not_used(shipped, tmp_path):
    params, twin, _ = shipped
    table = yaml.safe_load(limits_file(params).read_text())
    table['key'] = '0' * 16
    table['limits']['_check_stroke'][0] = [[-1.0] * 6, [1.0] * 6]
    path = tmp_path / 'offset_limits.yaml'
    path.write_text(yaml.safe_dump(table))
    planner = build_planner(dict(params, offset_limits_file=str(path)), twin)
    assert 'another CPG configuration' in planner.limits_loaded
    lower, upper = planner.offset_limits(twin.step_range.minimum)
    assert np.all(lower > -1.0) and np.all(upper < 1.0)  # found, not read


def test_a_matching_table_is_used_as_written(shipped, tmp_path):
    params, twin, planner = shipped
    table = yaml.safe_load(limits_file(params).read_text())
    table['limits']['_check_stroke'][0] = [[-0.011] * 6, [0.012] * 6]
    path = tmp_path / 'offset_limits.yaml'
    path.write_text(yaml.safe_dump(table))
    used = build_planner(dict(params, offset_limits_file=str(path)), twin)
    lower, upper = used.offset_limits(twin.step_range.minimum)
    np.testing.assert_array_equal(lower, -0.011)
    np.testing.assert_array_equal(upper, 0.012)


def test_a_missing_table_says_so(shipped, tmp_path):
    params, twin, _ = shipped
    planner = build_planner(dict(params, offset_limits_file=str(tmp_path / 'none.yaml')), twin)
    assert planner.limits_loaded.startswith('no table at')


def test_entry_forecasts_of_another_servo_model_are_not_used(shipped, tmp_path):
    params, twin, _ = shipped
    table = yaml.safe_load(limits_file(params).read_text())
    table['entry_servo_model'] = [0.0, 0.0]  # made by a twin without a servo model
    path = tmp_path / 'offset_limits.yaml'
    path.write_text(yaml.safe_dump(table))
    planner = build_planner(dict(params, offset_limits_file=str(path)), twin)
    assert planner.limits_loaded.startswith('offset limits from')  # the limits still hold
    assert not planner._entry_cache
