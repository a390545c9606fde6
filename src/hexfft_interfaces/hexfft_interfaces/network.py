"""Network safety and transport defaults for DDS, applied before ``rclpy.init``.

Without ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` Fast DDS multicasts discovery traffic to the
network (239.255.0.1). Every hexfft entry point, and the test session, calls
:func:`ensure_local_discovery` before ``rclpy.init`` so that a plain ``python -m ...`` never talks
to other machines. A value the user set explicitly is respected, which is how a graph is split
over several machines on purpose (``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``).

It also calls :func:`ensure_large_sample_transport`: with Fast DDS, camera frames between
processes need a shared-memory segment larger than Fast DDS's default (see that function).
"""

import fcntl
import os
import tempfile

DISCOVERY_RANGE_VARIABLE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
LOCAL_DISCOVERY_RANGE = 'LOCALHOST'

FASTDDS_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                               'fastdds_profiles.xml')
"""hexfft's default Fast DDS profile: a shared-memory segment that holds whole camera frames."""
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
"""Where Fast DDS 2.x (Jazzy) and 3.x look for a profile file; either set by the user wins."""
FASTDDS_IMPLEMENTATIONS = ('', 'rmw_fastrtps_cpp', 'rmw_fastrtps_dynamic_cpp')
"""``RMW_IMPLEMENTATION`` values that mean Fast DDS ('' is Jazzy's default, Fast DDS)."""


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
    ensure_large_sample_transport(env)
    return env[DISCOVERY_RANGE_VARIABLE]


def ensure_large_sample_transport(environ=None, cwd=None):
    """Point Fast DDS at :data:`FASTDDS_PROFILE` unless the user configured Fast DDS.

    Fast DDS's shared-memory segment (512 KiB) is smaller than one camera frame, so frames
    between processes go as UDP fragments over loopback, and best-effort delivery loses a
    frame with any fragment (19-26 of 30 frames a second arrived on a 2-core machine). The
    profile adds a shared-memory transport with an 8 MiB segment and changes nothing else.

    Nothing is set when another middleware is chosen (``RMW_IMPLEMENTATION``), when a profile
    file is named (``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE``), or
    when Fast DDS would load ``DEFAULT_FASTRTPS_PROFILES.xml`` from the working directory.

    Parameters
    ----------
    environ : MutableMapping[str, str], optional
        The environment to change; ``os.environ`` by default.
    cwd : str, optional
        The working directory Fast DDS will look in (default: the current one).

    Returns
    -------
    str or None
        The profile file now named in the environment, or None when none is (another
        middleware, or Fast DDS's working-directory file).
    """
    env = os.environ if environ is None else environ
    for name in PROFILE_VARIABLES:
        if env.get(name, '').strip():
            return env[name]
    if env.get('RMW_IMPLEMENTATION', '').strip() not in FASTDDS_IMPLEMENTATIONS:
        return None
    if os.path.exists(os.path.join(os.getcwd() if cwd is None else cwd,
                                   'DEFAULT_FASTRTPS_PROFILES.xml')):
        return None
    env[PROFILE_VARIABLES[0]] = FASTDDS_PROFILE
    return FASTDDS_PROFILE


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
