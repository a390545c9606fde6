"""The HEXA link: the wire protocol, the WebSocket link, clock sync, the bridge core and node,
and a fake robot-side peer for tests (pure but for the node)."""
