"""The odometry's transform on ``/tf`` (``lidar_odom_frame -> base_frame``), as kiss-icp's
node broadcasts it: parameters ``publish_odom_tf`` (default on) and ``invert_odom_tf``."""

import numpy as np
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from lidartune_ros.ros.messages import to_transform_msg

try:
    from tf2_msgs.msg import TFMessage
except ImportError:  # the ROS 2 wheels bring no tf2_msgs: a ROS 2 install or scripts/tf2_msgs
    TFMessage = None

TF_QOS = QoSProfile(depth=100)  # tf2_ros's DynamicBroadcasterQoS: reliable, volatile
PARAMETERS = {
    'publish_odom_tf': (True, 'publish the odometry on /tf'),
    'invert_odom_tf': (False, 'publish base_frame -> lidar_odom_frame instead (for a tree '
                              'whose base already has a parent)'),
}


class OdomTf:
    """Declares the parameters on ``node`` and publishes each finite pose on /tf."""

    def __init__(self, node: Node) -> None:
        for name, (default, what) in PARAMETERS.items():
            node.declare_parameter(name, default, ParameterDescriptor(description=what,
                                                                      read_only=True))
        self._invert = node.get_parameter('invert_odom_tf').value
        self._pub = None
        if not node.get_parameter('publish_odom_tf').value:
            return
        if TFMessage is None:
            node.get_logger().warning(
                'publish_odom_tf: tf2_msgs is not installed, so /tf is not published (source '
                'a ROS 2 install, or run scripts/tf2_msgs once)')
            return
        self._pub = node.create_publisher(TFMessage, '/tf', TF_QOS)

    def publish(self, pose: np.ndarray, stamp: Time, frame_id: str, child_frame_id: str) -> None:
        """``frame_id <- child_frame_id`` = ``pose`` (inverted with ``invert_odom_tf``);
        nothing for a NaN pose (a failed registration)."""
        if self._pub is None or not np.isfinite(pose).all():
            return
        if self._invert:
            pose, frame_id, child_frame_id = np.linalg.inv(pose), child_frame_id, frame_id
        self._pub.publish(TFMessage(transforms=[to_transform_msg(pose, stamp, frame_id,
                                                                 child_frame_id)]))
