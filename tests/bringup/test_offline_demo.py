"""The interim demo (`make demo`): perception calibrated in the loop, the CPG walking the fake
robot. It checks what the pieces achieve today, not the unfinished closed loop."""

import json

from hexfft_bringup import run


def test_offline_demo_estimates_within_a_millimetre_and_walks(tmp_path, capsys):
    summary_file = tmp_path / 'summary.json'
    assert run.main(['--offline', '--steps', '2', '--spacing', '0.105', '--summary',
                     str(summary_file)]) == 0
    summary = json.loads(summary_file.read_text())
    assert summary['steps'] == 2
    assert summary['footfalls'] >= 6
    assert 0 <= summary['footfalls_in_holes'] <= summary['footfalls']
    assert abs(summary['estimated_periods_m'][0] - 0.105) <= 1e-3
    assert summary['true_period_m'] == 0.105
    assert 'unfinished' in capsys.readouterr().out
