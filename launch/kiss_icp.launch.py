"""``kiss_icp_node``: ``odometry.launch.py`` with ``node:=kiss_icp_node``."""
from lidartune_ros.ros.launching import odometry_launch


def generate_launch_description():
    return odometry_launch('kiss_icp_node')
