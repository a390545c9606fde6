"""The bridge's WebSocket client: one asyncio loop in its own thread (no rclpy).

:class:`HexaLink` connects to the configured URL only (no proxy, no redirects), sends the
``hello`` with the token, waits for ``welcome``, then streams the text frames handed to
:meth:`HexaLink.send` from any thread and passes every validated robot message to its handlers.
Bad frames from the robot (corrupt, oversized, out of schema) are dropped and counted; the link
stays up. A link that fails, or a robot that stays silent for ``link_timeout_s``, is closed and
reopened after a :class:`Backoff` delay. A refused token or protocol
version is final: retrying cannot help, so the link stops and says so; ``busy`` (another bridge,
or a half-open session the skill has not freed yet) and ``expected_hello`` are retried.

While a session is up the loop also calls :meth:`LinkHandlers.on_tick` every ``tick_period_s``
(heartbeats, the start-up move): the link is alive from the welcome on, whether or not any ROS
executor spins yet.

Handlers run in the link thread and must be quick (the node hands camera frames to a worker).
The token is never logged; errors name the variable or file it came from instead.
"""

import asyncio
import collections
import contextlib
import math
import threading
import time

import numpy as np
import websockets
from websockets.asyncio.client import connect as _ws_connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI
from websockets.uri import parse_uri

import hexfft_bringup.hexa.protocol as proto
from hexfft_bringup.hexa.bridge import Secret
from hexfft_cpg.ticker import set_fifo_priority

UP = 'up'
DOWN = 'down'
CONNECTING = 'connecting'
LINK_STATES = (UP, DOWN, CONNECTING)

TRANSPORT_LIMIT_FACTOR = 8
"""websockets closes the connection (1009) on messages above ``max_size``; we set it this many
times our own limits so that merely oversized frames are dropped and counted instead."""


_JOINTS_PREFIX = '{"type":"joints"'
"""How :func:`hexfft_bringup.hexa.protocol.encode` starts a joint frame."""


class _Connect(_ws_connect):
    """``websockets`` connect that never follows a redirect: we talk only to the configured URL."""

    def process_redirect(self, exc):
        return exc


def validate_url(url):
    """Check a bridge URL.

    Parameters
    ----------
    url : str
        ``ws://host:port/path`` or ``wss://...``.

    Returns
    -------
    str
        The URL.

    Raises
    ------
    ValueError
        For anything but a ws/wss URL with a host, or with user info (the token is not sent
        in URLs).
    """
    if not isinstance(url, str) or not url:
        raise ValueError('hexa url must be a non-empty ws:// or wss:// URL')
    try:
        parsed = parse_uri(url)
    except InvalidURI as exc:
        raise ValueError(f'hexa url {url!r} is not a ws:// or wss:// URL: {exc}') from None
    if parsed.user_info is not None:
        raise ValueError('hexa url must not carry user:password; the token comes from the '
                         'environment or a token file')
    if not parsed.host:
        raise ValueError(f'hexa url {url!r} has no host')
    return url


class Backoff:
    """Exponential reconnect backoff with bounded random jitter.

    Parameters
    ----------
    initial_s : float
        First delay (s, > 0).
    max_s : float
        Largest delay (s, >= initial_s).
    factor : float
        Growth per failed attempt (>= 1).
    jitter : float
        Relative jitter in [0, 1): each delay is multiplied by a uniform factor in
        ``[1 - jitter, 1 + jitter]`` (so many bridges do not retry in lock-step), then capped.
    rng : numpy.random.Generator, optional
        Source of the jitter (seed it for reproducible delays).
    """

    def __init__(self, initial_s=0.2, max_s=5.0, factor=2.0, jitter=0.1, rng=None):
        for name, value in (('initial_s', initial_s), ('max_s', max_s), ('factor', factor)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'backoff {name} must be finite and > 0, got {value!r}')
        if max_s < initial_s or factor < 1.0:
            raise ValueError('backoff needs max_s >= initial_s and factor >= 1')
        if not 0.0 <= jitter < 1.0:
            raise ValueError(f'backoff jitter must lie in [0, 1), got {jitter!r}')
        self.initial_s, self.max_s, self.factor, self.jitter = initial_s, max_s, factor, jitter
        self._rng = rng if rng is not None else np.random.default_rng()
        self.attempts = 0

    def next_delay(self):
        """Delay (s) before the next attempt; grows with every call until :meth:`reset`."""
        base = min(self.initial_s * self.factor ** self.attempts, self.max_s)
        self.attempts += 1
        spread = 1.0 + self.jitter * (2.0 * float(self._rng.random()) - 1.0)
        return min(base * spread, self.max_s)

    def reset(self):
        """A session came up: start again from ``initial_s``."""
        self.attempts = 0



class LinkHandlers:
    """Callbacks of :class:`HexaLink` (all run in the link thread; override what you need)."""

    def on_link_state(self, state, detail):
        """The link went ``up``, ``down`` or ``connecting``; ``detail`` says why."""

    def on_welcome(self, msg, now):
        """The skill accepted us (validated ``welcome`` message, monotonic time)."""

    def on_robot_message(self, msg, now):
        """A validated ``error``, ``joint_state`` or ``held`` message."""

    def on_camera_frame(self, frame, received_ns):
        """A framed JPEG (:class:`~hexfft_bringup.hexa.protocol.CameraFrame`)."""

    def on_dropped(self, code, detail):
        """A robot frame was dropped (``code`` from :data:`hexa_protocol.ERROR_CODES`)."""

    def on_malformed_held(self, detail, now):
        """A ``held`` that broke the schema: dropped, but the robot says it holds."""

    def on_tick(self, now):
        """Periodic call while a session is up (monotonic time, s)."""

    def on_priority_refused(self, priority, reason):
        """The link thread could not get SCHED_FIFO ``priority``; ``reason`` says why."""


class HexaLink:
    """WebSocket client thread of the bridge.

    Parameters
    ----------
    url : str
        Where the skill listens; nothing else is ever contacted.
    token : Secret
    hello : callable
        ``hello(token_str) -> dict``: builds the ``hello`` message (the token goes in at send
        time only).
    handlers : LinkHandlers
    backoff : Backoff, optional
    connect_timeout_s : float
        Limit on TCP connect + WebSocket handshake + ``welcome``.
    link_timeout_s : float
        The robot silent this long (no message at all) -> the link is closed and reopened.
    max_text_bytes, max_jpeg_bytes : int
        Larger robot frames are dropped and counted.
    max_outbox : int
        Frames waiting for the socket; beyond it the oldest joint frames are dropped
        (newest wins; holds and heartbeats are never dropped, and counted in
        ``frames_dropped_backpressure``). The default holds more than a second of commands:
        after a stall of this thread every command handed over meanwhile is queued before the
        sender runs again, and each must reach the robot (32 dropped ten in one walk).
    ping_interval_s : float
        WebSocket keepalive pings.
    ssl : ssl.SSLContext, optional
        For ``wss://`` URLs.
    tick_period_s : float, optional
        Period of :meth:`LinkHandlers.on_tick` while a session is up (None: no ticks).
    priority : int
        SCHED_FIFO priority of the link thread (0: normal scheduling; see
        :func:`hexfft_cpg.ticker.set_fifo_priority`). On a loaded machine a thread at normal
        scheduling that wakes for a tick or a frame waits for a core long enough for the
        robot's watchdog to hold (writes 150-230 ms apart beside a busy core).
    """

    def __init__(self, url, token, hello, handlers, backoff=None, connect_timeout_s=2.0,
                 link_timeout_s=1.0, max_text_bytes=proto.DEFAULT_MAX_TEXT_BYTES,
                 max_jpeg_bytes=proto.DEFAULT_MAX_JPEG_BYTES, max_outbox=128,
                 ping_interval_s=1.0, ssl=None, tick_period_s=None, priority=0):
        self.url = validate_url(url)
        if not isinstance(token, Secret):
            raise ValueError('token must be a hexa_bridge.Secret')
        for name, value in (('connect_timeout_s', connect_timeout_s),
                            ('link_timeout_s', link_timeout_s),
                            ('ping_interval_s', ping_interval_s)):
            if not value > 0:
                raise ValueError(f'{name} must be > 0, got {value!r}')
        if max_text_bytes < 1024 or max_jpeg_bytes < 1024 or max_outbox < 1:
            raise ValueError('max_text_bytes and max_jpeg_bytes must be >= 1024, '
                             'max_outbox >= 1')
        self._token = token
        self._hello = hello
        self.handlers = handlers
        self.backoff = backoff or Backoff()
        self.connect_timeout_s = connect_timeout_s
        self.link_timeout_s = link_timeout_s
        self.max_text_bytes = max_text_bytes
        self.max_jpeg_bytes = max_jpeg_bytes
        self.max_outbox = max_outbox
        self.ping_interval_s = ping_interval_s
        self._ssl = ssl
        if tick_period_s is not None and not tick_period_s > 0:
            raise ValueError(f'tick_period_s must be > 0, got {tick_period_s!r}')
        self.tick_period_s = tick_period_s
        if isinstance(priority, bool) or not isinstance(priority, int) or \
                not 0 <= priority <= 99:
            raise ValueError(f'priority must be an integer 0-99, got {priority!r}')
        self.priority = priority
        self.priority_applied = 0
        self.state = DOWN
        self.refused = None
        """Set to the skill's message when it refused us for good (wrong token, version)."""
        self.last_error = None
        self.last_handler_error = None
        self.counters = collections.Counter()
        self.write_log = collections.deque(maxlen=4096)
        """``monotonic_ns`` after each joint frame was handed to the socket (diagnostics)."""
        self.receive_log = collections.deque(maxlen=4096)
        """``monotonic_ns`` of each message received from the robot (diagnostics)."""
        self._loop = None
        self._thread = None
        self._stop = None
        self._ws = None
        self._outbox = collections.deque()
        self._outbox_event = None
        self._started = threading.Event()

    # ------------------------------------------------------------------ public, any thread
    def start(self):
        """Start the link thread (returns at once; watch :meth:`LinkHandlers.on_link_state`)."""
        if self._thread is not None:
            raise RuntimeError('HexaLink already started')
        self._thread = threading.Thread(target=self._run, name='hexa_link', daemon=True)
        self._thread.start()
        self._started.wait(5.0)

    def send(self, text):
        """Queue one text frame for the robot; dropped (and counted) while not up.

        Parameters
        ----------
        text : str or callable
            The frame, or a function returning it that is called just before the frame is
            written to the socket (a ``time_sync`` ping stamps its ``t0`` there, so time spent
            in the queue does not count as network delay).

        Returns
        -------
        bool
            Whether the frame was queued.
        """
        loop = self._loop
        if loop is None or self.state != UP:
            self.counters['sent_while_down'] += 1
            return False
        try:
            loop.call_soon_threadsafe(self._enqueue, text)
        except RuntimeError:  # the loop closed under us
            self.counters['sent_while_down'] += 1
            return False
        return True

    def stop(self, timeout_s=2.0):
        """Send what is queued (within ``timeout_s``), close the connection, end the thread."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None:
            return
        with contextlib.suppress(RuntimeError):
            loop.call_soon_threadsafe(self._stop.set)
        thread.join(timeout_s)

    def drop(self):
        """Abort the current connection (tests, and a caller that knows the link is bad)."""
        loop = self._loop
        if loop is not None:
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(self._abort)

    # ------------------------------------------------------------------ loop thread
    def _abort(self):
        if self._ws is not None:
            self._ws.transport.abort()

    def _enqueue(self, text):
        if self._ws is None:
            self.counters['sent_while_down'] += 1
            return
        if len(self._outbox) >= self.max_outbox:
            for i, queued in enumerate(self._outbox):
                if isinstance(queued, str) and queued.startswith(_JOINTS_PREFIX):
                    del self._outbox[i]
                    self.counters['frames_dropped_backpressure'] += 1
                    break
        self._outbox.append(text)
        self._outbox_event.set()

    def _set_state(self, state, detail):
        if state != self.state or state == DOWN:
            self.state = state
            self._call('on_link_state', state, detail)

    def _run(self):
        self.priority_applied, reason = set_fifo_priority(self.priority)
        if reason:
            self._call('on_priority_refused', self.priority, reason)
        asyncio.run(self._main())

    async def _main(self):
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        self._outbox_event = asyncio.Event()
        self._started.set()
        try:
            while not self._stop.is_set():
                self._set_state(CONNECTING, f'connecting to {self.url}')
                detail = await self._session()
                self._set_state(DOWN, detail)
                if self.refused is not None or self._stop.is_set():
                    break
                delay = self.backoff.next_delay()
                self.counters['reconnect_waits'] += 1
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._stop.wait(), delay)
        finally:
            self._loop = None

    async def _session(self):
        """One connection, from connect to close; returns why it ended."""
        self.counters['connect_attempts'] += 1
        try:
            async with asyncio.timeout(self.connect_timeout_s):
                ws = await _Connect(
                    self.url, proxy=None, open_timeout=self.connect_timeout_s,
                    ping_interval=self.ping_interval_s, ping_timeout=self.link_timeout_s,
                    close_timeout=0.5, compression=None, ssl=self._ssl,
                    max_size=TRANSPORT_LIMIT_FACTOR * max(self.max_text_bytes,
                                                          self.max_jpeg_bytes),
                    user_agent_header=f'hexfft-bridge websockets/{websockets.__version__}')
                try:
                    await ws.send(proto.encode(self._hello(self._token.reveal())))
                    welcome = await self._await_welcome(ws)
                except BaseException:
                    ws.transport.abort()
                    raise
        except _RetryError as exc:
            self.last_error = exc.message
            return exc.message
        except _RefusedError as exc:
            self.refused = exc.message
            self.last_error = exc.message
            return exc.message
        except (OSError, TimeoutError, InvalidHandshake, ConnectionClosed,
                proto.ProtocolError) as exc:
            self.last_error = f'cannot open the link to {self.url}: {_describe(exc)}'
            return self.last_error
        self.backoff.reset()
        self.counters['sessions'] += 1
        self._ws = ws
        self._outbox.clear()
        self._set_state(UP, f'connected to {self.url} (session {welcome["session"]})')
        self._call('on_welcome', welcome, time.monotonic())
        sender = asyncio.create_task(self._sender(ws))
        reader = asyncio.create_task(self._reader(ws))
        stopper = asyncio.create_task(self._stop.wait())
        ticker = asyncio.create_task(self._ticker())
        try:
            done, _ = await asyncio.wait({sender, reader, stopper},
                                         return_when=asyncio.FIRST_COMPLETED)
            if stopper in done:
                await self._flush(ws)
                detail = 'stopped'
            else:
                task = reader if reader in done else sender
                detail = task.result() if task.exception() is None else _describe(
                    task.exception())
        finally:
            for task in (sender, reader, stopper, ticker):
                task.cancel()
            self._ws = None
            with contextlib.suppress(Exception):
                async with asyncio.timeout(0.5):
                    await ws.close()
            ws.transport.abort()
        self.last_error = None if detail == 'stopped' else detail
        return detail

    async def _await_welcome(self, ws):
        while True:
            raw = await ws.recv()
            if isinstance(raw, bytes):
                continue  # a camera frame before the welcome: ignore
            try:
                msg = proto.decode_robot_message(raw, self.max_text_bytes)
            except proto.ProtocolError as exc:
                self._drop(exc)
                continue
            if msg['type'] == proto.ERROR:
                if msg['code'] == proto.UNAUTHORIZED:
                    raise _RefusedError(f'the robot refused the token (unauthorized: '
                                        f'{msg["message"]}); check that the bridge and the '
                                        f'skill share the same secret')
                if msg['code'] == proto.UNSUPPORTED_VERSION:
                    raise _RefusedError(f'the robot refused protocol version '
                                        f'{proto.PROTOCOL_VERSION} (unsupported_version: '
                                        f'{msg["message"]})')
                if msg['fatal']:
                    # busy (another bridge, or a half-open session the skill frees after its
                    # hold timeout) and expected_hello pass: retried with backoff.
                    self.counters[f'refused_{msg["code"]}'] += 1
                    raise _RetryError(f'the robot turned the connection down ({msg["code"]}: '
                                      f'{msg["message"]}); retrying')
                continue
            if msg['type'] == proto.WELCOME:
                if msg['version'] != proto.PROTOCOL_VERSION:
                    raise _RefusedError(f'the robot speaks protocol version {msg["version"]}, '
                                   f'this bridge {proto.PROTOCOL_VERSION}')
                return msg

    async def _ticker(self):
        """Calls ``on_tick`` every ``tick_period_s`` on this loop (no catching up after a
        stall: one call, then the period again)."""
        if self.tick_period_s is None:
            return
        loop = asyncio.get_running_loop()
        due = loop.time()
        while True:
            due += self.tick_period_s
            delay = due - loop.time()
            if delay < 0:
                due = loop.time()
                delay = 0.0
            await asyncio.sleep(delay)
            self._call('on_tick', time.monotonic())

    async def _flush(self, ws):
        with contextlib.suppress(Exception):
            async with asyncio.timeout(0.5):
                while self._outbox:
                    await ws.send(_text(self._outbox.popleft()))

    async def _sender(self, ws):
        event = self._outbox_event
        while True:
            while self._outbox:
                text = _text(self._outbox.popleft())
                await ws.send(text)
                self.counters['frames_sent'] += 1
                if text.startswith(_JOINTS_PREFIX):
                    self.write_log.append(time.monotonic_ns())
            event.clear()
            await event.wait()

    async def _reader(self, ws):
        robot_seq = None
        while True:
            try:
                async with asyncio.timeout(self.link_timeout_s):
                    raw = await ws.recv()
            except TimeoutError:
                await ws.close(proto.CLOSE_ROBOT_SILENT, 'robot silent')
                return f'the robot sent nothing for {self.link_timeout_s:.2f} s'
            except ConnectionClosed as exc:
                return f'the connection closed: {_describe(exc)}'
            received_ns = time.monotonic_ns()
            self.receive_log.append(received_ns)
            if isinstance(raw, bytes):
                try:
                    frame = proto.decode_camera_frame(raw, self.max_jpeg_bytes)
                except proto.ProtocolError as exc:
                    self._drop(exc, 'camera ')
                    continue
                self.counters['camera_frames'] += 1
                self._call('on_camera_frame', frame, received_ns)
                continue
            try:
                msg = proto.decode_robot_message(raw, self.max_text_bytes)
            except proto.ProtocolError as exc:
                self._drop(exc)
                if exc.message_type == proto.HELD:
                    self._call('on_malformed_held', exc.detail, received_ns * 1e-9)
                continue
            if msg['type'] == proto.WELCOME:
                self._drop(proto.ProtocolError(proto.SCHEMA, 'a second welcome'))
                continue
            if msg['type'] in (proto.JOINT_STATE, proto.HEARTBEAT):
                # One counter of the skill for both, rising in a session: an older one is
                # out of date (a joint_state from the past must not become the posture).
                if robot_seq is not None and msg['seq'] <= robot_seq:
                    self._drop(proto.ProtocolError(
                        proto.STALE, f'{msg["type"]} seq {msg["seq"]} after {robot_seq}'))
                    continue
                robot_seq = msg['seq']
            self.counters['robot_messages'] += 1
            self._call('on_robot_message', msg, received_ns * 1e-9)

    def _drop(self, exc, prefix=''):
        self.counters[f'dropped_{exc.code}'] += 1
        self.counters['dropped'] += 1
        self._call('on_dropped', exc.code, prefix + exc.detail)

    def _call(self, name, *args):
        """Run a handler; a failing handler is counted, never allowed to end the link."""
        try:
            getattr(self.handlers, name)(*args)
        except Exception as exc:  # noqa: BLE001 - the link must outlive a handler bug
            self.counters['handler_errors'] += 1
            self.last_handler_error = f'{name}: {type(exc).__name__}: {exc}'


class _RefusedError(Exception):
    def __init__(self, message):
        super().__init__(message)
        self.message = message


class _RetryError(_RefusedError):
    """The skill turned this attempt down for a reason that may pass (``busy``)."""


def _text(item):
    """A queued frame: the text itself, or built now by its callable."""
    return item() if callable(item) else item


def _describe(exc):
    if isinstance(exc, ConnectionClosed):
        rcvd, sent = exc.rcvd, exc.sent
        if rcvd is not None:
            return f'closed by the robot ({rcvd.code} {rcvd.reason})'.strip()
        if sent is not None:  # we closed it: 1007 invalid UTF-8, 1009 too large ...
            return f'closed by the bridge ({sent.code} {sent.reason})'.strip()
        return 'connection lost'
    text = str(exc)
    return f'{type(exc).__name__}: {text}' if text else type(exc).__name__
