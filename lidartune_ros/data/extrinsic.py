"""Where a sequence's IMU is mounted on its LiDAR, from the /tf_static it carries."""

import numpy as np

from lidartune_ros.data.sequence import Sequence
from lidartune_ros.data.tf_tree import TfTree, add_transforms
from lidartune_ros.data.typestore import TF_TOPICS, TF_TYPE, TYPESTORE
from lidartune_ros.errors import SequenceError


def imu_to_lidar(seq: Sequence) -> np.ndarray | None:
    """The IMU's pose in the LiDAR frame (``seq.frame_id`` <- the IMU's ``frame_id``) from the
    sequence's /tf_static; None without an IMU, or without a transform between the two."""
    if seq.imu is None:
        return None
    if seq.imu.frame_id.lstrip('/') == seq.frame_id.lstrip('/'):
        return np.eye(4)
    tree = TfTree()
    for raw in seq.carried:
        if TF_TOPICS.get(raw.topic) and raw.msgtype == TF_TYPE:
            for payload in raw.payloads:
                add_transforms(tree, TYPESTORE.deserialize_cdr(payload, TF_TYPE), True,
                               f'{seq.name}: {raw.topic}')
    try:
        return tree.lookup(seq.frame_id, seq.imu.frame_id, static_only=True).poses[0]
    except SequenceError:
        return None
