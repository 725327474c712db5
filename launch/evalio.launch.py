"""``evalio_node``: ``odometry.launch.py`` with ``node:=evalio_node``."""
from lidartune_ros.ros.launching import odometry_launch


def generate_launch_description():
    return odometry_launch('evalio_node')
