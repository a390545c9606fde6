"""The results tool: page formatting (pure) and one quick item run for real."""

import json
import re
import subprocess
import sys

from hexfft_bringup.tools import results

FAKE_SUMMARY = {
    'steps': 100, 'footfalls': 626, 'footfalls_in_holes': 0, 'min_margin_m': 0.0096,
    'estimated_periods_m': [0.10497, 0.10503], 'true_period_m': 0.105,
    'mean_photograph_pause_s': 0.385, 'median_photograph_pause_s': 0.37, 'blind_steps': 0,
    'plans_ahead_taken': 97, 'alternatives_taken': 2, 'plans_ahead_refused': 0,
    'mean_pause_breakdown_s': {'posture': 0.2, 'estimate': 0.1},
    'outcome': 'done', 'reason': '', 'robot_time_s': 151.5,
}


def _run(stdout='', returncode=0):
    return results.Run(argv=('-m', 'hexfft_bringup.run', '--steps', '100'),
                       started_utc='2026-12-21 23:59 UTC', wall_s=412.4,
                       load_before=(3.25, 2.5, 1.0), load_after=(4.5, 3.0, 1.25),
                       returncode=returncode, stdout=stdout, stderr='boom' * returncode)


def test_page_holds_the_command_date_load_and_the_summary_table():
    body = results.summary_table(FAKE_SUMMARY)
    text = results.page('Long run', 'One long walk.', [_run()], body, 'machine X')
    assert 'python -m hexfft_bringup.run --steps 100' in text
    assert '2026-12-21 23:59 UTC' in text
    assert 'before 3.25 / 2.50 / 1.00, after 4.50 / 3.00 / 1.25' in text
    assert 'wall time 412 s' in text
    assert 'Machine: machine X.' in text
    assert '| footfalls in holes | 0 of 626 |' in text
    assert '| least margin (mm) | 9.6 |' in text
    assert '| accepted estimates | 104.97-105.03 mm (2) |' in text
    assert '| plans made ahead held / alternatives taken / searched again | 97 / 2 / 0 |' in text


def test_a_failed_command_shows_its_status_and_error():
    text = results.page('T', 'a', [_run(returncode=2)], [], 'm')
    assert '**exit status 2**' in text
    assert 'boomboom' in text


def test_planning_loop_table_sorted_with_seed_and_outcome():
    walk = {'spacing_m': 0.105, 'steps': 50, 'footfalls': 300, 'footfalls_in_holes': 0,
            'min_margin_m': 0.0063, 'blind_steps': 0, 'plans_ahead_taken': 47,
            'alternatives_taken': 2, 'plans_ahead_refused': 0,
            'median_photograph_pause_s': 0.47, 'outcome': 'done', 'reason': ''}
    stdout = '\n'.join(['noise line', json.dumps({**walk, 'spacing_m': 0.12}), json.dumps(walk)])
    rows = [{**r, 'seed': 2} for r in results.json_lines(stdout)]
    lines = results.planning_loop_table(rows)
    assert lines[2] == '| 0.105 | 2 | 50 | 0 of 300 | 6.3 | 0 | 47 / 2 / 0 | 0.470 | done |'
    assert lines[3].startswith('| 0.120 | 2 |')


def test_output_is_cut_to_its_end_and_tables_are_found():
    text = 'x' * 10 + '\n| a | b |\n|---|---|\n| 1 | 2 |'
    assert results.markdown_tables(text) == ['| a | b |', '|---|---|', '| 1 | 2 |']
    fenced = results.fenced_output('head\n' + 'y' * 50, limit=20)
    assert fenced[1] == '...\n' + 'y' * 20
    assert results.fenced_output('\n') == []


def test_quick_planning_loop_writes_its_page_and_the_index(tmp_path):
    done = subprocess.run(
        [sys.executable, '-m', 'hexfft_bringup.tools.results', '--quick',
         '--only', 'planning_loop', '--out', str(tmp_path)],
        capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    text = (tmp_path / 'planning_loop.md').read_text()
    assert 'python -m hexfft_bringup.tools.planning_loop --spacing 0.105 --steps 4 --seed 1' \
        in text
    assert 'load average (1 / 5 / 15 min) before' in text
    # The row of the run, whatever it walked (the planner's own figures are its tests'): on
    # the realistic plant this one stops safely after its first step (docs/known_issues.md).
    assert re.search(r'\| 0\.105 \| 1 \| [0-4] \|', text), text
    index = (tmp_path / 'index.md').read_text()
    assert '(planning_loop.md)' in index
    assert '(sweep.md)' not in index
