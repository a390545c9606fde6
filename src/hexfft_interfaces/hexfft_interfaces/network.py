"""Network safety: keep DDS discovery on loopback unless the user says otherwise.

Without ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` Fast DDS multicasts discovery traffic to the
network (239.255.0.1). Every hexfft entry point, and the test session, calls
:func:`ensure_local_discovery` before ``rclpy.init`` so that a plain ``python -m ...`` never talks
to other machines. A value the user set explicitly is respected, which is how a graph is split
over several machines on purpose (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``).
"""

import fcntl
import os
import tempfile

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


DOMAIN_LOCK_DIR = os.path.join(tempfile.gettempdir(), 'hexfft-ros-domains')
"""Where :func:`reserve_domain_id` keeps one lock file per ROS_DOMAIN_ID."""


def reserve_domain_id(first_guess=None):
    """A ROS_DOMAIN_ID in 1..200 that no other hexfft process on this machine holds.

    Tests and benchmarks each take their own domain, so two runs never see each other's
    topics. The domain stays reserved while the returned file is open (keep a reference).

    Parameters
    ----------
    first_guess : int, optional
        Where the search starts (default: from the process id).

    Returns
    -------
    (int, file)
        The domain and its open, exclusively locked file.

    Raises
    ------
    RuntimeError
        When all 200 are held.
    """
    os.makedirs(DOMAIN_LOCK_DIR, exist_ok=True)
    start = os.getpid() if first_guess is None else int(first_guess)
    for offset in range(200):
        domain = 1 + (start + offset) % 200
        handle = open(os.path.join(DOMAIN_LOCK_DIR, f'{domain}.lock'), 'w')  # noqa: SIM115
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f'no free ROS_DOMAIN_ID in 1..200 (locks in {DOMAIN_LOCK_DIR})')
