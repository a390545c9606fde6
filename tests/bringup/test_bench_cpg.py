"""Smoke test of ``python -m hexfft_bringup.tools.bench_cpg``: it runs and prints its table (no
timing)."""

import math
import os
import subprocess
import sys

import pytest

from hexfft_bringup.tools.bench_cpg import CONFIGURATIONS, format_table, interval_stats

pytestmark = pytest.mark.ros


def test_interval_stats_of_an_even_stream():
    stats = interval_stats([0.0, 0.01, 0.02, 0.03, 0.05])
    assert stats['messages'] == 5
    assert stats['rate_hz'] == pytest.approx(80.0)
    assert stats['p50_ms'] == pytest.approx(10.0)
    assert stats['max_ms'] == pytest.approx(20.0)
    assert math.isnan(interval_stats([0.0, 0.01])['rate_hz'])


def test_bench_runs_every_configuration_and_prints_the_table():
    proc = subprocess.run([sys.executable, '-m', 'hexfft_bringup.tools.bench_cpg',
                           '--seconds', '1'],
                          capture_output=True, text=True, timeout=240, env=dict(os.environ))
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout
    assert 'rate Hz' in out and 'p99 ms' in out and 'CPU/tick ms' in out
    rows = {line.split()[0]: line.split() for line in out.splitlines()
            if line.split() and line.split()[0] in CONFIGURATIONS}
    assert set(rows) == {'bare', 'bare-thread', 'cpg', 'cpg+perception'}, out
    for name, row in rows.items():
        assert float(row[1]) > 0, (name, row)  # messages arrived, a rate was computed
    assert 'frames/s processed' in ' '.join(rows['cpg+perception']), out
    assert 'rclpy timer' in ' '.join(rows['bare']), out
    assert 'tick thread' in ' '.join(rows['cpg']), out  # system time: the deadline thread
    assert 'errors:' not in out


def test_format_table_names_the_targets():
    row = {'name': 'bare', 'rate_hz': 100.0, 'p50_ms': 10.0, 'p99_ms': 10.2, 'max_ms': 10.4,
           'cpu_per_tick_ms': 0.15, 'process_cpu_pct': 10.0}
    table = format_table([row])
    assert 'targets: rate 99.8-100.2 Hz, p99 <= 10.5 ms, max <= 12 ms' in table
