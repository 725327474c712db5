"""The launch descriptions of ``launch/*.launch.py`` (``ros2 launch lidartune_ros ...``):
the tuner, and a bundled odometry node in the shape of kiss-icp's ``odometry.launch.py``.
Needs ``launch`` and ``launch_ros`` (a ROS 2 install, or ``../shared/ros2cli``)."""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from launch import LaunchDescription

TUNE_ARGUMENTS = {  # name: (default, type, what)
    'config': ('', str, 'the tuner config (YAML)'),
    'n_trials': ('0', int, "trials the study holds when done (0: the config's)"),
    'out': ('out', str, 'the output directory'),
    'storage': ('', str, "the study's storage URL (default: OUT/study.db)"),
    'study': ('', str, "the study's name (default: the config's)"),
    'workers': ('0', int, "parallel workers on this host (0: the config's)"),
    'network': ('', str, "auto, loopback or inherit (default: the config's)"),
}
ODOMETRY_ARGUMENTS = {  # name: (default, what)
    'node': ('kiss_icp_node', 'the bundled node to start'),
    'topic': ('/points', 'the point cloud topic (sensor_msgs/PointCloud2)'),
    'imu_topic': ('/imu', 'the IMU topic of a LiDAR-inertial node (sensor_msgs/Imu)'),
    'config_file': ('', "a params file, e.g. a tune's best_params.yaml"),
    'use_sim_time': ('false', 'use /clock (true when playing a bag with --clock)'),
    'base_frame': ('', "the odometry's child frame (default: the cloud's frame)"),
    'lidar_odom_frame': ('odom_lidar', "the odometry's frame"),
    'publish_odom_tf': ('true', 'publish the odometry on /tf'),
    'invert_odom_tf': ('false', 'publish base_frame -> lidar_odom_frame on /tf instead'),
}
FLAGS = ('use_sim_time', 'publish_odom_tf', 'invert_odom_tf')  # true or false


def tune_launch() -> LaunchDescription:
    """``lidartune tune`` as the node ``/lidartune_tuner``, its settings launch arguments."""
    arguments = [DeclareLaunchArgument(name, default_value=default, description=what)
                 for name, (default, _, what) in TUNE_ARGUMENTS.items()]
    arguments.append(DeclareLaunchArgument('log_level', default_value='info',
                                           description="the tuner node's log level"))
    parameters = {name: ParameterValue(LaunchConfiguration(name), value_type=kind)
                  for name, (_, kind, _) in TUNE_ARGUMENTS.items()}
    # Ctrl-C: the tuner writes its outputs before it exits (a minute on a busy machine)
    tuner = Node(package='lidartune_ros', executable='tuner', name='lidartune_tuner',
                 output='screen', parameters=[parameters], sigterm_timeout='120',
                 ros_arguments=['--log-level', LaunchConfiguration('log_level')])
    return LaunchDescription([*arguments, tuner])


def odometry_launch(node: str = '') -> LaunchDescription:
    """A bundled node (``node``, else the launch argument ``node``) with kiss-icp's launch
    arguments: ``topic``, ``config_file``, ``use_sim_time``, ..."""
    defaults = {**ODOMETRY_ARGUMENTS, 'node': (node or ODOMETRY_ARGUMENTS['node'][0],
                                                ODOMETRY_ARGUMENTS['node'][1])}
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=what)
          for name, (default, what) in defaults.items()),
        OpaqueFunction(function=_odometry_node)])


def _odometry_node(context) -> list[Node]:
    value = {name: LaunchConfiguration(name).perform(context) for name in ODOMETRY_ARGUMENTS}
    parameters = [{'base_frame': value['base_frame'],
                   'lidar_odom_frame': value['lidar_odom_frame'],
                   **{flag: value[flag].lower() == 'true' for flag in FLAGS}}]
    if value['config_file']:
        parameters.append(value['config_file'])
    return [Node(package='lidartune_ros', executable=value['node'], name=value['node'],
                 output='screen', parameters=parameters,
                 remappings=[('pointcloud_topic', value['topic']),
                             ('imu_topic', value['imu_topic'])])]
