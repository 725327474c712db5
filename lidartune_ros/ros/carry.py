"""The topics that ride along with the scans (IMU, /tf_static, ...), sent in lockstep with
them: every message stamped up to a scan's stamp goes out before that scan, and none after
it; of the IMU also the next one, which closes the scan's interval (LiDAR-inertial nodes
wait for an IMU message past a scan's end before they register it); /clock follows the
newest scan."""

import importlib
import logging
import time

import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu as ImuMsg

from lidartune_ros.data.carried import due_counts
from lidartune_ros.data.sequence import Sequence
from lidartune_ros.ros.messages import ns_to_stamp, to_imu_msg

LOG = logging.getLogger('lidartune')
QOS = QoSProfile(depth=1000, history=HistoryPolicy.KEEP_LAST,  # a scan's worth at 10 kHz
                 reliability=ReliabilityPolicy.RELIABLE)
SETTLE_S = 0.5  # a new publisher: matched this long before the first message
LATCHED = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def message_class(msgtype: str) -> type | None:
    """The rclpy class of ``pkg/msg/Name``, or None when its package is not installed."""
    package, _, name = msgtype.partition('/msg/')
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError):
        return None


_WARNED: set[str] = set()  # topics not carried, said once


class Carrier:
    """Publishes one sequence's carried topics through ``node`` as its scans go out."""

    def __init__(self, node: Node, seq: Sequence, clock: bool = False) -> None:
        self.node, self.seq = node, seq
        self._fresh, self._matched_at = False, 0.0  # a publisher created here; matched since
        self._streams = []  # (publisher, stamps, message k -> msg), sent scan by scan
        if seq.imu is not None:
            imu = seq.imu
            self._streams.append((self._publisher(ImuMsg, imu.topic, QOS), imu.stamps_ns,
                                  lambda k: to_imu_msg(imu, k)))
        self._latched = []
        for raw in seq.carried:
            cls = message_class(raw.msgtype)
            if cls is None:
                if raw.topic not in _WARNED:
                    _WARNED.add(raw.topic)
                    LOG.warning('not carried: %s (%s: its Python package is not installed)',
                                raw.topic, raw.msgtype)
                continue
            if raw.static:
                self._latched.append((self._publisher(cls, raw.topic, LATCHED), raw.payloads))
            else:
                self._streams.append((self._publisher(cls, raw.topic, QOS), raw.stamps_ns,
                                      lambda k, p=raw.payloads: p[k]))
        self._clock = self._publisher(Clock, '/clock', QOS) if clock else None
        self._due = [due_counts(stamps, seq.stamps_ns) for _, stamps, _ in self._streams]
        self._sent = [0] * len(self._streams)

    def _publisher(self, cls: type, topic: str, qos: QoSProfile):
        for pub in self.node.publishers:  # one per topic, reused by the next sequence
            if pub.topic_name == topic and pub.msg_type is cls:
                return pub
        self._fresh = True
        return self.node.create_publisher(cls, topic, qos)

    def start(self) -> None:
        """/tf_static and the like, once, before the first scan."""
        for pub, payloads in self._latched:
            for payload in payloads:
                pub.publish(payload)

    def before_scan(self, index: int, end_ns: int | None = None) -> None:
        """Send what is stamped up to scan ``index`` and not sent yet, and tick /clock to
        the scan's stamp; the IMU up to the sweep's end ``end_ns`` (a driver may stamp its
        start) and the message after it, which closes the scan for a LIO node."""
        for s, (pub, _, message) in enumerate(self._streams):
            upto = int(self._due[s][index])
            if s == 0 and self.seq.imu is not None:
                end = max(int(self.seq.stamps_ns[index]), end_ns or 0)
                upto = min(int(np.searchsorted(self.seq.imu.stamps_ns, end, side='right')) + 1,
                           len(self.seq.imu))
            for k in range(self._sent[s], upto):
                pub.publish(message(k))
            self._sent[s] = max(self._sent[s], upto)
        if self._clock is not None:
            self._clock.publish(Clock(clock=ns_to_stamp(int(self.seq.stamps_ns[index]))))

    @property
    def carries(self) -> bool:
        """Whether the sequence has any message to go out beside its scans."""
        return bool(self._streams or self._latched or self._clock is not None)

    def matched(self) -> bool:
        """Every subscription the graph knows of each carried topic and of /clock is matched
        (a message sent before would be lost to it), for ``SETTLE_S`` where a publisher is
        new: the subscriber matches it a moment after it matches the subscriber, and until
        then gets its messages late, after the scan they belong before."""
        publishers = [pub for pub, _, _ in self._streams]
        if self._clock is not None:
            publishers.append(self._clock)
        if not all(pub.get_subscription_count() >= self.node.count_subscribers(pub.topic_name)
                   for pub in publishers):
            return False
        self._matched_at = self._matched_at or time.monotonic()
        return not self._fresh or time.monotonic() - self._matched_at >= SETTLE_S

