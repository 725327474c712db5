"""Lockstep replay: publish a scan (after the carried messages stamped up to it), wait for
the odometry with the same stamp, repeat."""

import time
from collections.abc import Callable

import numpy as np
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import PointCloud2

from lidartune_ros.data import point_time
from lidartune_ros.data.conversions import stamp_ns
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import ReplayError
from lidartune_ros.ports import Progress, ReplayResult
from lidartune_ros.ros.carry import SETTLE_S, Carrier
from lidartune_ros.ros.messages import pose_from_odometry, to_cloud_msg, type_name

QOS = QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                 reliability=ReliabilityPolicy.RELIABLE)
MAX_CONSECUTIVE_TIMEOUTS = 3
GRAPH_TOPICS = ('/parameter_events', '/rosout')  # every node has these


class LockstepPlayer:
    """Publishes on ``input_topic`` and listens on ``odom_topic`` through ``node``; with
    ``clock``, also /clock (for nodes that run with ``use_sim_time``)."""

    def __init__(self, node: Node, input_topic: str, odom_topic: str,
                 scan_timeout_s: float = 5.0, target_node: str = '', clock: bool = False) -> None:
        self.node, self.scan_timeout_s, self.target_node = node, scan_timeout_s, target_node
        self.clock = clock
        self.pub = node.create_publisher(PointCloud2, input_topic, QOS)
        self.sub = node.create_subscription(Odometry, odom_topic, self._on_odom, QOS)
        self._received: dict[int, np.ndarray] = {}
        self._first_seen: dict[bytes, float] = {}  # scan subscriber's endpoint GID: when

    def _on_odom(self, msg: Odometry) -> None:
        self._received[stamp_ns(msg.header.stamp)] = pose_from_odometry(msg)

    def _spin_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        executor = self.node.executor
        while not done():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            executor.spin_once(timeout_sec=min(remaining, 0.05))
        return True

    def wait_connected(self, timeout_s: float) -> None:
        """Wait until the node subscribes to our scans and publishes to us."""
        if not self._spin_until(lambda: self.pub.get_subscription_count() > 0
                                and self.sub.get_publisher_count() > 0, timeout_s):
            raise ReplayError(f'node does not connect to {self.pub.topic_name} -> '
                              f'{self.sub.topic_name} within {timeout_s:g} s'
                              + self._graph_hint())

    def _graph_hint(self) -> str:
        """What the target node subscribes to and publishes instead, and the fix (the graph)."""
        if not self.target_node:
            return ''
        namespace, _, name = self.target_node.rpartition('/')
        try:
            subs = self.node.get_subscriber_names_and_types_by_node(name, namespace or '/')
            pubs = self.node.get_publisher_names_and_types_by_node(name, namespace or '/')
        except Exception:  # noqa: BLE001 - rclpy's NodeNameNonExistentError
            return f': {self.target_node} is not on the ROS graph'
        hints = []
        if self.pub.get_subscription_count() == 0:
            hints.append(_topic_hint('subscribes to', subs, type_name(PointCloud2),
                                     self.pub.topic_name, namespace, 'target.input_topic'))
        if self.sub.get_publisher_count() == 0:
            hints.append(_topic_hint('publishes', pubs, type_name(Odometry),
                                     self.sub.topic_name, namespace, 'target.odom_topic'))
        return ': ' + '; '.join(hints) if hints else ''

    def play_rate(self, seq: Sequence, rate: float = 1.0, *,
                  alive: Callable[[], bool] = lambda: True,
                  progress: Progress = lambda done: None) -> ReplayResult:
        """Publish at the recorded pace x ``rate`` (for nodes that need real timing);
        ``progress`` gets the number of scans sent so far."""
        self._received.clear()
        self.wait_connected(self.scan_timeout_s)
        carrier = self._carrier(seq)
        sent: set[int] = set()
        start, first = time.perf_counter(), int(seq.stamps_ns[0])
        for index, stamp in enumerate(seq.stamps_ns):
            msg, end = cloud_message(seq, index)  # built before its time comes
            due = start + (int(stamp) - first) * 1e-9 / rate
            self._spin_until(lambda d=due: time.perf_counter() >= d, 3600.0)
            if not alive():
                raise ReplayError('node died')
            carrier.before_scan(index, end)
            self.pub.publish(msg)
            sent.add(int(stamp))
            self._told(progress, len(sent), lambda: sent, alive)
        self._drain(sent, alive)
        if not alive():
            raise ReplayError('node died')
        return self._result(seq, len(sent - self._received.keys()), [])

    def _drain(self, stamps: set[int], alive: Callable[[], bool]) -> None:
        """Wait for the answers to ``stamps`` while they keep coming: a node working through
        a backlog has ``scan_timeout_s`` for each answer, not for all of them."""
        while not stamps <= self._received.keys() and alive():
            count = len(self._received)
            if not self._spin_until(lambda n=count: len(self._received) > n or not alive(),
                                    self.scan_timeout_s):
                return

    def play(self, seq: Sequence, *, alive: Callable[[], bool] = lambda: True, window: int = 1,
             progress: Progress = lambda done: None) -> ReplayResult:
        """Replay ``seq``; raise ReplayError if the node fails.
        ``progress`` gets the number of scans answered (or given up on) so far.

        At most ``window`` scans are in flight: with 2 the next scan travels while the node
        works on the current one (no drop with a reliable QoS of depth >= 2); 1 is strict.
        The time per scan is the interval between consecutive odometry messages.
        """
        stamps = [int(s) for s in seq.stamps_ns]
        self._received.clear()
        self.wait_connected(self.scan_timeout_s)
        carrier = self._carrier(seq)
        times, timeouts, missing, sent = [], 0, 0, 0
        last = time.perf_counter()
        for k, stamp in enumerate(stamps):
            while sent < min(k + window, len(stamps)):
                msg, end = cloud_message(seq, sent)
                carrier.before_scan(sent, end)
                self.pub.publish(msg)
                sent += 1
            got = self._spin_until(lambda s=stamp: s in self._received or not alive(),
                                   self.scan_timeout_s)
            if not alive():
                raise ReplayError('node died')
            now = time.perf_counter()
            self._told(progress, k + 1, lambda n=sent: set(stamps[:n]), alive)
            if got:
                times.append(now - last)
                last, timeouts = now, 0
                continue
            last, missing, timeouts = now, missing + 1, timeouts + 1
            if timeouts >= MAX_CONSECUTIVE_TIMEOUTS:
                raise ReplayError(f'node stopped publishing odometry: no answer to '
                                  f'{timeouts} scans in a row ({self.scan_timeout_s:g} s each)')
        return self._result(seq, missing, times)

    def _told(self, progress: Progress, done: int, sent: Callable[[], set[int]],
              alive: Callable[[], bool]) -> None:
        """``progress(done)``; when it stops the replay (a trial pruned in mid-run), the
        answers to the ``sent`` stamps still in flight are waited for, so none reaches the
        next replay (``sent`` is read only then: nothing is copied per scan)."""
        try:
            progress(done)
        except BaseException:
            stamps = sent()
            self._spin_until(lambda: self._received.keys() >= stamps or not alive(),
                             self.scan_timeout_s)
            raise

    def received(self, seq: Sequence) -> Trajectory:
        """The odometry of ``seq``'s scans received so far."""
        return self._result(seq, 0, []).trajectory

    def _carrier(self, seq: Sequence) -> Carrier:
        carrier = Carrier(self.node, seq, self.clock)
        self._spin_until(lambda: (self._settled() or not carrier.carries) and carrier.matched(),
                         self.scan_timeout_s)
        carrier.start()
        return carrier

    def _settled(self) -> bool:
        """Each subscriber of our scans was first seen ``SETTLE_S`` ago: a node's other
        subscriptions (its IMU, /clock) reach the graph a moment after the first one, and a
        carried message sent before the graph knows of them is lost to a fresh node."""
        now = time.monotonic()
        gids = [bytes(info.endpoint_gid)
                for info in self.node.get_subscriptions_info_by_topic(self.pub.topic_name)]
        return all(now - self._first_seen.setdefault(gid, now) >= SETTLE_S for gid in gids)

    def _result(self, seq: Sequence, missing: int, times: list[float]) -> ReplayResult:
        wanted = set(seq.stamps_ns.tolist())
        stamps = np.array(sorted(s for s in self._received if s in wanted), dtype=np.int64)
        poses = np.array([self._received[s] for s in stamps]).reshape(-1, 4, 4)
        return ReplayResult(Trajectory(stamps, poses), missing, np.array(times))


def _topic_hint(verb: str, topics: list[tuple[str, list[str]]], msgtype: str, ours: str,
               namespace: str, key: str) -> str:
    """``the node subscribes to /x: remap it (-r x:=/points) or set target.input_topic``."""
    fitting = [topic for topic, types in topics if msgtype in types]
    if fitting:
        relative = fitting[0].removeprefix(namespace + '/').lstrip('/')
        return (f'the node {verb} {", ".join(fitting)}: remap it (-r {relative}:={ours}) '
                f'or set {key}: {fitting[0]}')
    same_name = [', '.join(types) for topic, types in topics if topic == ours]
    if same_name:
        return f'the node {verb} {ours} as {same_name[0]}, not {msgtype}'
    listed = ', '.join(t for t, _ in topics if t not in GRAPH_TOPICS) or 'nothing else'
    return f'the node {verb} no {msgtype} topic (only {listed})'


def cloud_message(seq: Sequence, index: int) -> tuple[PointCloud2, int]:
    """Scan ``index`` of ``seq`` as a PointCloud2, read and built as it is sent (a sequence
    of any length replays in the memory of the scans in flight), and its sweep's end [ns]:
    its last point's time, or its stamp."""
    cloud, stamp = seq.clouds[index], int(seq.stamps_ns[index])
    end = point_time.sweep_end_ns(point_time.point_times(cloud, stamp)[0], stamp)
    return to_cloud_msg(cloud, stamp, seq.frame_id), end
