"""A LiDAR (or LiDAR-inertial) odometry pipeline as a ROS 2 node, tunable live.

Every tunable parameter has a ranged ParameterDescriptor; ``set_parameters`` validates, and new
values take effect at the next ``~/reset`` (std_srvs/Trigger), which rebuilds the pipeline and
clears the map. Deskew uses the per-point time field when the cloud has a usable one;
without (no field, constant, NaN) scans are registered without deskew, with one warning.

The node runs a :class:`~lidartune_ros.pipelines.spec.Pipeline`. A LiDAR-inertial one takes
IMU messages from ``imu_topic`` and scans with absolute per-point times. A scan waits until
an IMU message stamped at or after its end has come (the player sends the one after each
scan's stamp with it; :class:`ImuGate`), then the IMU messages up to its end go to the
pipeline, then the scan.
"""

import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rclpy
import rclpy.exceptions
import rclpy.executors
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
from sensor_msgs.msg import Imu, PointCloud2
from std_srvs.srv import Trigger

from lidartune_ros.data import point_time, pointcloud
from lidartune_ros.data.conversions import IDENTITY_MOUNT, MOUNT_PARAMETER, parse_mount, stamp_ns
from lidartune_ros.errors import SequenceError
from lidartune_ros.pipelines.spec import Inertial, LidarOdometry, Pipeline, Tunable
from lidartune_ros.ros.messages import imu_from_msg, to_odometry_msg
from lidartune_ros.ros.nodes.imu_gate import ImuGate
from lidartune_ros.ros.nodes.odom_tf import OdomTf

FRAMES = {'base_frame': '', 'lidar_odom_frame': 'odom_lidar'}
IMU_QUEUE = 5000  # IMU messages the node holds: seconds at 1 kHz
SHUTDOWN_POLL_S = 0.5  # the longest a stopped node keeps spinning


def descriptor(name: str, spec: Tunable) -> ParameterDescriptor:
    desc = ParameterDescriptor(name=name, description=spec.description)
    if isinstance(spec.default, bool | str) or spec.low is None:
        return desc
    if isinstance(spec.default, int):
        desc.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high),
                                           step=1)]
    else:
        desc.floating_point_range = [FloatingPointRange(from_value=float(spec.low),
                                                        to_value=float(spec.high), step=0.0)]
    return desc


class OdometryNode(Node):
    """Wiring only: parameters, one subscription, the odometry (and /tf), the reset service."""

    def __init__(self, pipeline: Pipeline | Callable[[Node], Pipeline], node_name: str = '',
                 **kwargs) -> None:
        """``pipeline``, or for a node whose pipeline depends on its read-only parameters,
        a function of the node that declares those and returns the pipeline (the node's
        name then ``node_name``)."""
        super().__init__(pipeline.node if isinstance(pipeline, Pipeline) else node_name,
                         **kwargs)
        if not isinstance(pipeline, Pipeline):
            pipeline = pipeline(self)
        self.pipeline = pipeline
        for param, spec in pipeline.tunables.items():
            self.declare_parameter(param, spec.default, descriptor(param, spec))
        for param, default in FRAMES.items():
            self.declare_parameter(param, default, ParameterDescriptor(read_only=True))
        for param in ('position_covariance', 'orientation_covariance'):  # reported, not tuned
            self.declare_parameter(param, 0.1, ParameterDescriptor(read_only=True))
        if pipeline.inertial:  # the IMU's pose in the LiDAR frame, applied at each reset
            self.declare_parameter(MOUNT_PARAMETER, IDENTITY_MOUNT, ParameterDescriptor(
                description='the IMU\'s pose in the LiDAR frame: x y z [m] qx qy qz qw'))
        self.declare_parameter('qos_depth', 10, ParameterDescriptor(read_only=True))
        self.declare_parameter('qos_reliable', True, ParameterDescriptor(read_only=True))
        self.add_on_set_parameters_callback(self._validate)
        qos = QoSProfile(
            depth=self.get_parameter('qos_depth').value, history=HistoryPolicy.KEEP_LAST,
            reliability=(ReliabilityPolicy.RELIABLE if self.get_parameter('qos_reliable').value
                         else ReliabilityPolicy.BEST_EFFORT))
        self._odom_pub = self.create_publisher(Odometry, pipeline.odom_topic, qos)
        self._odom_tf = OdomTf(self)
        self.create_subscription(PointCloud2, 'pointcloud_topic', self._on_cloud, qos)
        self._imu_sub = None if not pipeline.inertial else self.create_subscription(
            Imu, 'imu_topic', self._on_imu, QoSProfile(
                depth=IMU_QUEUE, history=HistoryPolicy.KEEP_LAST, reliability=qos.reliability))
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._odometry = self._build()
        self._warned_no_times = self._warned_late_imu = False
        self._gate = ImuGate()
        if pipeline.inertial:  # a scan the IMU never covers goes on after ImuGate.wait_s
            self.create_timer(self._gate.wait_s / 4, self._on_gate_timer)

    def _values(self) -> dict:
        return {name: self.get_parameter(name).value for name in self.pipeline.tunables}

    def _build(self) -> LidarOdometry | Inertial:
        odometry = self.pipeline.build(self._values())
        if self.pipeline.inertial:
            value = self.get_parameter(MOUNT_PARAMETER).value
            mount = parse_mount(value)
            if mount is None:  # a start-up override is not validated
                self.get_logger().error(f'imu_to_lidar: x y z qx qy qz qw with a unit '
                                        f'quaternion, got {list(value)}: taking identity')
            if mount is not None and not np.allclose(mount, np.eye(4)):  # else: as built
                odometry.mount_imu(mount)
        return odometry

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        values = self._values()
        for param in params:
            if param.name in self.pipeline.tunables:
                values[param.name] = param.value
            elif param.name == MOUNT_PARAMETER and parse_mount(param.value) is None:
                return SetParametersResult(successful=False, reason=(
                    f'imu_to_lidar: x y z qx qy qz qw with a unit quaternion, got '
                    f'{list(param.value)}'))
        reason = self.pipeline.refusal(values)
        return SetParametersResult(successful=not reason, reason=reason)

    def _on_reset(self, _request: Trigger.Request, response: Trigger.Response):
        self._odometry = self._build()
        self._gate.clear()
        response.success, response.message = True, 'pipeline rebuilt, map cleared'
        return response

    def _on_cloud(self, msg: PointCloud2) -> None:
        try:
            points = pointcloud.cloud_to_array(msg)
        except SequenceError as err:
            self.get_logger().error(f'dropping cloud: {err}')
            return
        stamp = stamp_ns(msg.header.stamp)
        stamps, unusable = point_time.point_times(points, stamp)
        if unusable and not self._warned_no_times:
            self.get_logger().warning(f'{unusable}: registering without deskew')
            self._warned_no_times = True
        if self._imu_sub is None:
            self._answer(msg, lambda: self._odometry.register_frame(pointcloud.xyz(points),
                                                                    stamps))
            return
        times = point_time.absolute_times_ns(stamps, stamp)
        self._gate.add_scan(point_time.sweep_end_ns(stamps, stamp), (msg, points, times, stamp))
        self._take_imu()
        self._register_ready()

    def _register_ready(self) -> None:
        """Register the scans the IMU now covers, each after its IMU messages."""
        for msg, points, times, stamp in self._gate.ready(self._odometry.add_imu):
            self._answer(msg, lambda p=points, t=times, s=stamp:
                         self._odometry.register_scan(p, t, s))

    def _answer(self, msg: PointCloud2, register: Callable[[], None]) -> None:
        """Register one scan and publish the pose, stamped like it."""
        try:
            register()
            pose = self._odometry.last_pose
        except Exception as err:  # noqa: BLE001 - the pipeline's own (RKO-LIO's RegistrationError
            # is no RuntimeError): a NaN pose, which fails the trial with this reason
            self.get_logger().error(f'pipeline error: {type(err).__name__}: {err}')
            pose = np.full((4, 4), np.nan)
        child = self.get_parameter('base_frame').value or msg.header.frame_id
        frame = self.get_parameter('lidar_odom_frame').value
        self._odom_pub.publish(to_odometry_msg(
            pose, msg.header.stamp, frame, child,
            self.get_parameter('position_covariance').value,
            self.get_parameter('orientation_covariance').value))
        self._odom_tf.publish(pose, msg.header.stamp, frame, child)

    def _on_gate_timer(self) -> None:
        """After a stall the timer may run before the IMU callbacks: take what came first."""
        self._take_imu()
        self._register_ready()

    def _on_imu(self, msg: Imu) -> None:
        self._keep_imu(msg)
        self._register_ready()

    def _keep_imu(self, msg: Imu) -> None:
        angular_velocity, acceleration = imu_from_msg(msg)
        if not self._gate.add_imu(stamp_ns(msg.header.stamp), acceleration, angular_velocity) \
                and not self._warned_late_imu:
            self.get_logger().warning(
                'an IMU message came after a scan stamped later was registered: dropped '
                '(the player must send the IMU before the scans)')
            self._warned_late_imu = True

    def _take_imu(self) -> None:
        """Every IMU message delivered, now: rclpy's executor takes one message per
        subscription and turn, so a scan would pass the IMU queued before it."""
        sub = self._imu_sub
        with sub.handle:
            while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                self._keep_imu(taken[0])


def entry_point(pipeline: Pipeline | Callable[[Node], Pipeline], doc: str,
                node_name: str = '') -> Callable[[list[str] | None], int]:
    """``main`` of a bundled node running ``pipeline`` (or the one a function of the node
    named ``node_name`` gives): ``--help``, spin until done."""
    name = node_name or pipeline.node

    def main(argv: list[str] | None = None) -> int:
        argv = sys.argv if argv is None else argv
        if '--help' in argv or '-h' in argv:
            print(f'usage: {name} [--ros-args ...]\n\n{doc.strip()}')
            return 0
        return spin(lambda: OdometryNode(pipeline, node_name=name), argv)
    return main


def spin(make_node: Callable[[], Node], argv: list[str]) -> int:
    """Init rclpy with ``argv``, spin the node ``make_node`` builds until shutdown, clean up."""
    rclpy.init(args=argv)
    try:
        node = make_node()
    except rclpy.exceptions.ParameterException as err:  # a -p or params-file value
        rclpy.try_shutdown()
        print(f'{Path(argv[0]).name}: error: {err} (fix it in --ros-args -p or the params '
              f'file)', file=sys.stderr)
        return 2
    try:
        # not rclpy.spin: a SIGTERM's wake-up of the executor can be lost (seen: a node still
        # waiting 30 s after it), and spinning in turns sees the shut-down context instead
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=SHUTDOWN_POLL_S)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
