"""rosbag2 recordings in MCAP storage, written with the ``rosbags`` library (no rclpy here).

:class:`BagWriter` takes serialized (CDR) messages as rclpy hands them to a ``raw=True``
subscription and writes a rosbag2 directory: ``DIR/DIR.mcap`` (ROS 2 profile, chunked, zstd,
indexed, every schema with its full ``ros2msg`` definition and RIHS01 hash, the offered QoS
per channel) and ``DIR/metadata.yaml`` (rosbag2 format version 9, what Jazzy's ``ros2 bag``
writes). ``ros2 bag info``/``ros2 bag play`` and Foxglove open the directory as it is.

A crash must lose at most the last second: :meth:`BagWriter.flush` closes the pending MCAP
chunk and hands it to the operating system; the recorder node calls it every second. A file
cut short that way has complete chunks but no summary, footer or ``metadata.yaml``;
:func:`recover` reads it with the ``mcap`` library's stream reader and writes a complete
recording next to it (``ros2 bag reindex`` on a full ROS 2 machine does the same job).
"""

from __future__ import annotations

import pathlib

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

ROSBAG2_VERSION = 9
"""rosbag2 metadata version of ROS 2 Jazzy."""

_INFINITE = QosTime(9223372036, 854775807)
"""rosbag2's spelling of an infinite duration (deadline, lifespan, lease)."""


def typestore():
    """The ROS 2 Jazzy message definitions (``rosbags.typesys`` store)."""
    return get_typestore(Stores.ROS2_JAZZY)


def qos_profile(reliable, transient_local, depth):
    """A rosbag2 offered-QoS entry (keep last; infinite deadline, lifespan and lease).

    Parameters
    ----------
    reliable : bool
        Reliable (else best effort).
    transient_local : bool
        Transient local (else volatile).
    depth : int
        History depth.

    Returns
    -------
    rosbags.interfaces.Qos
    """
    return Qos(
        history=QosHistory.KEEP_LAST, depth=int(depth),
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=_INFINITE, lifespan=_INFINITE, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE, avoid_ros_namespace_conventions=False)


class BagWriter:
    """One rosbag2 recording (MCAP storage) of serialized messages.

    Parameters
    ----------
    path : str or pathlib.Path
        Directory to create; it must not exist (a recording is never overwritten).
    compress : bool
        zstd-compress the MCAP chunks (camera frames shrink several times).

    Raises
    ------
    ValueError
        If ``path`` exists.
    """

    def __init__(self, path, compress=True):
        self.path = pathlib.Path(path)
        if self.path.exists():
            raise ValueError(f'{self.path} exists: a recording is never overwritten; remove it '
                             f'or choose another directory')
        self._store = typestore()
        self._writer = Writer(self.path, version=ROSBAG2_VERSION,
                              storage_plugin=StoragePlugin.MCAP)
        if compress:
            self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self._writer.open()
        # flush() closes chunks early through the MCAP storage of the pinned rosbags release:
        # fail at the start, not after a crash, if a new release has moved it.
        storage = self._writer.storage
        if not (callable(getattr(storage, 'close_chunk', None)) and hasattr(storage, 'bio')):
            self._writer.close()
            raise RuntimeError('this rosbags release has no MCAP close_chunk(): pin the '
                               'version of requirements.txt')
        self._connections = {}
        self.counts = {}
        self.closed = False

    @property
    def mcap_path(self):
        """pathlib.Path of the MCAP file."""
        return self._writer.storage.path

    def add_topic(self, topic, type_name, qos):
        """Register a topic.

        Parameters
        ----------
        topic : str
            Fully qualified name, e.g. ``/joint_commands``.
        type_name : str
            ROS type, e.g. ``sensor_msgs/msg/JointState``.
        qos : rosbags.interfaces.Qos
            The offered QoS (:func:`qos_profile`).

        Raises
        ------
        ValueError
            For a type the Jazzy store does not know or a topic added twice.
        """
        if topic in self._connections:
            raise ValueError(f'topic {topic} added twice')
        if type_name not in self._store.fielddefs:
            raise ValueError(f'{type_name} is not a ROS 2 Jazzy message type known to rosbags')
        self._connections[topic] = self._writer.add_connection(
            topic, type_name, typestore=self._store, offered_qos_profiles=[qos])
        self.counts[topic] = 0

    def set_custom_data(self, key, value):
        """A string stored in ``metadata.yaml``'s ``custom_data`` (written on close)."""
        self._writer.set_custom_data(str(key), str(value))

    def write(self, topic, time_ns, data):
        """Write one serialized message.

        Parameters
        ----------
        topic : str
            A topic added with :meth:`add_topic`.
        time_ns : int
            Receive time (ns); the bag's time line.
        data : bytes
            The CDR serialization (what a ``raw=True`` subscription receives).
        """
        self._writer.write(self._connections[topic], int(time_ns), data)
        self.counts[topic] += 1

    def flush(self):
        """Close the pending chunk and hand the file to the operating system, so a crash from
        here on loses nothing written so far."""
        storage = self._writer.storage
        if storage.chunk.bio.tell():
            storage.close_chunk()
        storage.bio.flush()

    def close(self):
        """Finish the MCAP file (summary, footer) and write ``metadata.yaml``. Idempotent."""
        if not self.closed:
            self.closed = True
            self._writer.close()


def recover(crashed, output):
    """Rewrite a recording cut short (no footer, no ``metadata.yaml``) as a complete one.

    Reads every complete record of the MCAP file in ``crashed`` with the ``mcap`` library's
    stream reader (the tail cut by the crash is dropped) and writes schemas, channels and
    messages to a new rosbag2 directory ``output``.

    Parameters
    ----------
    crashed : str or pathlib.Path
        A recording directory (or its ``.mcap`` file).
    output : str or pathlib.Path
        Directory to create.

    Returns
    -------
    dict
        Messages recovered per topic.
    """
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from rosbags.rosbag2.storage_mcap import get_qos

    source = pathlib.Path(crashed)
    if source.is_dir():
        files = sorted(source.glob('*.mcap'))
        if len(files) != 1:
            raise ValueError(f'{source} must hold exactly one .mcap file, found {len(files)}')
        source = files[0]
    writer = Writer(pathlib.Path(output), version=ROSBAG2_VERSION,
                    storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    writer.open()
    store = typestore()
    schemas, channels, counts = {}, {}, {}
    try:
        with open(source, 'rb') as stream:
            try:
                for record in StreamReader(stream, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel) and record.id not in channels:
                        schema = schemas[record.schema_id]
                        qos = get_qos(_channel_metadata(record.metadata))
                        channels[record.id] = writer.add_connection(
                            record.topic, schema.name, msgdef=schema.data.decode(),
                            rihs01=store.hash_rihs01(schema.name),
                            serialization_format=record.message_encoding,
                            offered_qos_profiles=qos)
                        counts[record.topic] = 0
                    elif isinstance(record, Message) and record.channel_id in channels:
                        writer.write(channels[record.channel_id], record.log_time, record.data)
                        counts[channels[record.channel_id].topic] += 1
            except (McapError, EOFError, ValueError):
                pass  # the record the crash cut short, and anything after it
    finally:
        writer.close()
    return counts


def _channel_metadata(metadata):
    """An MCAP channel's metadata map back in the wire form rosbags' ``get_qos`` reads."""
    from io import BytesIO

    from rosbags.rosbag2.storage_mcap import write_string

    out = BytesIO()
    for key, value in metadata.items():
        write_string(out, key)
        write_string(out, value)
    return out.getvalue()
