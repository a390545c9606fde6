"""The command line of ``python -m hexfft_bringup.run``: checks and world overrides (no ROS)."""

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup import run


@pytest.mark.parametrize('argv, match', [
    (['--steps', '0'], '--steps'),
    (['--spacing', '-0.1'], '--spacing'),
    (['--hole-width', 'nan'], '--hole-width'),
    (['--holes', '0'], '--holes'),
    (['--real-time-factor', '0'], '--real-time-factor'),
    (['--robot', 'hexa'], '--hexa-url'),
])
def test_bad_options_exit_with_a_message(argv, match, capsys):
    with pytest.raises(SystemExit) as exited:
        run.parse_args(argv)
    assert exited.value.code == 2
    assert match in capsys.readouterr().err


def test_world_overrides_give_a_longer_uniform_field():
    args = run.parse_args(['--spacing', '0.105', '--holes', '130', '--hole-width', '0.035'])
    world = run._world_for(args)
    assert world.num_holes == 130
    npt.assert_allclose(np.diff(world.centres_x), 0.105)
    npt.assert_allclose(world.widths, 0.035)


def test_without_overrides_the_world_file_holds():
    world = run._world_for(run.parse_args([]))
    assert len(world.segments) == 2  # config/world.yaml: 9.5 cm, then the sudden change
    assert world.segments[0].period_m == pytest.approx(0.095)
