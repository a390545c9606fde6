"""Small helpers that create publishers and subscriptions from a :class:`TopicSpec`."""


def create_publisher(node, spec, **kwargs):
    """``node.create_publisher`` with the spec's type, name and QoS."""
    return node.create_publisher(spec.msg_type, spec.name, spec.qos, **kwargs)


def create_subscription(node, spec, callback, **kwargs):
    """``node.create_subscription`` with the spec's type, name and QoS."""
    return node.create_subscription(spec.msg_type, spec.name, callback, spec.qos, **kwargs)
