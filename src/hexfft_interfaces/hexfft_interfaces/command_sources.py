"""Commands only from the node that owns them: one writer per command topic, or none is obeyed.

A message on a ROS topic does not say who sent it (rclpy's message info in Jazzy carries
timestamps and sequence numbers, no publisher GID), so a node cannot pick the owner's
messages out of a stream two publishers share. The rule is therefore about the topic: a
command is obeyed while exactly one writer is matched with the subscription (the owner, or,
where the owner is not running, the one person or tool driving the node by hand). Two or more:
every command is refused, except those that must always be obeyed (an operator's ``stop``),
until one writer is left; the subscriber says so once when it starts refusing and once when it
accepts again. A writer that sent one message and left before it was read (``ros2 topic pub
--once``) is caught by the writer's sequence numbers: one writer numbers its messages 1, 2, 3,
..., so a number that does not increase is another writer's.

:class:`CommandSource` is the rule (pure); :func:`create_owned_subscription` applies it to a
subscription (it calls only methods of the node and the subscription, so it imports no rclpy).
:data:`OWNERS` names the node that owns each topic, for the messages.
"""

import dataclasses

from . import topics
from .gait import GaitCommand

OWNERS = {
    topics.GAIT_COMMAND.name: 'gait_manager',
    topics.STEP_LENGTH.name: 'gait_manager',
    topics.STROKE_OFFSETS.name: 'gait_manager',
    topics.STEP_TURN.name: 'gait_manager',
    topics.JOINT_COMMANDS.name: 'cpg_node',
    topics.GAIT_STATE.name: 'cpg_node',
    topics.STEP_COUNT.name: 'cpg_node',
    topics.CPG_STATUS.name: 'cpg_node',
    topics.HOLES.name: 'perception_node',
    topics.HOLE_PERIOD.name: 'perception_node',
    topics.HOLE_SPACING.name: 'perception_node',
    topics.HOLE_CONFIDENCE.name: 'perception_node',
}
"""Topic name -> the node (name, namespace-relative) that alone publishes it."""


@dataclasses.dataclass(frozen=True)
class Verdict:
    """What to do with one message.

    Attributes
    ----------
    accepted : bool
        Whether to act on it.
    announce : str or None
        A line to log (the subscriber started refusing, or accepts again); None most of the
        time.
    refusing : bool
        Whether the line says refusing (log it as a warning) or accepting again (info).
    """

    accepted: bool
    announce: str | None = None
    refusing: bool = False


class CommandSource:
    """Whether the messages on one topic come from one writer (see the module docstring).

    Parameters
    ----------
    topic : str
        The topic name (for the messages).
    owner : str, optional
        The node that owns the topic (default: :data:`OWNERS`).

    Attributes
    ----------
    refused : int
        Messages refused so far.
    foreign : str or None
        While refusing, why (names the publishers); else None.
    """

    def __init__(self, topic, owner=None):
        self.topic = str(topic)
        self.owner = owner if owner is not None else OWNERS.get(self.topic, 'its owner')
        self.refused = 0
        self.foreign = None
        self._key = None
        self._last_sequence = None
        self._refused_since = 0

    def admit(self, writers, sequence=None, names=None, always=False):
        """Decide on one message.

        Parameters
        ----------
        writers : int
            Writers matched with the subscription when the message is read.
        sequence : int or None
            The message's publication sequence number (None where the middleware has none).
        names : callable, optional
            ``names() -> list of str``: the publishing nodes, for the message; called only when
            the verdict changes.
        always : bool
            A message obeyed from anyone (an operator's ``stop``): accepted even while
            refusing.

        Returns
        -------
        Verdict
        """
        previous, self._last_sequence = self._last_sequence, sequence
        if writers > 1:
            key = ('writers', int(writers))
            why = f'{int(writers)} publishers'
        elif sequence is not None and previous is not None and sequence <= previous:
            # One writer numbers its messages upwards; a gap (a lost message) is fine.
            key = ('sequence', None)
            why = (f'a message from another writer (sequence number {sequence} after '
                   f'{previous})')
        else:
            key = None
        if key is None:
            if self.foreign is None:
                return Verdict(True)
            line = (f'{self.topic}: one publisher again ({self._names(names)}); accepting its '
                    f'messages ({self._refused_since} refused meanwhile)')
            self.foreign, self._key, self._refused_since = None, None, 0
            return Verdict(True, line)
        announce = None
        if key != self._key:
            self._key = key
            self.foreign = (f'{why} on {self.topic} ({self._names(names)}); it takes commands '
                            f'only from {self.owner}')
            announce = (f'refusing {self.topic}: {self.foreign}' + (
                ', and stop from anyone' if always or self.topic == topics.GAIT_COMMAND.name
                else '') + '; until one publisher is left')
        if always:
            return Verdict(True, announce, refusing=True)
        self.refused += 1
        self._refused_since += 1
        return Verdict(False, announce, refusing=True)

    @staticmethod
    def _names(names):
        if names is None:
            return 'publishers not named'
        try:
            listed = sorted(names())
        except Exception as exc:  # noqa: BLE001 - a graph query failing must not drop the line
            return f'publishers not named: {exc!r}'
        return ', '.join(listed) if listed else 'no publisher listed yet'


def is_stop(msg):
    """Whether a ``gait_command`` message is ``stop`` (obeyed from anyone)."""
    try:
        return GaitCommand.parse(msg.data)[0] is GaitCommand.STOP
    except ValueError:
        return False


def publisher_names(node, topic):
    """The nodes publishing ``topic`` as the ROS graph lists them (``/ns/name``)."""
    found = []
    for info in node.get_publishers_info_by_topic(topic):
        if info.node_name.startswith('_NODE_NAME_UNKNOWN'):
            found.append('a node not named yet (discovery in progress)')
        else:
            found.append(f"{info.node_namespace.rstrip('/')}/{info.node_name}")
    return found


def create_owned_subscription(node, spec, callback, always=None, on_refused=None, **kwargs):
    """``node.create_subscription`` for a command topic: ``callback(msg)`` runs only for the
    messages :class:`CommandSource` admits, and the node logs its announcements.

    Parameters
    ----------
    node : rclpy.node.Node
    spec : hexfft_interfaces.topics.TopicSpec
    callback : callable
        ``callback(msg)``.
    always : callable, optional
        ``always(msg) -> bool``: messages obeyed from anyone (a ``stop``).
    on_refused : callable, optional
        ``on_refused(msg)``: runs for each refused message, for a subscriber whose last
        accepted message must not keep counting while it refuses (the safe reaction).
    **kwargs
        For ``create_subscription`` (``callback_group``).

    Returns
    -------
    subscription : rclpy.subscription.Subscription
    source : CommandSource
    """
    source = CommandSource(spec.name)
    logger = node.get_logger()
    subscription = None

    def on_message(msg, info):
        try:
            forced = bool(always(msg)) if always is not None else False
        except (TypeError, ValueError):
            forced = False  # malformed: the callback refuses it with its own message
        verdict = source.admit(subscription.get_publisher_count(),
                               info.get('publication_sequence_number'),
                               lambda: publisher_names(node, subscription.topic_name),
                               always=forced)
        if verdict.announce is not None:
            if verdict.refusing:
                logger.warning(verdict.announce)
            else:
                logger.info(verdict.announce)
        if verdict.accepted:
            callback(msg)
        elif on_refused is not None:
            on_refused(msg)

    subscription = node.create_subscription(spec.msg_type, spec.name, on_message, spec.qos,
                                            **kwargs)
    return subscription, source
