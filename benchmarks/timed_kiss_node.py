"""``kiss_icp_node`` as shipped, plus one service for ``node_overhead.py --same-process``.

``~/time_in_process`` (std_srvs/Trigger) runs a fresh pipeline, with the node's current
parameters, over the scans received since the last ``~/reset``, in the node's own process and
without ROS, and answers the seconds ``register_frame`` took in all (the message). P1's two
sides then run in one process: fresh processes doing the same work spread ±10 % on this
machine (issue 24), more than the overhead measured.

    python benchmarks/timed_kiss_node.py --ros-args ...
"""

import sys
import time

from sensor_msgs.msg import PointCloud2
from std_srvs.srv import Trigger

from lidartune_ros.data import pointcloud
from lidartune_ros.pipelines.kiss_icp import PIPELINE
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
        pipeline, took = self._build(), 0.0
        for msg in self._scans:  # as node_overhead.Direct: the conversion taken outside
            points = pointcloud.cloud_to_array(msg)
            times = pointcloud.point_times(points)[0]
            start = time.perf_counter()
            pipeline.register_frame(pointcloud.xyz(points), times)
            took += time.perf_counter() - start
        response.success, response.message = True, repr(took)
        return response


if __name__ == '__main__':
    sys.exit(spin(TimedKissNode, sys.argv))
