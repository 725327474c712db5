"""``kiss_icp_node``: KISS-ICP (the ``kiss-icp`` wheel) as a ROS 2 node that can be tuned live.

Parameter names and defaults follow the C++ ``kiss_icp_node``; odometry on ``kiss/odometry``,
stamped with the cloud's stamp. New values take effect at the next ``~/reset``.
"""

from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.ros.nodes.odometry_node import entry_point

main = entry_point(PIPELINE, __doc__)
