"""A transform tree from recorded /tf and /tf_static, and lookups along it (pure numpy).

tf2's own ``BufferCore`` has no wheel here (no ``ros-jazzy-tf2-py`` on the package index), and
the tuner needs only one lookup of a whole trajectory: the edges composed along the path.
"""

from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lidartune_ros.data.conversions import checked_pose, stamp_ns
from lidartune_ros.data.trajectory import Trajectory
from lidartune_ros.errors import SequenceError


def frame(name: str) -> str:
    """A frame id without the leading slash ROS 1 bags carry."""
    return name.lstrip('/')


@dataclass
class TfTree:
    """Edges ``parent <- child``: stamped (/tf) or fixed (/tf_static)."""

    dynamic: dict[tuple[str, str], list[tuple[int, np.ndarray]]] = field(default_factory=dict)
    static: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)

    def add(self, parent: str, child: str, stamp_ns: int, pose: np.ndarray,
            is_static: bool) -> None:
        key = (frame(parent), frame(child))
        if is_static:
            self.static[key] = pose
        else:
            self.dynamic.setdefault(key, []).append((stamp_ns, pose))

    def _path(self, parent: str, child: str) -> list[tuple[str, str, bool]]:
        """Edges from ``parent`` to ``child``: (edge parent, edge child, walked backwards)."""
        links: dict[str, list[tuple[str, tuple[str, str, bool]]]] = {}
        for a, b in [*self.dynamic, *self.static]:
            links.setdefault(a, []).append((b, (a, b, False)))
            links.setdefault(b, []).append((a, (a, b, True)))
        came: dict[str, tuple[str, tuple[str, str, bool]] | None] = {parent: None}
        todo = deque([parent])
        while todo:
            here = todo.popleft()
            for there, edge in links.get(here, []):
                if there not in came:
                    came[there] = (here, edge)
                    todo.append(there)
        if child not in came:
            known = ', '.join(sorted(links)) or 'none'
            raise SequenceError(f'no transform from {parent!r} to {child!r} in the bag '
                                f'(frames: {known})')
        path, node = [], child
        while came[node] is not None:
            node, edge = came[node]
            path.append(edge)
        return path[::-1]

    def lookup(self, parent: str, child: str, static_only: bool = False) -> Trajectory:
        """``parent <- child`` over time, stamped like its busiest moving edge.

        Moving edges are interpolated (lerp + slerp) at those stamps, fixed ones applied
        as they are; with ``static_only`` (a mounting, e.g. body <- lidar) only /tf_static
        counts and the result has one pose at stamp 0.
        """
        parent, child = frame(parent), frame(child)
        tree = TfTree(static=self.static) if static_only else self
        path = tree._path(parent, child)
        moving = {edge[:2]: _trajectory(tree.dynamic[edge[:2]]) for edge in path
                  if edge[:2] in tree.dynamic}
        if moving:
            stamps = max(moving.values(), key=len).stamps_ns
        elif static_only:
            stamps = np.zeros(1, dtype=np.int64)
        else:
            raise SequenceError(f'{parent!r} <- {child!r} is a fixed transform (/tf_static), '
                                f'not a trajectory')
        poses = np.tile(np.eye(4), (len(stamps), 1, 1))
        for a, b, backwards in path:
            step = (moving[(a, b)].interpolate(stamps).poses if (a, b) in moving
                    else tree.static[(a, b)])
            poses = poses @ (np.linalg.inv(step) if backwards else step)
        return Trajectory(stamps, poses)


def _trajectory(samples: list[tuple[int, np.ndarray]]) -> Trajectory:
    """Samples sorted by stamp, a repeated stamp kept once (the last one)."""
    by_stamp = dict(sorted(samples, key=lambda s: s[0]))
    return Trajectory(np.array(list(by_stamp), dtype=np.int64), np.array(list(by_stamp.values())))


def add_transforms(tree: TfTree, msg: Any, is_static: bool, where: str) -> None:
    """The transforms of a tf2_msgs/TFMessage into ``tree``."""
    for tf in msg.transforms:
        pose = checked_pose(tf.transform.translation, tf.transform.rotation,
                            f'{where} {tf.child_frame_id}')
        tree.add(tf.header.frame_id, tf.child_frame_id, stamp_ns(tf.header.stamp), pose,
                 is_static)
