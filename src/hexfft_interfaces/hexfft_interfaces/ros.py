"""Small helpers that create publishers and subscriptions from a :class:`TopicSpec`, the shared
``main()`` body of every node (:func:`run_node`), and the way to spin nodes so a 100 Hz timer
keeps its rate next to CPU-heavy callbacks (:class:`ExecutorSet`), with the cyclic garbage
collector kept off the start-up heap (:func:`freeze_startup_heap`).
"""

import gc
import sys
import threading
import time


def create_publisher(node, spec, **kwargs):
    """``node.create_publisher`` with the spec's type, name and QoS."""
    return node.create_publisher(spec.msg_type, spec.name, spec.qos, **kwargs)


def create_subscription(node, spec, callback, **kwargs):
    """``node.create_subscription`` with the spec's type, name and QoS."""
    return node.create_subscription(spec.msg_type, spec.name, callback, spec.qos, **kwargs)


def freeze_startup_heap():
    """Keep the cyclic garbage collector off every object alive now (``gc.freeze``).

    A node's start-up leaves a heap of long-lived objects (rclpy, numpy, OpenCV, the nodes),
    and every full collection scans all of it while holding the interpreter lock: 26-86 ms in
    the whole graph's process, during which the CPG's 100 Hz tick thread cannot run (measured
    through the HEXA bridge: 12 full collections in an 8-step walk, CPG tick intervals up to
    100 ms, touchdowns up to 9 mm from the plan). Frozen, those objects are still freed by
    reference counting; only cycles among them wait for :func:`thaw_heap`.

    Call it once the nodes are built, before spinning. Returns nothing.
    """
    gc.collect()  # what is garbage now is not frozen with the rest
    gc.freeze()


def thaw_heap():
    """Undo :func:`freeze_startup_heap` (``gc.unfreeze``), so cycles among the frozen objects
    are collected again: for a process that starts graphs one after another (tests)."""
    gc.unfreeze()


def run_node(node_class, args=None, config_errors=(), multithreaded=False):
    """The body of every hexfft node's ``main()``: init, spin, clean shutdown.

    Applies the loopback discovery default before ``rclpy.init``, spins one ``node_class()``
    until Ctrl-C or external shutdown, then destroys the node and calls
    ``rclpy.try_shutdown()``. A configuration error (one of ``config_errors``, raised by the
    node's constructor) is printed without a traceback and gives exit status 2.

    Parameters
    ----------
    node_class : callable
        Builds the node (no arguments).
    args : list of str, optional
        Command-line arguments for ``rclpy.init``.
    config_errors : tuple of type
        Exceptions that mean "bad parameters".
    multithreaded : bool
        For nodes with several callback groups: spin with an :class:`ExecutorSet` (one
        SingleThreadedExecutor and thread per callback group), so a long callback in one
        group never delays another group's timer. (It used a ``MultiThreadedExecutor``, which
        starved the CPG's 100 Hz timer for up to 1.9 s; see :class:`ExecutorSet`.)

    Returns
    -------
    int
        Exit status: 0, or 2 for a configuration error.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    from .network import ensure_local_discovery

    ensure_local_discovery()
    rclpy.init(args=args)
    node = None
    spinners = None
    status = 0
    try:
        node = node_class()
        freeze_startup_heap()
        if multithreaded:
            spinners = ExecutorSet()
            spinners.add_node(node)
            spinners.spin()
        else:
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except tuple(config_errors) as exc:
        name = getattr(node_class, '__name__', 'node')
        print(f'{name}: {exc}', file=sys.stderr)
        status = 2
    finally:
        if spinners is not None:
            spinners.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return status


_GROUP_EXECUTOR_CLASS = None


def _group_executor_class():
    """The SingleThreadedExecutor subclass that serves chosen callback groups (built lazily)."""
    global _GROUP_EXECUTOR_CLASS
    if _GROUP_EXECUTOR_CLASS is not None:
        return _GROUP_EXECUTOR_CLASS
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.guard_condition import GuardCondition
    from rclpy.task import Task

    class CallbackGroupExecutor(SingleThreadedExecutor):
        """A SingleThreadedExecutor that waits on, and runs, only some callback groups.

        ``include``: serve only these groups; ``exclude``: serve every group but these (a
        live set, so a group dedicated later is dropped here too). The executor does not
        become ``node.executor`` unless ``owner`` is true: a node has one owning executor
        (it is woken when entities are created), the others rebuild their wait set on every
        wake-up anyway.
        """

        # rclpy's Executor.__del__ reads this attribute, which its __init__ sets near the end:
        # a Ctrl-C during start-up that interrupts __init__ otherwise prints a traceback from
        # the garbage collector ("no attribute '_sigint_gc'", seen in a CI run).
        _sigint_gc = None

        def __init__(self, *, context=None, include=None, exclude=None):
            super().__init__(context=context)
            self._include = include
            self._exclude = exclude if exclude is not None else set()

        def serves(self, group):
            if self._include is not None:
                return group in self._include
            return group not in self._exclude

        def add_node(self, node, owner=False):
            if owner:
                return super().add_node(node)
            with self._nodes_lock:
                if node in self._nodes:
                    return False
                self._nodes.add(node)
                self._guard.trigger()
                return True

        def can_execute(self, entity):
            return self.serves(entity.callback_group) and super().can_execute(entity)

        def _make_handler(self, entity, node, take_from_wait_list):
            # rclpy hands a node guard condition flagged by *another* executor to whoever
            # looks at node.guards; leave it to the executor that serves its group.
            if isinstance(entity, GuardCondition) and not self.serves(entity.callback_group):
                return Task(lambda: None, executor=self)
            return super()._make_handler(entity, node, take_from_wait_list)

    _GROUP_EXECUTOR_CLASS = CallbackGroupExecutor
    return CallbackGroupExecutor


class ExecutorSet:
    """Spin nodes with one SingleThreadedExecutor per callback group, each in its own thread.

    Why not a ``MultiThreadedExecutor``: in rclpy its one spin thread rebuilds the wait set in
    Python and hands every ready callback to a pool thread, so each timer tick needs several
    GIL hand-offs between threads. While another callback burns CPU in Python (a 0.1-0.6 s
    step-length solve), each hand-off waits up to ``sys.getswitchinterval()`` (5 ms) and the
    CPU-bound thread often wins the GIL back, so a 100 Hz timer ran at 5-20 Hz with gaps of
    up to 1.9 s. Why not one executor per node: callbacks of one node in different callback
    groups (the CPG timer and its solve) would then run one after the other.

    Here every callback group of every node (groups that exist when the node is added; later
    groups fall to the node's default-group thread) has its own wait set and thread; the
    callback runs in the thread that waited, so a tick costs one GIL acquisition. Different
    groups of one node run concurrently, which is what separate groups allow; callbacks in one
    group (also a reentrant one) run one at a time.

    Parameters
    ----------
    context : rclpy.context.Context, optional
        The context of the nodes (default: the global one).
    switch_interval_s : float, optional
        If given, ``sys.setswitchinterval`` for the whole process while the set runs (restored
        by :meth:`shutdown`): the longest a thread that wakes up waits for the GIL held by a
        CPU-bound thread. ``0.001`` bounds that wait at 1 ms instead of 5 ms.

    Examples
    --------
    >>> with ExecutorSet(context=context) as spinners:   # doctest: +SKIP
    ...     spinners.add_node(cpg_node)
    ...     spinners.add_node(perception_node)
    ...     spinners.start()
    ...     ...                                           # until done
    """

    def __init__(self, context=None, switch_interval_s=None):
        if switch_interval_s is not None and not switch_interval_s > 0:
            raise ValueError(f'switch_interval_s must be positive, got {switch_interval_s!r}')
        self._context = context
        self._switch_interval = switch_interval_s
        self._saved_switch_interval = None
        self._executors = []  # (executor, thread name)
        self._threads = []
        self._errors = []
        self._started = False
        self._stopping = False
        self._lock = threading.Lock()

    @property
    def executors(self):
        """The executors, one per (node, callback group) set, in the order they were made."""
        return [executor for executor, _name in self._executors]

    @property
    def errors(self):
        """Exceptions that stopped an executor thread (a callback raised)."""
        return list(self._errors)

    def add_node(self, node, dedicated_groups=None):
        """Give each of ``node``'s callback groups its own executor (and thread, once started).

        Parameters
        ----------
        node : rclpy.node.Node
        dedicated_groups : iterable of CallbackGroup, optional
            Groups that get their own thread; default: every group of the node's timers,
            subscriptions, services, clients and waitables except the default group. All
            other groups share the node's owning executor.

        Returns
        -------
        list of Executor
            The executors made for this node (owning executor first).
        """
        cls = _group_executor_class()
        context = self._context if self._context is not None else node.context
        if dedicated_groups is None:
            groups = []
            for entity in (list(node.timers) + list(node.subscriptions) + list(node.services)
                           + list(node.clients) + list(node.waitables) + list(node.guards)):
                group = entity.callback_group
                if group is not node.default_callback_group and group not in groups:
                    groups.append(group)
        else:
            groups = list(dedicated_groups)
        owner = cls(context=context, exclude=set(groups))
        owner.add_node(node, owner=True)
        made = [(owner, f'spin-{node.get_name()}')]
        for index, group in enumerate(groups):
            executor = cls(context=context, include={group})
            executor.add_node(node)
            made.append((executor, f'spin-{node.get_name()}-{_group_label(node, group, index)}'))
        with self._lock:
            self._executors.extend(made)
            if self._started:
                for executor, name in made:
                    self._start_thread(executor, name)
        return [executor for executor, _name in made]

    def start(self):
        """Start one daemon thread per executor (nodes added later start at once)."""
        with self._lock:
            if self._started:
                return self
            self._started = True
            if self._switch_interval is not None:
                self._saved_switch_interval = sys.getswitchinterval()
                sys.setswitchinterval(self._switch_interval)
            for executor, name in self._executors:
                self._start_thread(executor, name)
        return self

    def _start_thread(self, executor, name):
        thread = threading.Thread(target=self._spin, args=(executor,), name=name, daemon=True)
        self._threads.append(thread)
        thread.start()

    def _spin(self, executor):
        from rclpy.executors import ExternalShutdownException

        try:
            executor.spin()
        except ExternalShutdownException:
            pass
        except Exception as exc:  # a callback raised: keep it, keep the other threads up
            if self._stopping:
                # rclpy's own shutdown race (ros2/rclpy#968): shutdown() destroys the guard
                # condition while spin() may still build its next wait set, which then
                # raises AttributeError on the destroyed handle. Not a callback's error.
                return
            self._errors.append(exc)
            print(f'hexfft: executor thread {threading.current_thread().name} stopped: '
                  f'{exc!r}', file=sys.stderr)

    def spin(self, poll_s=0.1):
        """Start, then block until the context shuts down or a thread stops with an error.

        Raises
        ------
        Exception
            The first exception a callback raised (the other threads keep running until
            :meth:`shutdown`).
        """
        self.start()
        while True:
            if self._errors:
                raise self._errors[0]
            context = self._context
            if context is None and self._executors:
                context = self._executors[0][0].context
            if context is not None and not context.ok():
                return
            if self._threads and not any(t.is_alive() for t in self._threads):
                return
            time.sleep(poll_s)

    def shutdown(self, timeout_sec=5.0):
        """Stop every executor, join the threads, restore the switch interval.

        Returns
        -------
        bool
            Whether every thread finished within ``timeout_sec`` (each).
        """
        self._stopping = True
        for executor, _name in self._executors:
            executor.shutdown(timeout_sec=timeout_sec)
        finished = True
        for thread in self._threads:
            thread.join(timeout=timeout_sec)
            finished = finished and not thread.is_alive()
        if self._saved_switch_interval is not None:
            sys.setswitchinterval(self._saved_switch_interval)
            self._saved_switch_interval = None
        return finished

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.shutdown()


def _group_label(node, group, index):
    """A short thread-name label for a group: the kind of its first entity."""
    for kind, entities in (('timer', node.timers), ('sub', node.subscriptions),
                           ('srv', node.services), ('client', node.clients)):
        if any(entity.callback_group is group for entity in entities):
            return f'{kind}{index}'
    return f'group{index}'


def spin_nodes_in_threads(nodes, context=None, switch_interval_s=None):
    """Start an :class:`ExecutorSet` spinning ``nodes``; call ``shutdown()`` on it when done.

    Parameters
    ----------
    nodes : iterable of rclpy.node.Node
    context : rclpy.context.Context, optional
    switch_interval_s : float, optional
        See :class:`ExecutorSet`.

    Returns
    -------
    ExecutorSet
        Already started.
    """
    spinners = ExecutorSet(context=context, switch_interval_s=switch_interval_s)
    for node in nodes:
        spinners.add_node(node)
    return spinners.start()
