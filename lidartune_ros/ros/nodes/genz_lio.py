"""``genz_lio_node``: GenZ-LIO (the ``genz-lio`` wheel) as a ROS 2 node that can be tuned live.

LiDAR-inertial: IMU on ``imu_topic``, scans on ``pointcloud_topic``, odometry on
``genz_lio/odometry`` stamped with the cloud's stamp. Parameter names and defaults are
GenZ-LIO's YAML keys (``section.key``; its tuning guide names ``hybrid_metric.lambda_po``
the most sensitive); the LiDAR-IMU extrinsic is identity. New values take effect at the
next ``~/reset``.
"""

from lidartune_ros.pipelines.genz_lio import PIPELINE
from lidartune_ros.ros.nodes.odometry_node import entry_point

main = entry_point(PIPELINE, __doc__)
