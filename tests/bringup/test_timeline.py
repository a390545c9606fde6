"""The per-step time line of a run: grouping by step and the PNG."""

import numpy as np
import numpy.testing as npt
import pytest

from hexfft_bringup.timeline import plot_timeline, step_table, timeline_path


def _footfalls(times, margins):
    rows = np.zeros((len(times), 7))
    rows[:, 0], rows[:, 6] = times, margins
    return rows


def test_each_step_gets_its_least_margin_and_pause():
    table = step_table([1.0, 2.0, 3.0], [0.095, 0.096, 0.094],
                       _footfalls([1.2, 1.7, 2.1, 2.6, 3.5], [0.012, 0.009, -0.003, 0.02, 0.015]),
                       pauses_s=[0.8, 0.4])
    npt.assert_allclose(table['least_margin_m'], [0.009, -0.003, 0.015])
    npt.assert_allclose(table['pause_s'], [0.8, 0.4, np.nan])
    npt.assert_allclose(table['step_m'], [0.095, 0.096, 0.094])
    empty = step_table([1.0, 2.0], [0.1, 0.1], np.zeros((0, 7)))
    assert np.all(np.isnan(empty['least_margin_m']))


def test_bad_input_raises():
    with pytest.raises(ValueError, match='step lengths'):
        step_table([1.0], [0.1, 0.1], [])
    with pytest.raises(ValueError, match='decrease'):
        step_table([2.0, 1.0], [0.1, 0.1], [])


def test_plot_is_written_next_to_the_footfall_map(tmp_path):
    assert timeline_path('out/demo_footfalls.png') == 'out/demo_footfalls_timeline.png'
    table = step_table([1.0, 2.0], [0.095, 0.096], _footfalls([1.5, 2.5], [0.01, -0.002]),
                       [0.5, 0.6])
    path = tmp_path / 'x_timeline.png'
    plot_timeline(str(path), table, [0.9, 1.9], [0.0951, 0.0949], true_period_m=0.095)
    assert path.stat().st_size > 10_000
