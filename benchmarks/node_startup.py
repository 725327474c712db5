"""What starting a bundled node costs: the wall time until it answers and the CPU of its
process, per start (the respawn mode pays it every run, a test suite hundreds of times).

    python benchmarks/node_startup.py [--starts 5] [--nodes kiss-icp-node rko-lio-node]
"""

import argparse
import resource
import tempfile
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from lidartune_ros.config import TargetConfig
from lidartune_ros.pipelines import BUNDLED, pipeline_for
from lidartune_ros.ros.environment import apply_ros_environment, ros_environment
from lidartune_ros.ros.target import Target

# each bundled node by its command name (lidartune kiss-icp-node, ...), evalio's with KISS-ICP
NODES = {p.node.replace('_', '-'): p for p in map(pipeline_for, [*BUNDLED, 'evalio:kiss'])}


def children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument('--starts', type=int, default=5)
    parser.add_argument('--nodes', nargs='+', choices=sorted(NODES), default=sorted(NODES))
    args = parser.parse_args()
    apply_ros_environment(77)
    rclpy.init()
    client = Node('node_startup_probe')
    executor = SingleThreadedExecutor()  # kept: the node holds it weakly
    executor.add_node(client)
    for name in args.nodes:
        pipeline = NODES[name]
        cfg = TargetConfig(node=f'/{pipeline.node}', odom_topic=f'/{pipeline.odom_topic}',
                           command=['lidartune', name])
        ready, cpu = [], children_cpu_s()
        for _ in range(args.starts):
            target = Target(client, cfg, ros_environment(), Path(tempfile.mkdtemp()))
            start = time.monotonic()
            target.start()
            ready.append(time.monotonic() - start)
            target.stop()
        cpu = (children_cpu_s() - cpu) / args.starts
        print(f'{name:14s} per start: {sorted(ready)[len(ready) // 2]:.2f} s until it answers '
              f'(median of {args.starts}), {cpu:.2f} s of its CPU')
    client.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
