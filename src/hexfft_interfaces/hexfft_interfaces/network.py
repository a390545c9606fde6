"""Network safety: keep DDS discovery on loopback unless the user says otherwise.

Without ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` Fast DDS multicasts discovery traffic to the
network (239.255.0.1). Every hexfft entry point, and the test session, calls
:func:`ensure_local_discovery` before ``rclpy.init`` so that a plain ``python -m ...`` never talks
to other machines. A value the user set explicitly is respected, which is how a graph is split
over several machines on purpose (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``).
"""

import os

DISCOVERY_RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
LOCAL_DISCOVERY_RANGE = 'LOCALHOST'


def ensure_local_discovery(environ=None):
    """Default DDS discovery to loopback when the user has not chosen a range.

    Must run before ``rclpy.init``: the middleware reads the variable when a context starts.

    Parameters
    ----------
    environ : MutableMapping[str, str], optional
        The environment to change; ``os.environ`` by default.

    Returns
    -------
    str
        The discovery range now in force.
    """
    env = os.environ if environ is None else environ
    value = env.get(DISCOVERY_RANGE_VARIABLE, '')
    if not value.strip():
        env[DISCOVERY_RANGE_VARIABLE] = LOCAL_DISCOVERY_RANGE
    return env[DISCOVERY_RANGE_VARIABLE]
