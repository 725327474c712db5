"""ROS 2 environments: the loopback one for what the tuner starts, the user's for the rest.

:func:`ros_environment` is what a node the tuner starts on loopback gets (and tests, CI,
benchmarks and the demo): Fast DDS with the shipped loopback profile (UDP on 127.0.0.1,
64 MB shared memory, no built-in transports), localhost-only discovery and an explicit
``ROS_DOMAIN_ID``. :func:`with_shm_profile` is the tuner process's own: the user's.
"""

import os
import shlex
import sys
from collections.abc import Mapping

from lidartune_ros.share import config_file

PROFILE_NAME = 'fastdds_loopback.xml'
SHM_PROFILE_NAME = 'fastdds_shm.xml'
PROFILE_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
# The domain ids the ROS 2 docs advise on Linux (0..101; the ephemeral ports start above),
# the ones we choose; Fast DDS takes up to 232 (its ports stay below 65536), 215..232 advised too.
MAX_DOMAIN_ID = 101
HIGHEST_DOMAIN_ID = 232
ADVISED_HIGH = range(215, HIGHEST_DOMAIN_ID + 1)


def ros_environment(domain_id: int | None = None,
                    base: Mapping[str, str] | None = None) -> dict[str, str]:
    """Return ``base`` (default: ``os.environ``) plus the loopback ROS settings."""
    env = dict(os.environ if base is None else base)
    env['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    for var in PROFILE_VARS:
        env[var] = str(config_file(PROFILE_NAME))
    env.pop('ROS_STATIC_PEERS', None)
    if domain_id is not None:
        if not 0 <= domain_id <= HIGHEST_DOMAIN_ID:
            raise ValueError(f'ROS_DOMAIN_ID must be in 0..{HIGHEST_DOMAIN_ID}, but got '
                             f'{domain_id=}.')
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_DOMAIN_ID', '0')
    return env


def apply_ros_environment(domain_id: int | None = None) -> None:
    """Apply :func:`ros_environment` to this process; call before ``rclpy.init``."""
    os.environ.update(ros_environment(domain_id))


def with_shm_profile(env: Mapping[str, str]) -> dict[str, str]:
    """``env`` as it is, but with Fast DDS and no profile of the user's: the shipped one
    with the built-in transports and a 64 MB shared-memory segment (for replayed clouds)."""
    env = dict(env)
    if env.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') in ('', 'rmw_fastrtps_cpp') \
            and not any(env.get(var) for var in PROFILE_VARS):
        for var in PROFILE_VARS:
            env[var] = str(config_file(SHM_PROFILE_NAME))
    return env


def is_loopback_environment(env: Mapping[str, str]) -> bool:
    """Tell whether ``env`` carries the loopback settings."""
    profile = env.get('FASTRTPS_DEFAULT_PROFILES_FILE', '')
    return (env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'LOCALHOST'
            and profile.endswith(PROFILE_NAME) and os.path.isfile(profile)
            and 'ROS_DOMAIN_ID' in env)


def main(argv: list[str] | None = None) -> int:
    """``python -m lidartune_ros.ros.environment [DOMAIN_ID]``: ``export`` lines of the loopback
    environment, for a shell to run everything on loopback (``eval "$(...)"``)."""
    args = sys.argv[1:] if argv is None else argv
    try:
        env = ros_environment(int(args[0]) if args else None, base={})
    except ValueError:
        print(f'rosenv: error: DOMAIN_ID must be a whole number in 0..{HIGHEST_DOMAIN_ID}, '
              f'got {args[0]!r}', file=sys.stderr)
        return 2
    print('\n'.join(f'export {key}={shlex.quote(value)}' for key, value in env.items()))
    print('unset ROS_STATIC_PEERS')
    return 0


if __name__ == '__main__':
    sys.exit(main())
