"""A fake HEXA skill: the robot side of the hexfft-hexa protocol, on loopback (no rclpy).

It implements ``docs/hexa-protocol.md`` as the Go skill on the robot must: the ``hello`` /
``welcome`` handshake with the shared token, one controlling client at a time, every frame
validated (schema, sequence, HEXA ranges, rate) and answered with an ``error`` when it breaks the
protocol, moves interpolated over each frame's ``duration_ms`` (what ``hexabody.MoveLegs`` does),
``hold`` on request, on its own watchdog (bridge silent for ``hold_timeout_ms``) and on link
loss, joint feedback at the requested rate, JPEG camera frames stamped with their capture time
and the clock-sync replies of protocol revision 1.1, all on the skill's own monotonic clock
(:meth:`FakeHexaPeer.robot_clock`, the peer's ``time.monotonic()`` plus
:attr:`PeerConfig.clock_offset_s`, so a test can give the robot a clock of its own).

The peer drives whatever robot it is given through
:class:`~hexfft_bringup.hexa.peer_plant.PeerPlant` (a model, a robot and a camera); it never
builds one itself, and advances it and renders its camera in threads apart from its receive
loop (:class:`~hexfft_bringup.hexa.peer_plant.PlantThreads`), so a frame is stamped when it
arrives. :mod:`hexfft_bringup.tools.fake_hexa_peer` gives it the
fake robot on the hole world, so the joints it is sent drive the same kinematics, contact and
footfall judging as the fake robot node, and the camera frames are rendered from the simulated
body pose by the perception package's renderer.

Faults for tests and demos: :meth:`FakeHexaPeer.drop_link`, ``delay_s``, ``refuse_token``,
:meth:`FakeHexaPeer.send_corrupt`, :meth:`FakeHexaPeer.send_oversized`,
:meth:`FakeHexaPeer.send_out_of_schema`, :meth:`FakeHexaPeer.send_raw`.

Run: ``python -m hexfft_bringup.tools.fake_hexa_peer --port 7590`` (token from
``HEXFFT_HEXA_TOKEN`` or ``--token-file``; binds 127.0.0.1 unless ``--host`` says otherwise).
"""

import asyncio
import collections
import contextlib
import dataclasses
import hmac
import json
import math
import threading
import time
import uuid

import numpy as np
import websockets
from websockets.asyncio.server import serve
from websockets.exceptions import ConnectionClosed

import hexfft_bringup.hexa.protocol as proto
from hexfft_bringup.hexa.bridge import JointMapper, Secret
from hexfft_bringup.hexa.peer_plant import PlantThreads, encode_jpeg
from hexfft_cpg.ticker import set_fifo_priority

RECEIVE_LOG_FRAMES = 1 << 17
"""Joint frames whose arrival the peer keeps (:attr:`FakeHexaPeer.receive_log`)."""


@dataclasses.dataclass(frozen=True)
class PeerConfig:
    """Robot-side settings of :class:`FakeHexaPeer`.

    Attributes
    ----------
    host : str
        Address to bind (loopback by default; anything else is the caller's explicit choice).
    port : int
        TCP port; 0 picks a free one (see :attr:`FakeHexaPeer.port`).
    path : str
        WebSocket path served.
    hold_timeout_ms : int
        The skill's maximum hold timeout: it holds when the bridge has sent nothing for
        ``min(hello's hold_timeout_ms, this)`` (a hello without the field gets
        :data:`hexfft_bringup.hexa.protocol.DEFAULT_HOLD_TIMEOUT_MS`).
    max_rate_hz : float
        Largest joint frame rate accepted (token bucket with ``rate_burst`` frames).
    rate_burst : int
        Frames that may arrive at once: a quarter second at 200 Hz, as long as the hold
        timeout, so the backlog of a link (or a process) that stalled for less than that is not
        refused when it catches up (10 frames were refused on a loaded 2-core machine).
    physics_rate_hz : float
        How often the simulation is advanced.
    max_text_bytes : int
    camera_enabled : bool
    camera_quality : int
        JPEG quality (1..100) unless the hello asks for another.
    max_camera_rate_hz, max_feedback_rate_hz : float
        Caps on what the hello may request.
    clock_offset_s : float
        The skill's clock minus this machine's ``time.monotonic()`` (s): every robot time on
        the wire (camera ``t``, ``joint_state.t``, ``time_sync_reply.t1``/``t2``) is on it.
    time_sync : bool
        Offer the ``time_sync`` feature (revision 1.1). False: a revision 1.0 skill, which
        lists no features and answers a ``time_sync`` message as an unknown type (``schema``).
    priority : int
        SCHED_FIFO priority (1-99; 0: normal scheduling; 5: below cpg_node's tick thread) of
        the receive loop, the physics and the camera thread, where allowed
        (:func:`hexfft_cpg.ticker.set_fifo_priority`; refused: normal scheduling, counted in
        ``priority_refused``). The skill has the robot's computer to itself; a fake peer
        sharing a loaded machine with the graph is otherwise scheduled so late that its own
        stamps show gaps the bridge never left, and its camera falls silent.
    """

    host: str = '127.0.0.1'
    port: int = 0
    path: str = proto.DEFAULT_PATH
    hold_timeout_ms: int = proto.MAX_HOLD_TIMEOUT_MS
    max_rate_hz: float = 200.0
    rate_burst: int = 50
    physics_rate_hz: float = 100.0
    max_text_bytes: int = proto.DEFAULT_MAX_TEXT_BYTES
    camera_enabled: bool = True
    camera_quality: int = 85
    max_camera_rate_hz: float = 30.0
    max_feedback_rate_hz: float = 100.0
    clock_offset_s: float = 0.0
    time_sync: bool = True
    priority: int = 5

    def __post_init__(self):
        if not math.isfinite(float(self.clock_offset_s)):
            raise ValueError(f'clock_offset_s must be finite, got {self.clock_offset_s!r}')
        if not 0 <= int(self.port) < 65536:
            raise ValueError(f'port must be 0..65535, got {self.port}')
        if not 20 <= int(self.hold_timeout_ms) <= proto.MAX_DURATION_MS:
            raise ValueError('hold_timeout_ms must be 20..9999')
        for name in ('max_rate_hz', 'physics_rate_hz', 'max_camera_rate_hz',
                     'max_feedback_rate_hz'):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
        if not 0 <= int(self.priority) <= 99:
            raise ValueError(f'priority must be 0..99, got {self.priority!r}')
        if int(self.rate_burst) < 1 or not 1 <= int(self.camera_quality) <= 100:
            raise ValueError('rate_burst must be >= 1 and camera_quality 1..100')


class _RateLimiter:
    """Token bucket: ``rate`` frames per second with bursts of ``burst``."""

    def __init__(self, rate, burst):
        self.rate, self.burst = float(rate), float(burst)
        self.tokens, self.t = self.burst, None

    def allow(self, now):
        if self.t is not None:
            self.tokens = min(self.burst, self.tokens + (now - self.t) * self.rate)
        self.t = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


class _Session:
    def __init__(self, ws, hello):
        self.ws = ws
        self.hello = hello
        self.id = uuid.uuid4().hex[:12]
        self.last_seq = -1
        self.last_heard = time.monotonic()
        self.out_seq = 0
        self.camera_seq = 0
        self.last_sent = time.monotonic()
        self.watchdog_fired = False


class FakeHexaPeer:
    """The robot side of the protocol, serving on loopback.

    Parameters
    ----------
    token : Secret
        The shared secret clients must present.
    simulation : hexfft_bringup.hexa.peer_plant.PeerPlant
        Model, robot and camera the peer drives
        (:func:`hexfft_bringup.tools.fake_hexa_peer.simulated_peer` builds the fake robot's).
    config : PeerConfig, optional

    Attributes
    ----------
    simulation : hexfft_bringup.hexa.peer_plant.PeerPlant
    mapper : hexfft_bringup.hexa.bridge.JointMapper
        Conversions with the model's offsets and signs (the skill's view is degrees only).
    counters : collections.Counter
        ``joint_frames``, ``holds`` ..., and one ``violation_<code>`` per rejected frame.
    receive_log : collections.deque
        ``(seq, monotonic_ns)`` of the latest :data:`RECEIVE_LOG_FRAMES` joint frames.
    capture_log : collections.deque
        ``(camera_seq, t)`` of the latest camera frames sent: ``t`` is the capture time on the
        robot's clock, as in the frame's header.
    delay_s : float
        Fault: delay applied to every message in both directions.
    refuse_token : bool
        Fault: refuse every token.
    """

    def __init__(self, token, simulation, config=None):
        if not isinstance(token, Secret):
            raise ValueError('token must be a hexa_bridge.Secret')
        self._token = token
        self.config = config or PeerConfig()
        self.simulation = simulation
        model = simulation.model
        self.mapper = JointMapper(model, margin_deg=0.0)
        self.counters = collections.Counter()
        # Long enough for a whole walk (22 minutes at 100 Hz): the rate at the robot is a
        # figure over the walk, not over its last 41 s.
        self.receive_log = collections.deque(maxlen=RECEIVE_LOG_FRAMES)
        self.capture_log = collections.deque(maxlen=4096)
        self.frame_gaps = collections.deque(maxlen=256)
        self.message_log = collections.deque(maxlen=8192)
        """``(type, seq, monotonic_ns)`` of every message from the bridge (the welcome too)."""
        self.trace = collections.deque(maxlen=8192)
        """``(monotonic s, message)`` of the welcome and every valid bridge message."""
        self.delay_s = 0.0
        self.refuse_token = False
        self.held = True
        self.hold_reason = 'startup'
        self.last_error = None
        self._lock = threading.Lock()
        self._session = None
        self._limiter = None
        q = simulation.robot.joint_positions
        self._move_from = q.copy()
        self._move_to = q.copy()
        self._move_t0 = 0.0
        self._move_t1 = 0.0
        self._loop = None
        self._thread = None
        self._server = None
        self._stop = None
        self._ready = threading.Event()
        self.port = None

    # ------------------------------------------------------------------ for PlantThreads
    @property
    def lock(self):
        """Guards the robot and the move being driven (held one physics step at a time)."""
        return self._lock

    @property
    def session(self):
        """The controlling client's session, or None."""
        return self._session

    def command_at(self, now):
        """The interpolated command at ``now`` (call with :attr:`lock` held)."""
        return self._command_at(now)

    def hold_locked(self, reason):
        """Hold the robot and tell the bridge (call with :attr:`lock` held)."""
        self._hold_locked(reason)

    def apply_priority(self):
        """Put the calling thread at :attr:`PeerConfig.priority` (SCHED_FIFO), if allowed."""
        _applied, refused = set_fifo_priority(int(self.config.priority))
        if refused:
            self.counters['priority_refused'] += 1

    def send_camera_frame(self, session, t, jpeg):
        """Queue a camera frame (captured at robot time ``t``) from any thread."""
        loop = self._loop
        if loop is None:
            return
        session.camera_seq += 1
        self.counters['camera_frames'] += 1
        self.capture_log.append((session.camera_seq, t))
        frame = proto.encode_camera_frame(session.camera_seq % 2 ** 32, t, jpeg)
        try:
            loop.call_soon_threadsafe(self._send_soon, session, frame)
        except RuntimeError:  # the loop closed under us
            pass

    # ------------------------------------------------------------------ life cycle
    def robot_clock(self):
        """The skill's monotonic clock (s): every robot time it sends is read from here."""
        return time.monotonic() + self.config.clock_offset_s

    @property
    def url(self):
        """``ws://host:port/path`` of the running server."""
        return f'ws://{self.config.host}:{self.port}{self.config.path}'

    def start(self, timeout_s=5.0):
        """Serve in a background thread; returns once the port is bound."""
        self._thread = threading.Thread(target=lambda: asyncio.run(self.serve()),
                                        name='fake_hexa_peer', daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError('fake HEXA peer did not start')
        if self.last_error:
            raise RuntimeError(self.last_error)
        return self

    def stop(self, timeout_s=3.0):
        """Close every connection and the server, end the thread."""
        loop = self._loop
        if loop is not None:
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout_s)

    async def serve(self):
        """Run the server until :meth:`stop` (or cancellation)."""
        self.apply_priority()
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        try:
            server = await serve(
                self._handle, self.config.host, self.config.port,
                max_size=16 * proto.DEFAULT_MAX_JPEG_BYTES, compression=None,
                ping_interval=1.0, ping_timeout=2.0, close_timeout=0.5,
                server_header=f'hexfft-fake-hexa websockets/{websockets.__version__}')
        except OSError as exc:
            self.last_error = f'cannot listen on {self.config.host}:{self.config.port}: {exc}'
            self._ready.set()
            return
        self._server = server
        self.port = server.sockets[0].getsockname()[1]
        self._ready.set()
        plant = PlantThreads(self).start()
        tasks = [asyncio.create_task(self._feedback()), asyncio.create_task(self._keepalive())]
        try:
            await self._stop.wait()
        finally:
            plant.stop()
            for task in tasks:
                task.cancel()
            server.close()
            with contextlib.suppress(Exception):
                async with asyncio.timeout(1.0):
                    await server.wait_closed()
            self._loop = None

    # ------------------------------------------------------------------ faults and probes
    def _call(self, function, *args):
        loop = self._loop
        if loop is None:
            raise RuntimeError('the fake HEXA peer is not running')
        future = asyncio.run_coroutine_threadsafe(function(*args), loop)
        return future.result(5.0)

    def drop_link(self):
        """Fault: abort the client's TCP connection (no close handshake), as a lost Wi-Fi."""
        async def abort():
            if self._session is not None:
                self._session.ws.transport.abort()
                self.counters['links_dropped'] += 1
        self._call(abort)

    def send_raw(self, data):
        """Send a text (str) or binary (bytes) message as is to the connected client."""
        async def send():
            if self._session is None:
                raise RuntimeError('no client connected')
            await self._session.ws.send(data)
        self._call(send)

    def send_corrupt(self):
        """Fault: a text frame that is not JSON and a camera frame whose JPEG is truncated."""
        self.send_raw('{"type": "joint_state", "seq": 1, "deg": [[90, 90')
        jpeg = encode_jpeg(np.zeros((48, 64, 3), np.uint8), self.config.camera_quality)
        frame = proto.encode_camera_frame(1, 0.0, jpeg)
        self.send_raw(frame[:len(frame) // 2])
        self.send_raw(b'NOPE' + frame[4:])

    def send_oversized(self, text_bytes=proto.DEFAULT_MAX_TEXT_BYTES + 1,
                       jpeg_bytes=proto.DEFAULT_MAX_JPEG_BYTES + 1):
        """Fault: a text and a camera message just over the default size limits."""
        pad = max(0, text_bytes - 40)
        self.send_raw('{"type":"held","reason":"stop","pad":"' + 'x' * pad + '"}')
        body = proto.JPEG_SOI + b'\0' * max(0, jpeg_bytes - 4) + proto.JPEG_EOI
        self.send_raw(proto.CAMERA_HEADER.pack(proto.CAMERA_MAGIC, 1, 0.0) + body)

    def send_out_of_schema(self):
        """Fault: well-formed JSON that breaks the schema in several ways."""
        for msg in ({'type': 'joint_state', 'seq': 1, 't': 0.0, 'source': 'measured',
                     'deg': [[90.0, 90.0]] * 6},
                    {'type': 'joint_state', 'seq': -1, 't': 0.0, 'source': 'measured',
                     'deg': [[90.0, 90.0, 45.0]] * 6},
                    {'type': 'teleport', 'x': 1.0},
                    [1, 2, 3],
                    {'type': 'held', 'reason': '', 'deg': [[90.0, 90.0, 45.0]] * 6}):
            self.send_raw(json.dumps(msg))

    def snapshot(self):
        """Counters and robot state (thread-safe copy, plain types)."""
        with self._lock:
            robot = self.simulation.robot
            return {
                'connected': self._session is not None,
                'held': self.held, 'hold_reason': self.hold_reason,
                'time_s': robot.time_s,
                'command_deg': self.mapper.to_hexa(self._move_to).tolist(),
                'joint_deg': self.mapper.to_hexa(robot.joint_positions).tolist(),
                'counters': dict(self.counters),
                'frame_gaps': list(self.frame_gaps),
                'joint_frame_timing': self._frame_timing(),
                'summary': robot.summary(),
            }

    def _frame_timing(self):
        """Rate (Hz) and inter-arrival p50/p99/max (ms) of the latest joint frames, over the
        stretches without a hold (a gap over 1 s splits them)."""
        times = np.array([ns for _, ns in list(self.receive_log)], dtype=np.float64) * 1e-9
        if len(times) < 3:
            return None
        gaps = np.diff(times)
        moving = gaps[gaps < 1.0]
        if len(moving) < 2:
            return None
        return {'frames': int(len(times)), 'rate_hz': float(len(moving) / moving.sum()),
                'p50_ms': float(np.percentile(moving, 50) * 1e3),
                'p99_ms': float(np.percentile(moving, 99) * 1e3),
                'max_ms': float(moving.max() * 1e3)}

    def footfalls(self):
        """Every footfall so far (list of rows, see ``FakeRobot.footfalls``; thread-safe)."""
        with self._lock:
            return np.asarray(self.simulation.robot.footfalls).tolist()

    def body_path(self):
        """The body path so far (list of rows, see ``FakeRobot.body_path``; thread-safe)."""
        with self._lock:
            return np.asarray(self.simulation.robot.body_path).tolist()

    @property
    def violations(self):
        """Number of frames from the bridge that broke the protocol."""
        return sum(v for k, v in self.counters.items() if k.startswith('violation_'))

    # ------------------------------------------------------------------ protocol
    async def _send(self, session, msg):
        if self.delay_s > 0:
            await asyncio.sleep(self.delay_s)
        if isinstance(msg, dict) and msg['type'] == proto.TIME_SYNC_REPLY:
            msg['t2'] = self.robot_clock()  # as late as possible: right before the write
        text = msg if isinstance(msg, (str, bytes)) else proto.encode(msg)
        session.last_sent = time.monotonic()
        with contextlib.suppress(ConnectionClosed):
            await session.ws.send(text)

    def _send_soon(self, session, msg):
        task = asyncio.ensure_future(self._send(session, msg))
        task.add_done_callback(lambda t: t.exception() if not t.cancelled() else None)

    async def _refuse(self, ws, code, message):
        with contextlib.suppress(ConnectionClosed):
            await ws.send(proto.encode(proto.error(code, message)))
            await ws.close(proto.CLOSE_CODES.get(code, 1008), code)

    async def _handle(self, ws):
        if ws.request.path != self.config.path:
            await self._refuse(ws, proto.EXPECTED_HELLO, f'no skill at {ws.request.path}; '
                                                         f'use {self.config.path}')
            return
        try:
            async with asyncio.timeout(proto.HELLO_TIMEOUT_S):
                raw = await ws.recv()
        except TimeoutError:
            self.counters[f'violation_{proto.EXPECTED_HELLO}'] += 1
            await self._refuse(ws, proto.EXPECTED_HELLO,
                               f'no hello within {proto.HELLO_TIMEOUT_S:g} s')
            return
        except ConnectionClosed:
            return
        try:
            hello = proto.decode_bridge_message(raw, self.config.max_text_bytes)
            if hello['type'] != proto.HELLO:
                raise proto.ProtocolError(proto.EXPECTED_HELLO, 'the first message must be '
                                                                'hello')
        except proto.ProtocolError as exc:
            self.counters[f'violation_{exc.code}'] += 1
            code = exc.code if exc.code in proto.FATAL_CODES else proto.EXPECTED_HELLO
            await self._refuse(ws, code, exc.detail)
            return
        if hello['version'] != proto.PROTOCOL_VERSION:
            self.counters['refused_version'] += 1
            await self._refuse(ws, proto.UNSUPPORTED_VERSION,
                               f'this skill speaks version {proto.PROTOCOL_VERSION}')
            return
        if self.refuse_token or not hmac.compare_digest(
                hello['token'].encode('utf-8'), self._token.reveal().encode('utf-8')):
            self.counters['refused_token'] += 1
            await self._refuse(ws, proto.UNAUTHORIZED, 'wrong token')
            return
        previous = self._session
        if previous is not None:
            if time.monotonic() - previous.last_heard <= previous.hold_timeout_s:
                self.counters['refused_busy'] += 1
                await self._refuse(ws, proto.BUSY, 'another bridge controls this robot')
                return
            # Silent beyond its hold timeout: a half-open connection (its watchdog has held the
            # robot already). The new bridge takes over.
            self.counters['sessions_replaced'] += 1
            with self._lock:
                self._session = None
                self._hold_locked('link_lost')
            previous.ws.transport.abort()
        session = _Session(ws, hello)
        session.hold_timeout_s = min(hello['hold_timeout_ms'], self.config.hold_timeout_ms) / 1e3
        session.camera_rate_hz = min(hello['camera']['rate_hz'], self.config.max_camera_rate_hz)
        session.quality = int(hello['camera']['quality'])
        session.feedback_rate_hz = min(hello['feedback_rate_hz'],
                                       self.config.max_feedback_rate_hz)
        self._limiter = _RateLimiter(self.config.max_rate_hz, self.config.rate_burst)
        with self._lock:
            self._session = session
            self.counters['sessions'] += 1
            deg = self.mapper.to_hexa(self.simulation.robot.joint_positions)
        cam = self.simulation.camera.intrinsics
        welcome = proto.welcome(
            session.id, deg, int(session.hold_timeout_s * 1e3), self.config.max_rate_hz,
            cam.width, cam.height, session.camera_rate_hz if self.config.camera_enabled else 0,
            self.mapper.hardware_lower_deg, self.mapper.hardware_upper_deg,
            features=(proto.FEATURE_TIME_SYNC,) if self.config.time_sync else ())
        await self._send(session, welcome)
        self.message_log.append((proto.WELCOME, None, time.monotonic_ns()))
        self.trace.append((time.monotonic(), welcome))
        try:
            async for raw in ws:
                received_ns = time.monotonic_ns()
                silence_ms = (received_ns * 1e-9 - session.last_heard) * 1e3
                self.counters['bridge_max_silence_ms'] = max(
                    self.counters['bridge_max_silence_ms'], int(silence_ms))
                if silence_ms > 100.0:
                    self.counters['bridge_silences_over_100ms'] += 1
                session.last_heard = received_ns * 1e-9
                session.watchdog_fired = False
                if self.delay_s > 0:
                    self._loop.call_later(self.delay_s, self._on_message, session, raw,
                                          received_ns)
                else:
                    self._on_message(session, raw, received_ns)
        except ConnectionClosed:
            pass
        finally:
            with self._lock:
                if self._session is session:
                    self._session = None
                    self._hold_locked('link_lost')

    def _violation(self, session, code, message, seq=None):
        self.counters[f'violation_{code}'] += 1
        self.last_error = f'{code}: {message}'
        with self._lock:
            self._hold_locked('error')
        self._send_soon(session, proto.error(code, message, seq=seq, fatal=False))

    def _on_message(self, session, raw, received_ns):
        if self._session is not session:
            return
        if isinstance(raw, bytes):
            self._violation(session, proto.SCHEMA, 'the bridge sends no binary messages')
            return
        try:
            msg = proto.decode_bridge_message(raw, self.config.max_text_bytes)
        except proto.ProtocolError as exc:
            self._violation(session, exc.code, exc.detail)
            return
        kind = msg['type']
        self.trace.append((received_ns * 1e-9, msg))
        t1 = self.robot_clock()
        if kind == proto.HELLO:
            self._violation(session, proto.SCHEMA, 'hello after the handshake')
            return
        if kind == proto.TIME_SYNC and not self.config.time_sync:
            self._violation(session, proto.SCHEMA, "unknown message type 'time_sync'")
            return
        seq = msg['seq']
        self.message_log.append((kind, seq, received_ns))
        if seq <= session.last_seq:
            self._violation(session, proto.STALE, f'seq {seq} after {session.last_seq}', seq)
            return
        session.last_seq = seq
        if kind == proto.HEARTBEAT:
            self.counters['heartbeats'] += 1
            return
        if kind == proto.TIME_SYNC:
            # Answered at once from the read loop; t2 is taken right before the write.
            self.counters['time_syncs'] += 1
            self._send_soon(session, proto.time_sync_reply(seq, msg['t0'], t1, t1))
            return
        if kind == proto.HOLD:
            self.counters['holds'] += 1
            with self._lock:
                self._hold_locked(msg['reason'])
            return
        # joints
        try:
            proto.check_ranges(msg['deg'], self.mapper.hardware_lower_deg,
                               self.mapper.hardware_upper_deg, 'joints.deg')
        except proto.ProtocolError as exc:
            self._violation(session, exc.code, exc.detail, seq)
            return
        if not self._limiter.allow(received_ns * 1e-9):
            self.counters[f'violation_{proto.RATE_EXCEEDED}'] += 1
            self._send_soon(session, proto.error(
                proto.RATE_EXCEEDED, f'more than {self.config.max_rate_hz:g} joint frames/s',
                seq=seq))
            return
        if self.receive_log and self.counters['joint_frames']:
            gap_ms = (received_ns - self.receive_log[-1][1]) * 1e-6
            if gap_ms > 50.0:
                self.counters['joint_frame_gaps_over_50ms'] += 1
                self.frame_gaps.append((round(self.simulation.robot.time_s, 3),
                                        round(gap_ms, 1)))
            self.counters['joint_frame_max_gap_ms'] = max(
                self.counters['joint_frame_max_gap_ms'], int(gap_ms))
        self.receive_log.append((seq, received_ns))
        self.counters['joint_frames'] += 1
        target = self.mapper.from_hexa(np.asarray(msg['deg']))
        now = received_ns * 1e-9
        with self._lock:
            self._move_from = self._command_at(now)
            self._move_to = target
            self._move_t0 = now
            self._move_t1 = now + msg['duration_ms'] * 1e-3
            self.held = False
            self.hold_reason = None

    def _command_at(self, now):
        """The interpolated command at ``now`` (what MoveLegs would be driving)."""
        span = self._move_t1 - self._move_t0
        if span <= 0 or now >= self._move_t1:
            return self._move_to.copy()
        s = max(0.0, (now - self._move_t0) / span)
        return self._move_from + s * (self._move_to - self._move_from)

    def _hold_locked(self, reason):
        """Freeze every joint where it is (hexabody.StopLegs) and tell the bridge, every time
        (a second hold while holding gets a second ``held``)."""
        q = self.simulation.robot.joint_positions
        self._move_from = q.copy()
        self._move_to = q.copy()
        self._move_t0 = self._move_t1 = 0.0
        self.held = True
        self.hold_reason = reason
        self.counters[f'held_{reason}'] += 1
        session = self._session
        if session is not None and self._loop is not None:
            last = session.last_seq if session.last_seq >= 0 else None
            msg = proto.held(reason, self.mapper.to_hexa(q), seq=last)
            self._loop.call_soon_threadsafe(self._send_soon, session, msg)

    # ------------------------------------------------------------------ periodic tasks
    async def _feedback(self):
        while True:
            session = self._session
            rate = session.feedback_rate_hz if session is not None else 0.0
            if rate <= 0:
                await asyncio.sleep(0.05)
                continue
            await asyncio.sleep(1.0 / rate)
            if self._session is not session:
                continue
            with self._lock:
                robot = self.simulation.robot
                deg = self.mapper.to_hexa(robot.measured_joint_positions())
                t = self.robot_clock()
            session.out_seq += 1
            self._send_soon(session, proto.joint_state(session.out_seq, t, deg))

    async def _keepalive(self):
        """A heartbeat whenever nothing else went out for ROBOT_HEARTBEAT_S."""
        period = proto.ROBOT_HEARTBEAT_S
        while True:
            await asyncio.sleep(period / 4)
            session = self._session
            if session is not None and time.monotonic() - session.last_sent >= period:
                session.out_seq += 1
                self._send_soon(session, proto.heartbeat(session.out_seq))
                session.last_sent = time.monotonic()
