"""``evalio_node``: any pipeline of the ``evalio`` wheel as a ROS 2 node that can be tuned live.

``-p pipeline:=NAME`` (read at start-up: kiss, genz, mad, ct, loam, form, dlio, liosam)
chooses it. Its parameters are evalio's ``default_params()``, typed by their defaults; those
of the curated space ``config/spaces/NAME.yaml`` are declared with its ranges. Scans on
``pointcloud_topic``, IMU on ``imu_topic`` (for dlio and liosam), odometry on
``evalio/odometry`` stamped like the cloud. The cloud's bytes go to evalio's own converter
(``pc2_to_evalio``, no Python object per point); rows come from its ``ring`` field, columns
are counted along each ring (column-major firing order, as Velodyne and Ouster drivers
write it), and LOAM and FORM get the dense row-major grid they need. The sensor geometry
(``lidar.*``) is read-only; ``lidar.num_rows`` and ``lidar.num_columns`` are taken from the
first scan when 0. A pipeline error is logged and answered with a NaN pose, which fails the
trial with the node log's reason. New values take effect at the next ``~/reset``.
"""

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from lidartune_ros.errors import ConfigError
from lidartune_ros.pipelines.evalio import GEOMETRY, evalio_pipeline
from lidartune_ros.pipelines.spec import Pipeline
from lidartune_ros.ros.nodes.odometry_node import entry_point


def _setup(node: Node) -> Pipeline:
    """Declare the node's read-only ``pipeline`` and ``lidar.*``; the pipeline they name."""
    def read_only(name: str) -> ParameterDescriptor:
        return ParameterDescriptor(name=name, read_only=True)
    name = node.declare_parameter('pipeline', 'kiss', read_only('pipeline')).value
    geometry = {key: node.declare_parameter(key, default, read_only(key)).value
                for key, default in GEOMETRY.items()}
    try:
        return evalio_pipeline(name, geometry)
    except ConfigError as err:
        raise SystemExit(f'evalio_node: {err}') from None


main = entry_point(_setup, __doc__, 'evalio_node')
