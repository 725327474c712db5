"""``rko_lio_node``: ``odometry.launch.py`` with ``node:=rko_lio_node``."""
from lidartune_ros.ros.launching import odometry_launch


def generate_launch_description():
    return odometry_launch('rko_lio_node')
