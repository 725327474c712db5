"""``kiss_icp_node``: KISS-ICP (the ``kiss-icp`` wheel) as a ROS 2 node that can be tuned live.

Parameter names and defaults follow the C++ ``kiss_icp_node``. Every tunable parameter has a
ranged ParameterDescriptor; ``set_parameters`` validates, and new values take effect at the
next ``~/reset`` (std_srvs/Trigger), which rebuilds the pipeline and clears the map.
"""

import sys
from dataclasses import dataclass

import numpy as np
import rclpy
import rclpy.executors
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from lidartune_ros import pointcloud
from lidartune_ros.errors import SequenceError
from lidartune_ros.ros_msgs import to_odometry_msg
from lidartune_ros.rosenv import apply_ros_environment


@dataclass(frozen=True)
class Tunable:
    """A KISS-ICP parameter: default, bounds, description."""

    default: float | int | bool
    low: float | int | None = None
    high: float | int | None = None
    description: str = ''


TUNABLES: dict[str, Tunable] = {
    'data.max_range': Tunable(100.0, 1.0, 500.0, 'points farther than this are dropped [m]'),
    'data.min_range': Tunable(0.0, 0.0, 50.0, 'points closer than this are dropped [m]'),
    'data.deskew': Tunable(True, description='motion-compensate each sweep (per-point time)'),
    'mapping.voxel_size': Tunable(1.0, 0.01, 10.0, 'map voxel size [m]'),
    'mapping.max_points_per_voxel': Tunable(20, 1, 200, 'points kept per map voxel'),
    'adaptive_threshold.initial_threshold': Tunable(2.0, 0.01, 20.0,
                                                    'initial correspondence threshold [m]'),
    'adaptive_threshold.min_motion_th': Tunable(
        0.1, 0.0, 5.0, 'motion below this does not adapt the threshold [m]'),
    'registration.max_num_iterations': Tunable(500, 1, 10000, 'ICP iterations at most'),
    'registration.convergence_criterion': Tunable(0.0001, 1e-9, 1.0,
                                                  'ICP stops when the update is below this'),
    'registration.max_num_threads': Tunable(0, 0, 256, 'ICP threads, 0 = all cores'),
}
FRAMES = {'base_frame': '', 'lidar_odom_frame': 'odom_lidar'}


def descriptor(name: str, spec: Tunable) -> ParameterDescriptor:
    desc = ParameterDescriptor(name=name, description=spec.description)
    if isinstance(spec.default, bool):
        return desc
    if isinstance(spec.default, int):
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    else:
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                        to_value=float(spec.high), step=0.0)]
    return desc


def kiss_config(values: dict) -> KISSConfig:
    """A KISSConfig from dotted parameter values."""
    config = KISSConfig()
    for name, value in values.items():
        section, key = name.split('.')
        setattr(getattr(config, section), key, value)
    return config


class KissIcpNode(Node):
    """Wiring only: parameters, one subscription, one publisher, the reset service."""

    def __init__(self, **kwargs) -> None:
        super().__init__('kiss_icp_node', **kwargs)
        for name, spec in TUNABLES.items():
            self.declare_parameter(name, spec.default, descriptor(name, spec))
        for name, default in FRAMES.items():
            self.declare_parameter(name, default, ParameterDescriptor(read_only=True))
        for name in ('position_covariance', 'orientation_covariance'):  # reported, not tuned
            self.declare_parameter(name, 0.1, ParameterDescriptor(read_only=True))
        self.declare_parameter('qos_depth', 10, ParameterDescriptor(read_only=True))
        self.declare_parameter('qos_reliable', True, ParameterDescriptor(read_only=True))
        self.add_on_set_parameters_callback(self._validate)
        qos = QoSProfile(
            depth=self.get_parameter('qos_depth').value, history=HistoryPolicy.KEEP_LAST,
            reliability=(ReliabilityPolicy.RELIABLE if self.get_parameter('qos_reliable').value
                         else ReliabilityPolicy.BEST_EFFORT))
        self._odom_pub = self.create_publisher(Odometry, 'kiss/odometry', qos)
        self.create_subscription(PointCloud2, 'pointcloud_topic', self._on_cloud, qos)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._odometry = self._build()

    def _build(self) -> KissICP:
        values = {name: self.get_parameter(name).value for name in TUNABLES}
        return KissICP(kiss_config(values))

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        values = {name: self.get_parameter(name).value for name in TUNABLES}
        for param in params:
            if param.name in TUNABLES:
                values[param.name] = param.value
        if values['data.min_range'] >= values['data.max_range']:
            return SetParametersResult(successful=False,
                                       reason='data.min_range must be below data.max_range')
        return SetParametersResult(successful=True)

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response):
        self._odometry = self._build()
        response.success, response.message = True, 'pipeline rebuilt, map cleared'
        return response

    def _on_cloud(self, msg: PointCloud2) -> None:
        try:
            points = pointcloud.cloud_to_array(msg)
        except SequenceError as err:
            self.get_logger().error(f'dropping cloud: {err}')
            return
        xyz = pointcloud.xyz(points)
        t_name = pointcloud.time_field(points)
        stamps = (points[t_name].astype(np.float64) if t_name
                  else np.zeros(len(xyz)))
        self._odometry.register_frame(xyz, stamps)
        child = self.get_parameter('base_frame').value or msg.header.frame_id
        self._odom_pub.publish(to_odometry_msg(
            self._odometry.last_pose, msg.header.stamp,
            self.get_parameter('lidar_odom_frame').value, child,
            self.get_parameter('position_covariance').value,
            self.get_parameter('orientation_covariance').value))


def main(args: list[str] | None = None) -> int:
    """Entry point of ``kiss_icp_node`` / ``lidartune kiss-icp-node``."""
    argv = sys.argv if args is None else args
    if '--help' in argv or '-h' in argv:
        print('usage: kiss_icp_node [--ros-args ...]\n\n' + (__doc__ or '').strip())
        return 0
    apply_ros_environment()
    rclpy.init(args=argv)
    node = KissIcpNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
