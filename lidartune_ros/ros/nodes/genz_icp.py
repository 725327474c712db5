"""``genz_icp_node``: GenZ-ICP (the ``genz-icp`` wheel) as a ROS 2 node that can be tuned live.

A second black box with its own parameters (names and defaults of GenZ-ICP's config), the same
conventions as ``kiss_icp_node``: odometry on ``genz/odometry`` stamped with the cloud's
stamp, ranged descriptors, new values taking effect at the next ``~/reset``.
"""

from lidartune_ros.pipelines.genz_icp import PIPELINE
from lidartune_ros.ros.nodes.odometry_node import entry_point

main = entry_point(PIPELINE, __doc__)
