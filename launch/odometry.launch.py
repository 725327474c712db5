"""A bundled odometry node as kiss-icp's ``odometry.launch.py`` starts its own:

    ros2 launch lidartune_ros odometry.launch.py node:=kiss_icp_node topic:=/points
        [imu_topic:=/imu] [config_file:=best_params.yaml] [use_sim_time:=false]
        [base_frame:=] [lidar_odom_frame:=odom_lidar]

``config_file``: a params file (a tune's ``best_params.yaml``); ``node``: kiss_icp_node,
genz_icp_node, rko_lio_node, genz_lio_node or evalio_node. ``kiss_icp.launch.py`` and its
siblings set ``node``.
"""

from lidartune_ros.ros.launching import odometry_launch


def generate_launch_description():
    return odometry_launch()
