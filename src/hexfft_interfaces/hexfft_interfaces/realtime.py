"""Real-time scheduling for the threads of a process that must keep a deadline (Linux).

Two rules, both measured through the HEXA bridge on a 2-core machine with a second core busy:

- The thread that keeps the deadline (the CPG's tick, the link's loop) runs under SCHED_FIFO
  (:func:`set_fifo_priority`): woken, it gets a core at once instead of queueing behind other
  processes.
- Every other thread that runs Python in that process runs under SCHED_FIFO too, at a lower
  priority (:func:`share_fifo_priority`). The deadline thread needs the interpreter lock, and a
  thread at normal scheduling that holds it can be preempted by another process for a whole
  scheduler slice while the deadline thread waits: a priority inversion. It cost the robot
  about 1-2 % of its joint frames (CPG tick gaps of 25-30 ms); with the other threads at
  SCHED_FIFO 1 the frames at the robot rose from 97.6-97.8 to 99.3 Hz in alternating runs at
  load 8-10 (inter-arrival p99 30 -> 14 ms).

SCHED_RESET_ON_FORK goes with every change, so processes and threads started later by such a
thread begin at normal scheduling: a CPU-bound child (perception's pipeline) never inherits a
real-time priority. The kernel's real-time throttling (95 % of each second by default) still
leaves other processes some time should a real-time thread spin.
"""

import os
import threading

__all__ = ['set_fifo_priority', 'share_fifo_priority']


def _check_priority(priority):
    if isinstance(priority, bool) or not isinstance(priority, int) or not 0 <= priority <= 99:
        raise ValueError(f'priority must be an integer 0-99, got {priority!r}')


def set_fifo_priority(priority, thread_id=0):
    """Put a thread under SCHED_FIFO ``priority`` (with SCHED_RESET_ON_FORK), if allowed.

    Parameters
    ----------
    priority : int
        1-99; 0 does nothing.
    thread_id : int, optional
        The thread's native id (``threading.Thread.native_id``); 0: the calling thread.

    Returns
    -------
    (int, str)
        The priority applied (0 when none) and, when refused, why (empty otherwise).

    Raises
    ------
    ValueError
        If ``priority`` is not an integer in 0-99.
    """
    _check_priority(priority)
    if priority == 0:
        return 0, ''
    setscheduler = getattr(os, 'sched_setscheduler', None)
    if setscheduler is None:
        return 0, 'this platform has no sched_setscheduler'
    try:
        setscheduler(thread_id, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
    except OSError as exc:
        return 0, f'SCHED_FIFO refused: {exc.strerror}'
    return priority, ''


def share_fifo_priority(priority, exclude=()):
    """Raise every live Python thread of this process that runs at normal scheduling to
    SCHED_FIFO ``priority`` (threads already real-time keep theirs), but CPU-bound workers.

    A CPU-bound thread under SCHED_FIFO runs ahead of every normal process on its core (a
    robot-side peer on the same machine waited up to 170 ms behind one): name such threads
    in ``exclude``.

    Call it once the threads exist (after the executors started): threads started later come
    up at normal scheduling.

    Parameters
    ----------
    priority : int
        1-99, below the deadline threads' own; 0 does nothing.
    exclude : iterable of str, optional
        Names (``threading.Thread.name``) of threads left as they are.

    Returns
    -------
    (int, str)
        How many threads were raised and, when the system refused, why (empty otherwise).

    Raises
    ------
    ValueError
        If ``priority`` is not an integer in 0-99.
    """
    _check_priority(priority)
    if priority == 0 or getattr(os, 'sched_getscheduler', None) is None:
        return 0, ''
    raised = 0
    exclude = set(exclude)
    for thread in threading.enumerate():
        native_id = thread.native_id
        if native_id is None or not thread.is_alive() or thread.name in exclude:
            continue
        try:
            policy = os.sched_getscheduler(native_id) & ~os.SCHED_RESET_ON_FORK
        except OSError:  # the thread ended meanwhile
            continue
        if policy not in (os.SCHED_OTHER, os.SCHED_BATCH):
            continue
        applied, refused = set_fifo_priority(priority, native_id)
        if refused and thread.is_alive():
            return raised, refused
        raised += bool(applied)
    return raised, ''
