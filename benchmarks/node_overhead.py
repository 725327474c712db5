"""Node overhead (issue 6) and tuner overhead (P1): lockstep replay through ROS vs in-process.

With ``replay.window`` 2 the next scan is already queued when the node finishes one, so the
interval between odometry messages is the node's processing time per scan; with 1 it is the
full round trip (transport both ways included).

Same HDL-64-like scans, same parameters (one ICP thread), measured side by side in one run:
    python benchmarks/node_overhead.py [--frames 40]
"""

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from lidartune_ros import pointcloud
from lidartune_ros.config import TargetConfig
from lidartune_ros.nodes.kiss_icp import TUNABLES, kiss_config
from lidartune_ros.rosenv import apply_ros_environment, ros_environment
from lidartune_ros.simulate import simulate

COMMAND = ['lidartune', 'kiss-icp-node', '--ros-args', '-r', 'pointcloud_topic:=/points',
           '-p', 'registration.max_num_threads:=1']


def in_process(seq) -> list[float]:
    from kiss_icp.kiss_icp import KissICP
    values = {n: t.default for n, t in TUNABLES.items()}
    values['registration.max_num_threads'] = 1
    odometry, times = KissICP(kiss_config(values)), []
    for cloud in seq.clouds:
        start = time.perf_counter()
        points = pointcloud.xyz(cloud)
        odometry.register_frame(points, cloud['t'].astype(np.float64))
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--frames', type=int, default=40)
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args()
    seq = simulate('hdl64', 'urban', args.frames, seed=1)
    apply_ros_environment(57)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from lidartune_ros.replay import LockstepPlayer, cloud_messages
    from lidartune_ros.target import Target
    rclpy.init()
    node = Node('overhead_benchmark')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    target = Target(node, TargetConfig(command=COMMAND), ros_environment(),
                    Path(tempfile.mkdtemp()))
    target.start()
    player = LockstepPlayer(node, '/points', '/kiss/odometry', 10.0)
    messages = cloud_messages(seq)
    ratios, node_ratios = {1: [], 2: []}, {1: [], 2: []}
    try:
        for _ in range(args.rounds):  # alternate, so both see the same machine load
            direct = in_process(seq)
            for window in (1, 2):
                start = time.perf_counter()
                target.reset()
                played = player.play(seq, messages, alive=target.alive, window=window)
                ratios[window].append((time.perf_counter() - start) / sum(direct))
                node_ratios[window].append(np.median(played.scan_times_s) / np.median(direct))
    finally:
        target.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    print(f'{args.frames} HDL-64 scans (~{np.mean([len(c) for c in seq.clouds]) / 1e3:.0f} k '
          f'points each), {args.rounds} rounds')
    print(f'per scan, publish -> odometry latency (window 1) / in-process register_frame '
          f'(median ratio): {np.median(node_ratios[1]):.3f}')
    print(f'per scan, node processing time (odometry interval, window 2) / in-process '
          f'(median ratio): {np.median(node_ratios[2]):.3f}  (goal <= 1.10)')
    for window, values in ratios.items():
        print(f'P1 reset + replay wall time per sequence / in-process time, replay.window '
              f'{window} (median ratio): {np.median(values):.3f}  (goal <= 1.05)')


if __name__ == '__main__':
    main()
