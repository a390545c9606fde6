"""The planner's child process: start-up errors, the planner's refusals and a dead child reach
the gait manager as ValueError (it stops the robot); planner bugs as RuntimeError."""

import os
import signal

import pytest
from ros_helpers import wait_until

from hexfft_bringup.gait.planning_process import PlanningProcess
from hexfft_bringup.gait.step_planning import TwinPlanner, build_twin, planner_config
from hexfft_bringup.tools.planning_loop import gait_manager_parameters


@pytest.fixture
def planning():
    process = PlanningProcess(gait_manager_parameters(), timeout_s=60.0)
    yield process
    process.close()


@pytest.fixture(scope='module')
def shared():
    """One child for the tests that leave it alive (a start-up costs a second or two)."""
    process = PlanningProcess(gait_manager_parameters(), timeout_s=60.0)
    yield process
    process.close()


def _ready_joints():
    return build_twin(gait_manager_parameters()).ready_q


def test_a_bad_configuration_fails_at_start_saying_why(tmp_path):
    params = gait_manager_parameters()
    params['cpg_params_file'] = str(tmp_path / 'missing.yaml')
    process = PlanningProcess(params, timeout_s=60.0)
    try:
        with pytest.raises(ValueError, match='could not start.*missing.yaml'):
            process.wait_ready()
    finally:
        process.close()


def test_the_planners_refusal_is_a_value_error():
    # Its own child: the shared one may have joints already.
    process = PlanningProcess(gait_manager_parameters(), timeout_s=60.0)
    try:
        with pytest.raises(ValueError, match='no joint feedback'):
            process.plan(0.095, 0.06, None, blind=True)
    finally:
        process.close()


def test_a_planner_bug_is_a_runtime_error_with_the_childs_traceback(shared):
    with pytest.raises(RuntimeError, match='(?s)planning process failed.*unknown request'):
        shared._call('no_such_request')


def test_a_refusal_in_the_child_is_the_in_process_refusal(shared):
    # The equality of real plans is tested on a walk (test_planning_loop.py); here a blind
    # plan with no photograph yet, which the planner refuses.
    params = gait_manager_parameters()
    twin = build_twin(params)
    here = TwinPlanner(twin, planner_config(params, twin))
    for planner in (here, shared):
        planner.set_joints(twin.ready_q)
        planner.record_feet()
    with pytest.raises(ValueError, match='beyond the ground') as in_process:
        here.plan(0.095, 0.06, None, blind=True)
    with pytest.raises(ValueError) as in_child:
        shared.plan(0.095, 0.06, None, blind=True)
    assert str(in_child.value) == str(in_process.value)


def test_a_dead_child_is_a_value_error_not_a_hang(planning):
    planning.wait_ready()
    os.kill(planning.pid, signal.SIGKILL)
    planning.set_joints(_ready_joints())
    with pytest.raises(ValueError, match='planning process ended'):
        planning.plan(0.095, 0.06, None, blind=True)
    planning.close()
    planning.close()  # idempotent


def test_the_timeout_must_be_positive():
    with pytest.raises(ValueError, match='timeout_s'):
        PlanningProcess(gait_manager_parameters(), timeout_s=0.0)


def test_a_plan_over_the_timeout_ends_the_child_so_no_late_answer_is_mistaken():
    process = PlanningProcess(gait_manager_parameters(), timeout_s=60.0)
    try:
        process.wait_ready()
        process.timeout_s = 1e-9  # no plan answers this fast
        process.set_joints(_ready_joints())
        with pytest.raises(ValueError, match='did not answer'):
            process.plan(0.095, 0.06, None, blind=True)
        process.timeout_s = 60.0
        with pytest.raises(ValueError, match='planning process ended'):
            process.plan(0.095, 0.06, None, blind=True)
    finally:
        process.close()


class _PollSpy:
    """The parent's end of the pipe, recording the timeout of every ``poll``."""

    def __init__(self, conn):
        self._conn = conn
        self.timeouts = []

    def poll(self, timeout=0.0):
        self.timeouts.append(timeout)
        return self._conn.poll(timeout)

    def __getattr__(self, name):
        return getattr(self._conn, name)


def test_poll_ready_answers_at_once_and_turns_true_once_the_child_is_up():
    process = PlanningProcess(gait_manager_parameters(), timeout_s=60.0)
    spy = process._conn = _PollSpy(process._conn)
    try:
        first = process.poll_ready()
        # It never waits for the child: its only look at the pipe is a zero-timeout poll.
        assert spy.timeouts == [0]
        assert first is False  # asked right after the spawn, long before the child's imports
        assert wait_until(process.poll_ready, timeout_s=60.0, step_s=0.05), \
            'the child never became ready'
        # Every call looked without waiting; the answer was read (with the request timeout)
        # only once a zero-timeout poll had seen it waiting in the pipe.
        assert set(spy.timeouts[:-1]) == {0} and spy.timeouts[-1] == process.timeout_s
    finally:
        process.close()


def test_poll_ready_reports_a_child_that_could_not_start(tmp_path):
    params = gait_manager_parameters()
    params['cpg_params_file'] = str(tmp_path / 'missing.yaml')
    process = PlanningProcess(params, timeout_s=60.0)
    try:
        with pytest.raises(ValueError, match='could not start.*missing.yaml'):
            assert wait_until(process.poll_ready, timeout_s=60.0, step_s=0.05)
    finally:
        process.close()


def test_a_failure_between_requests_is_reported_to_the_next_request(monkeypatch):
    # The child's loop, in a thread of this process (so the planner can be broken).
    import multiprocessing
    import threading

    from hexfft_bringup.gait import planning_process

    def broken(self, more=None):
        raise RuntimeError('alternatives broke')

    monkeypatch.setattr(TwinPlanner, 'plan_alternates', broken)
    monkeypatch.setattr(TwinPlanner, 'plan_ahead', lambda self, period, spacing: 'ahead')
    parent, child = multiprocessing.Pipe()
    server = threading.Thread(target=planning_process._serve,
                              args=(child, gait_manager_parameters()), daemon=True)
    server.start()
    try:
        assert parent.poll(60.0) and parent.recv() == ('ok', None)
        parent.send(('plan_ahead', (None, None), (0.095, 0.06), {}))
        status, (value, _) = parent.recv()
        assert (status, value) == ('ok', 'ahead')
        parent.send(('plan', (None, _ready_joints()), (0.095, 0.06, None), {'blind': True}))
        status, trace = parent.recv()
        assert status == 'error' and 'alternatives broke' in trace
    finally:
        parent.send(('stop', (None, None), (), {}))
        server.join(10.0)
    assert not server.is_alive()


@pytest.mark.parametrize('shifts', [[0.05], [float('nan')]])
def test_shifts_for_alternatives_are_checked(shifts):
    params = gait_manager_parameters()
    twin = build_twin(params)
    with pytest.raises(ValueError, match='plan_ahead_shifts_m'):
        TwinPlanner(twin, planner_config(params, twin), ahead_shifts=shifts)
    assert TwinPlanner(twin, planner_config(params, twin),
                       ahead_shifts=[0.0, 0.002]).ahead_shifts == (0.002,)


def test_turn_carry_comes_from_the_parameters_and_is_checked():
    params = gait_manager_parameters(overrides={'turn_carry': 0.25})
    twin = build_twin(params)
    assert planner_config(params, twin).turn_carry == 0.25
    with pytest.raises(ValueError, match='turn_carry'):
        planner_config(gait_manager_parameters(overrides={'turn_carry': 1.5}), twin)
