"""``rko_lio_node``: RKO-LIO (the ``rko-lio`` wheel) as a ROS 2 node that can be tuned live.

LiDAR-inertial: IMU on ``imu_topic``, scans on ``pointcloud_topic``, odometry on
``rko_lio/odometry`` stamped with the cloud's stamp. Parameter names and defaults are
RKO-LIO's ``LIOConfig``; the IMU, LiDAR and base frames are taken as one (the extrinsics
identity). RKO-LIO's own ROS node reads its parameters only at start-up; this one takes
them live, new values taking effect at the next ``~/reset``.
"""

from lidartune_ros.pipelines.rko_lio import PIPELINE
from lidartune_ros.ros.nodes.odometry_node import entry_point

main = entry_point(PIPELINE, __doc__)
