"""The step planner in a child process (pure: no rclpy).

A first plan, or the first on a new spacing, searches for seconds. In the gait manager's own
process that search holds the interpreter lock the CPG's 100 Hz thread, the HEXA bridge and
every executor need, and their threads wait their turn behind it: on 2 cores a thread sleeping
5 ms woke up to 97 ms late during a first plan, and through the HEXA bridge the robot held on
its 250 ms watchdog in the middle of the photograph posture. :class:`PlanningProcess` keeps the
:class:`~.step_planning.TwinPlanner` in a child process and has the same methods, so the gait
manager's thread waits on a pipe (which frees the lock) while the child plans.

Between requests the child works on: after a plan made ahead it plans the alternatives for
shifted maps (:meth:`~.step_planning.TwinPlanner.plan_alternates`) until the next request comes,
so the photograph's plan can take one of them instead of searching in the pause. A request
waits at most for the one alternative under way.
"""

import contextlib
import multiprocessing
import threading
import time
import traceback

import numpy as np

from hexfft_bringup.gait.step_planning import build_planner, build_twin


def _serve(conn, parameters):
    """The child: a TwinPlanner of ``parameters``, answering requests until ``stop``."""
    try:
        twin = build_twin(parameters)
        planning = build_planner(parameters, twin)
    except Exception as exc:  # noqa: BLE001 -- reported to the parent, which raises it
        conn.send(('value_error', f'the planning process could not start: {exc}'))
        return
    # The robot is still starting: make the first plan's entry forecasts now, unless the
    # offset-limits table carried them (about 1 s without it), and only then say ready.
    try:
        planning.warm_up()
    except Exception as exc:  # noqa: BLE001 -- reported to the parent, which raises it
        conn.send(('value_error', f'the planning process could not warm up: {exc!r}'))
        return
    conn.send(('ok', None))
    failed = None  # the traceback of a failure between requests
    while True:
        try:
            name, (standing_q, q), args, kwargs = conn.recv()
        except (EOFError, OSError):
            return  # the parent went away
        if name == 'stop':
            return
        if failed is not None:
            conn.send(('error', failed))
            failed = None
            continue
        try:
            if standing_q is not None:
                planning.set_joints(standing_q)
                planning.record_feet()
            if q is not None:
                planning.set_joints(q)
            if name == 'plan':
                value = planning.plan(*args, **kwargs)
            elif name == 'plan_ahead':
                value = planning.plan_ahead(*args, **kwargs)
            elif name == 'plan_alternates':
                value = planning.plan_alternates()
            else:
                raise RuntimeError(f'unknown request {name!r}')
            reply = ('ok', (value, planning.map_drift_m))
        except ValueError as exc:
            reply = ('value_error', str(exc))
        except Exception:  # noqa: BLE001 -- a planner bug: the parent raises it with the trace
            reply = ('error', traceback.format_exc())
        conn.send(reply)
        if name == 'plan_ahead':
            # While the robot takes the posture, and until the next request comes: the
            # alternatives the photograph's plan checks when the plan made ahead fails.
            try:
                planning.plan_alternates(more=lambda: not conn.poll(0))
            except Exception:  # noqa: BLE001 -- a planner bug: the next request reports it
                failed = traceback.format_exc()


class PlanningProcess:
    """A :class:`~.step_planning.TwinPlanner` in a child process, with its methods.

    Parameters
    ----------
    parameters : dict
        The gait manager's parameters (like
        :data:`~.step_planning.GAIT_MANAGER_PARAMETERS`); the child builds its twin and planner
        from them, as :class:`~.step_planning.TwinPlanner` in the parent would.
    timeout_s : float
        Longest wait for one answer (s; a first plan on a new spacing takes up to ~30 s on a
        loaded 2-core machine). Longer, or a child that ended, raises ValueError: the gait
        manager refuses the step and the robot stops.

    Notes
    -----
    The child is started with ``spawn`` (a fork of a process with DDS threads is not safe) and
    needs ~1-2 s to import (3 s measured while the rest of the graph starts on 2 cores);
    :meth:`wait_ready` waits for it, :meth:`poll_ready` asks without waiting (the gait manager
    takes the first photograph only once it is ready), and the first request waits too. It
    never imports rclpy and does no networking. :meth:`close` ends it.
    """

    def __init__(self, parameters, timeout_s=120.0):
        if not timeout_s > 0:
            raise ValueError(f'timeout_s must be positive, got {timeout_s}')
        self.timeout_s = float(timeout_s)
        context = multiprocessing.get_context('spawn')
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, dict(parameters)),
                                        name='hexfft_planner', daemon=True)
        self._process.start()
        child.close()
        self._lock = threading.Lock()
        self._ready = False
        self._started = time.monotonic()
        self._q = None
        self._standing_q = None  # the joints when the robot stood, for the child's record_feet
        self.map_drift_m = 0.0
        """The planner's map drift after the last plan (m), as ``FootfallPlanner.map_drift_m``."""

    @property
    def pid(self):
        """The child's process id."""
        return self._process.pid

    def _receive(self, what):
        if not self._conn.poll(self.timeout_s):
            # Its late answer would be taken for the next request's: end it for good.
            self._process.terminate()
            raise ValueError(f'the planning process did not answer {what} within '
                             f'{self.timeout_s:.0f} s (ended it)')
        return self._conn.recv()

    def _answer(self, status, value):
        if status == 'value_error':
            raise ValueError(value)
        if status != 'ok':
            raise RuntimeError(f'the planning process failed:\n{value}')
        return value

    def wait_ready(self):
        """Wait until the child has built its planner (ValueError if it could not)."""
        with self._lock:
            self._wait_ready_locked()

    def poll_ready(self):
        """Whether the child has built its planner, without waiting (False while a request
        is under way). ValueError if it could not, if it ended, or if it is not ready after
        ``timeout_s``."""
        if self._ready:
            return True
        if not self._lock.acquire(blocking=False):
            return False
        try:
            if not self._conn.poll(0):
                if not self._process.is_alive():
                    raise self._ended()
                if time.monotonic() - self._started > self.timeout_s:
                    self._process.terminate()
                    raise ValueError(f'the planning process did not start within '
                                     f'{self.timeout_s:.0f} s (ended it)')
                return False
            self._wait_ready_locked()
            return True
        finally:
            self._lock.release()

    def _wait_ready_locked(self):
        if self._ready:
            return
        try:
            self._answer(*self._receive('at start-up'))
        except (EOFError, OSError) as exc:
            raise self._ended() from exc
        self._ready = True

    def _ended(self):
        self._process.join(0.1)
        return ValueError(f'the planning process ended (exit code {self._process.exitcode})')

    def _call(self, name, *args, **kwargs):
        with self._lock:
            self._wait_ready_locked()
            try:
                joints, self._standing_q = (self._standing_q, self._q), None
                self._conn.send((name, joints, args, kwargs))
                value, self.map_drift_m = self._answer(*self._receive(repr(name)))
            except (EOFError, OSError, BrokenPipeError) as exc:
                raise self._ended() from exc
            return value

    def set_joints(self, q):
        """The robot's measured joint angles (6, 3) rad; sent with the next request."""
        self._q = np.array(q, dtype=float)

    def record_feet(self):
        """Keep the latest joints as where the feet stand; the child records them (FK) with
        the next request, so this costs no round trip and cannot fail."""
        if self._q is not None:
            self._standing_q = self._q

    def plan(self, period, spacing, holes, blind=False, hint=None):
        """:meth:`TwinPlanner.plan` in the child."""
        return self._call('plan', period, spacing, holes, blind=blind, hint=hint)

    def plan_ahead(self, period, spacing):
        """:meth:`TwinPlanner.plan_ahead` in the child."""
        return self._call('plan_ahead', period, spacing)

    def plan_alternates(self):
        """:meth:`TwinPlanner.plan_alternates` in the child, all of them (the child plans them
        between requests anyway; this waits for the rest, so a walk is repeatable)."""
        return self._call('plan_alternates')

    def close(self, timeout_s=5.0):
        """End the child (idempotent)."""
        if self._process.is_alive():
            with contextlib.suppress(OSError, BrokenPipeError):
                self._conn.send(('stop', (None, None), (), {}))
            self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(timeout_s)
        self._conn.close()
