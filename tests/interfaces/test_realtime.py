"""SCHED_FIFO for deadline threads and for the threads that share their interpreter lock."""

import os
import subprocess
import sys
import threading

import pytest

from hexfft_interfaces.realtime import set_fifo_priority, share_fifo_priority

linux_only = pytest.mark.skipif(not hasattr(os, 'sched_setscheduler'), reason='Linux only')


def _policy(native_id):
    return os.sched_getscheduler(native_id) & ~os.SCHED_RESET_ON_FORK


@pytest.fixture
def restore_scheduling():
    """Every thread of this process back at its scheduling after the test."""
    saved = {t.native_id: (os.sched_getscheduler(t.native_id), os.sched_getparam(t.native_id))
             for t in threading.enumerate()}
    yield
    for native_id, (policy, param) in saved.items():
        try:
            os.sched_setscheduler(native_id, policy, param)
        except OSError:
            pass


def test_bad_priorities_are_refused_and_zero_does_nothing():
    for bad in (True, -1, 100, 1.0):
        with pytest.raises(ValueError, match='priority'):
            set_fifo_priority(bad)
        with pytest.raises(ValueError, match='priority'):
            share_fifo_priority(bad)
    assert set_fifo_priority(0) == (0, '')
    assert share_fifo_priority(0) == (0, '')


@linux_only
def test_threads_at_normal_scheduling_are_raised_and_real_time_ones_keep_theirs(
        restore_scheduling):
    release = threading.Event()
    normal = threading.Thread(target=release.wait, daemon=True)
    worker = threading.Thread(target=release.wait, name='cpu_bound_worker', daemon=True)
    deadline_ready = threading.Event()

    def deadline_thread():
        deadline_ready.applied = set_fifo_priority(5)
        deadline_ready.set()
        release.wait()

    deadline = threading.Thread(target=deadline_thread, daemon=True)
    normal.start()
    worker.start()
    deadline.start()
    deadline_ready.wait(5.0)
    try:
        if deadline_ready.applied[1]:
            pytest.skip(f'no real-time scheduling here: {deadline_ready.applied[1]}')
        raised, refused = share_fifo_priority(1, exclude=('cpu_bound_worker',))
        assert refused == ''
        assert raised >= 1  # ``normal``, and this thread unless an earlier test raised it
        assert _policy(normal.native_id) == os.SCHED_FIFO
        assert os.sched_getparam(normal.native_id).sched_priority == 1
        assert os.sched_getparam(deadline.native_id).sched_priority == 5
        assert _policy(worker.native_id) == os.SCHED_OTHER  # excluded by name
        assert _policy(threading.get_native_id()) == os.SCHED_FIFO
        # A second call finds nothing left at normal scheduling but the excluded one.
        assert share_fifo_priority(1, exclude=('cpu_bound_worker',))[0] == 0
    finally:
        release.set()
        normal.join(5.0)
        worker.join(5.0)
        deadline.join(5.0)


@linux_only
def test_a_process_started_by_a_raised_thread_runs_at_normal_scheduling(restore_scheduling):
    applied, refused = set_fifo_priority(1)
    if refused:
        pytest.skip(f'no real-time scheduling here: {refused}')
    assert _policy(0) == os.SCHED_FIFO
    child = subprocess.run(
        [sys.executable, '-c', 'import os; print(os.sched_getscheduler(0))'],
        capture_output=True, text=True, timeout=30, check=True)
    assert int(child.stdout) == os.SCHED_OTHER
