"""``kiss_icp_node`` as shipped, plus one service for ``node_overhead.py --same-process``.

``~/time_in_process`` (std_srvs/Trigger) runs the in-process target (``target.mode:
inprocess``), with the node's current parameters, over the scans received since the last
``~/reset``, in the node's own process and without ROS, and answers the seconds its scans
took in all (the message). P1's two sides then run in one process: fresh processes doing
the same work spread ±10 % on this machine (issue 24), more than the overhead measured.

    python benchmarks/timed_kiss_node.py --ros-args ...
"""

import sys

from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from lidartune_ros.data import pointcloud
from lidartune_ros.data.conversions import stamp_ns
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.pipelines.kiss_icp import PIPELINE
from lidartune_ros.pipelines.target import replay_in_process
from lidartune_ros.ros.nodes.odometry_node import OdometryNode, spin


class TimedKissNode(OdometryNode):
    """The bundled node; keeps each replay's scans to register them again in-process."""

    def __init__(self) -> None:
        super().__init__(PIPELINE)
        self._scans: list[PointCloud2] = []
        self.create_service(Trigger, '~/time_in_process', self._on_time)

    def _on_cloud(self, msg: PointCloud2) -> None:
        self._scans.append(msg)  # converted when timed, not in the trial
        super()._on_cloud(msg)

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response):
        self._scans.clear()
        return super()._on_reset(request, response)

    def _on_time(self, _request: Trigger.Request, response: Trigger.Response):
        """The in-process target over the scans received (converted outside the clock)."""
        clouds = [pointcloud.cloud_to_array(msg) for msg in self._scans]
        seq = Sequence('received', [stamp_ns(msg.header.stamp) for msg in self._scans], clouds)
        played = replay_in_process(self.pipeline, seq, self._values())
        response.success, response.message = True, repr(float(played.scan_times_s.sum()))
        return response

if __name__ == '__main__':
    sys.exit(spin(TimedKissNode, sys.argv))
