"""The message types we read and write: rosbags' Jazzy store with Livox's registered, and
the names of the types and topics the readers look for."""

from rosbags.typesys import Stores, get_typestore

from lidartune_ros.data import livox

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
livox.register(TYPESTORE)
CLOUD_TYPE = 'sensor_msgs/msg/PointCloud2'
ODOMETRY_TYPE = 'nav_msgs/msg/Odometry'
POSE_TYPES = (ODOMETRY_TYPE, 'geometry_msgs/msg/PoseStamped',
              'geometry_msgs/msg/PoseWithCovarianceStamped')
TF_TYPE = 'tf2_msgs/msg/TFMessage'
TF_TOPICS = {'/tf': False, '/tf_static': True}  # topic: is static
