"""``genz_icp_node``: GenZ-ICP (the ``genz-icp`` wheel) as a ROS 2 node that can be tuned live.

A second black box with its own parameters (names and defaults of GenZ-ICP's config), the same
conventions as ``kiss_icp_node``: odometry on ``genz/odometry`` stamped with the cloud's
stamp, ranged descriptors, new values taking effect at the next ``~/reset``. With ``-p
upstream_names:=true`` (read at start-up) the parameters take the names GenZ-ICP's own ROS
node gives them (``voxel_size``, ``initial_threshold``, ... without their sections), so it
stands in for that node (``-r __node:=odometry_node``).
"""

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from lidartune_ros.pipelines.genz_icp import PIPELINE, UPSTREAM_NAMES
from lidartune_ros.pipelines.spec import Pipeline
from lidartune_ros.ros.nodes.odometry_node import entry_point


def _setup(node: Node) -> Pipeline:
    """Declare the node's read-only ``upstream_names``; the pipeline under those names."""
    upstream = node.declare_parameter('upstream_names', False, ParameterDescriptor(
        read_only=True, description="the parameters under GenZ-ICP's own ROS node's names"))
    return PIPELINE.renamed(UPSTREAM_NAMES) if upstream.value else PIPELINE


main = entry_point(_setup, __doc__, PIPELINE.node)
