"""The robot behind the fake HEXA skill: what it drives and the threads that drive it (no rclpy).

:class:`PeerPlant` is what :class:`hexfft_bringup.hexa.fake_peer.FakeHexaPeer` needs of a robot
(a model, a robot, a camera). :class:`PlantThreads` advances that robot and renders its camera
in two threads of their own, apart from the peer's asyncio loop, which then only receives,
checks and answers frames. In the loop, a physics step that catches up a late wake-up (ten
steps of a few milliseconds each) and the completion of every render queued behind the frames
the bridge sent, so the peer stamped them late, in clumps, with gaps the bridge never left
(measured 0.4-0.7 s beside a loaded graph). The threads share the interpreter with the loop,
but hold the peer's lock one physics step at a time, so a frame waits for a step at most.
"""

import math
import threading
import time
import typing

import cv2
import numpy as np


class PeerRobot(typing.Protocol):
    """The robot the peer drives (what :class:`hexfft_bringup.sim.fake_robot.FakeRobot` offers).

    Attributes
    ----------
    joint_positions : numpy.ndarray
        (6, 3) rad, where the joints are.
    time_s : float
        The robot's simulated time (s).
    body_transform : numpy.ndarray
        (4, 4) pose of the body in the world, what the camera sees from.
    footfalls, body_path : array-like
        Rows judged so far (returned to the caller as lists).
    """

    joint_positions: typing.Any
    time_s: float
    body_transform: typing.Any
    footfalls: typing.Any
    body_path: typing.Any

    def set_command(self, q):
        """Drive the joints towards ``q`` (6, 3) rad."""

    def advance(self, dt_s):
        """Advance the robot by ``dt_s`` seconds."""

    def measured_joint_positions(self):
        """Joint angles (6, 3) rad as the servos report them."""

    def summary(self):
        """Plain-type summary of the run so far (for logs)."""


class PeerCamera(typing.Protocol):
    """The robot's camera: its intrinsics and a picture from a body pose."""

    intrinsics: typing.Any

    def render(self, body_transform):
        """BGR image (height, width, 3) uint8 seen from the (4, 4) body pose."""


class PeerPlant(typing.Protocol):
    """What :class:`~hexfft_bringup.hexa.fake_peer.FakeHexaPeer` needs of the robot side (a
    :class:`hexfft_bringup.sim.simulation.Simulation` is one).

    Attributes
    ----------
    model : hexfft_cpg.kinematics.HexaModel
        Gives the joint offsets and signs of the wire's degrees.
    robot : PeerRobot
    camera : PeerCamera
    """

    model: typing.Any
    robot: PeerRobot
    camera: PeerCamera


def encode_jpeg(image, quality):
    """JPEG bytes of a BGR ``image`` (height, width, 3) uint8 at ``quality`` (1..100)."""
    ok, jpeg = cv2.imencode('.jpg', image, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError('JPEG encoding failed')
    return jpeg.tobytes()


MAX_PHYSICS_SPAN_S = 0.1
"""Longest stretch one late physics wake-up simulates (s); beyond it the robot's time lags."""


MIN_CAMERA_PAUSE_S = 0.02
"""Shortest pause of the camera thread between two renders (s)."""


class PlantThreads:
    """The physics and camera threads of a :class:`FakeHexaPeer`.

    Parameters
    ----------
    peer : hexfft_bringup.hexa.fake_peer.FakeHexaPeer
        Gives the robot (``simulation``), its lock, the session, the move being driven
        (``command_at``), the watchdog's hold (``hold_locked``), the counters and the sending
        of camera frames (``send_threadsafe``).
    """

    def __init__(self, peer):
        self._peer = peer
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._physics, name='fake_hexa_physics',
                                          daemon=True),
                         threading.Thread(target=self._camera, name='fake_hexa_camera',
                                          daemon=True)]

    def start(self):
        """Start both threads; returns self."""
        for thread in self._threads:
            thread.start()
        return self

    def stop(self, timeout_s=2.0):
        """Stop and join both threads."""
        self._stop.set()
        for thread in self._threads:
            if thread.ident is not None:
                thread.join(timeout_s)

    def _physics(self):
        peer = self._peer
        peer.apply_priority()
        period = 1.0 / peer.config.physics_rate_hz
        last = time.monotonic()
        due = last + period
        # At least half a period of sleep between steps: behind time (a starved process), at a
        # real-time priority, the thread must not keep a core to itself.
        while not self._stop.wait(max(0.5 * period, due - time.monotonic())):
            now = time.monotonic()
            due = max(due + period, now)  # the grid, no burst of steps after a late wake-up
            with peer.lock:
                session = peer.session
                # The watchdog runs whether the robot moves or stands: a bridge silent for the
                # hold timeout is told so (once per silence) either way.
                if session is not None and not session.watchdog_fired and \
                        now - session.last_heard > session.hold_timeout_s:
                    session.watchdog_fired = True
                    peer.hold_locked('watchdog')
            robot = peer.simulation.robot
            # A late wake-up is simulated in physics periods, each with the command of its own
            # time: MoveLegs ramps on the robot whatever this process's scheduling, and one
            # long step would jump the servos instead. The lock is taken per step, so a frame
            # from the bridge waits for one step at most.
            span = min(now - last, MAX_PHYSICS_SPAN_S)
            pieces = max(1, math.ceil(span / period - 0.5))
            for k in range(1, pieces + 1):
                with peer.lock:
                    robot.set_command(peer.command_at(now - span + span * k / pieces))
                    robot.advance(span / pieces)
            gap_ms = int((now - last) * 1e3)
            with peer.lock:
                if gap_ms > 5 * period * 1e3:
                    peer.counters['physics_gaps_over_5_periods'] += 1
                peer.counters['physics_max_gap_ms'] = max(peer.counters['physics_max_gap_ms'],
                                                          gap_ms)
            last = now

    def _camera(self):
        peer = self._peer
        peer.apply_priority()
        while not self._stop.is_set():
            session = peer.session
            rate = session.camera_rate_hz if session is not None else 0.0
            if rate <= 0 or not peer.config.camera_enabled:
                self._stop.wait(0.05)
                continue
            start = time.monotonic()
            with peer.lock:
                pose = np.array(peer.simulation.robot.body_transform, dtype=np.float64)
                t = peer.robot_clock()  # the capture: the pose the picture shows
            jpeg = encode_jpeg(peer.simulation.camera.render(pose), session.quality)
            if peer.session is session:
                peer.send_camera_frame(session, t, jpeg)
            # A pause even when the render took longer than the frame period (see _physics).
            self._stop.wait(max(MIN_CAMERA_PAUSE_S, 1.0 / rate - (time.monotonic() - start)))
